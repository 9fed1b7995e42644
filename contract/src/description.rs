//! What a model is, in its own terms: its params, frames, bodies, shafts, bearings,
//! unbalances, constraints and outputs, and what each unknown of its DAE belongs to.
//!
//! The compiler writes one [`Description`] per model; a compiled model carries it as static
//! data and an interpreted one builds the same value, so every tool reads a model the same way
//! whichever it is: the command line (which bodies spin, which frame carries them), the
//! co-rotating change of unknowns, linear analysis, the Python package and FMU export. This is
//! the stable API for them: no tool recovers structure by parsing a name the compiler wrote.
//!
//! Geometry and spins are the values at the params' defaults, in SI units; indices of
//! unknowns are positions in the DAE's vector y (and y').

use std::ops::Range;

use crate::{List, Text};

/// Declares a typed index into one of [`Description`]'s lists, and `description[id]`.
macro_rules! id {
    ($name:ident, $item:ident, $list:ident, $what:literal) => {
        #[doc = concat!("A ", $what, ", by its index in [`Description::", stringify!($list), "`].")]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);

        impl $name {
            /// The index.
            pub const fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl std::ops::Index<$name> for Description {
            type Output = $item;
            fn index(&self, id: $name) -> &$item {
                &self.$list[id.index()]
            }
        }
    };
}

id!(ParamId, Param, params, "param");
id!(FrameId, Frame, frames, "frame");
id!(BodyId, Body, bodies, "body");
id!(ShaftId, Shaft, shafts, "shaft");
id!(BearingId, Bearing, bearings, "magnetic bearing axis");
id!(ConstraintId, Constraint, constraints, "constraint");
id!(TouchdownId, Touchdown, touchdowns, "touchdown bearing");
id!(SignalId, Signal, signals, "signal");

/// A model's description (module docs). The default describes nothing, for models written
/// by hand and tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Description {
    /// The name after `model`.
    pub model: Text,
    /// The run-time params, in declaration order (the order of `Model::param_names`).
    pub params: List<Param>,
    /// The frames: `ground` first, then the declared ones in order.
    pub frames: List<Frame>,
    /// The free bodies, in the order of their unknowns: declared bodies and shaft nodes.
    pub bodies: List<Body>,
    /// The shafts.
    pub shafts: List<Shaft>,
    /// The magnetic bearing axes.
    pub bearings: List<Bearing>,
    /// The unbalances, in declaration order (the model's can be switched off together:
    /// `Model::switch_unbalances` in the runtime).
    pub unbalances: List<Unbalance>,
    /// The constraints, each with its multipliers.
    pub constraints: List<Constraint>,
    /// The touchdown (auxiliary) bearings.
    pub touchdowns: List<Touchdown>,
    /// The signals: functions of time the runtime realises (a sea state, a recorded motion),
    /// in declaration order.
    pub signals: List<Signal>,
    /// The output columns, in order (a vector output gives three).
    pub outputs: List<Output>,
    /// The root functions, in order (the runtime's `Model::roots`): where an integrator
    /// locates events and restarts its step.
    pub roots: List<Root>,
    /// Every unknown: its name and what it belongs to.
    pub unknowns: List<Unknown>,
}

/// A signal: a scalar function of time s(t) that the runtime realises from its law and its
/// data (settable through params), with its rates ṡ and s̈, so that a frame driven by it has
/// continuous velocities and accelerations. Frames and loads read it through
/// [`crate::Src::Signal`] (3 values per signal).
#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    /// Its name (`sea_roll`).
    pub name: Text,
    /// How its values follow from its data.
    pub law: SignalLaw,
    /// The first of its data slots ([`SignalLaw::slots`] of them, in the order each law
    /// lists).
    pub data: usize,
}

/// How a [`Signal`]'s values follow from its data slots.
#[derive(Clone, Debug, PartialEq)]
pub enum SignalLaw {
    /// s = A sin(2π f t + φ). Data: A, f (Hz), φ (rad).
    Harmonic,
    /// An irregular sea state: a sum of harmonics s = Σ aᵢ cos(ωᵢ t + φᵢ) with a JONSWAP
    /// spectrum's shape. Data: the significant amplitude a_s = 2σ (so the spectrum's area is
    /// m₀ = (a_s/2)²), the peak period T_p (s), the peak enhancement γ (≥ 1; 1 is
    /// Pierson–Moskowitz), the seed of the random frequencies and phases, the number of
    /// harmonics, and the band's lowest and highest frequency as multiples of the peak's.
    Jonswap,
    /// A recorded time series, interpolated by a cubic spline with not-a-knot ends (s, ṡ,
    /// s̈ continuous), played from `offset`: s(t) = spline(t + offset). Outside the record
    /// it is not a number. Data: the offset (s).
    Record {
        /// The sample times, increasing, at least four.
        times: List<f64>,
        /// The samples.
        values: List<f64>,
    },
}

/// The most harmonics a `jonswap` signal may have (each is evaluated at every step).
pub const MAX_HARMONICS: f64 = 1e5;

/// The largest seed of a `jonswap` signal: 2⁵³, so that every seed is a whole number a
/// 64-bit float holds exactly.
pub const MAX_SEED: f64 = 9_007_199_254_740_992.0;

impl SignalLaw {
    /// The number of data slots the law reads.
    pub fn slots(&self) -> usize {
        match self {
            SignalLaw::Harmonic => 3,
            SignalLaw::Jonswap => 7,
            SignalLaw::Record { .. } => 1,
        }
    }
}

/// A run-time param.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Its name.
    pub name: Text,
    /// Its default.
    pub default: f64,
    /// Its unit as the model states it (`unit = "rpm"`), or empty.
    pub unit: Text,
    /// Its doc comment (`///` lines above it), or empty.
    pub doc: Text,
}

/// A frame: `ground`, or one whose motion the model prescribes.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Its name.
    pub name: Text,
    /// Whether its motion depends on time (a deck that pitches, a driven hub).
    pub moving: bool,
}

/// A free rigid body: seven position unknowns q = [r, λ] and seven velocity unknowns
/// w = [v, λ̇], in the global frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Its name (`casing`; `rotor[3]` for node 3 of shaft `rotor`).
    pub name: Text,
    /// A declared body or a shaft node.
    pub kind: BodyKind,
    /// Where its unknowns are.
    pub unknowns: BodyUnknowns,
    /// Its angular velocity at t = 0 in its own frame, rad/s (a shaft node's is the shaft's
    /// spin about its x axis).
    pub initial_spin: [f64; 3],
}

/// What a body is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BodyKind {
    /// A `body` item.
    Rigid,
    /// Node `node` of a shaft (its frame has x along the shaft).
    ShaftNode {
        /// The shaft.
        shaft: ShaftId,
        /// The node, from 0 at the shaft's start.
        node: u32,
    },
}

/// Where a body's unknowns are: r (3), λ (4), then v (3) and λ̇ (4), in a row from `q`. The
/// kinematic rows of the DAE have the indices of r and λ, the dynamic rows those of v and λ̇.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BodyUnknowns {
    /// Index of r_x, the first of the body's fourteen unknowns.
    pub q: usize,
}

impl BodyUnknowns {
    /// The position r, global frame, m.
    pub const fn position(self) -> Range<usize> {
        self.q..self.q + 3
    }

    /// The quaternion λ of its orientation.
    pub const fn orientation(self) -> Range<usize> {
        self.q + 3..self.q + 7
    }

    /// The velocity v = ṙ, m/s.
    pub const fn velocity(self) -> Range<usize> {
        self.q + 7..self.q + 10
    }

    /// The quaternion's rate λ̇.
    pub const fn rates(self) -> Range<usize> {
        self.q + 10..self.q + 14
    }

    /// All fourteen.
    pub const fn all(self) -> Range<usize> {
        self.q..self.q + 14
    }
}

/// A flexible shaft, elaborated into node bodies joined by beams.
#[derive(Clone, Debug, PartialEq)]
pub struct Shaft {
    /// Its name.
    pub name: Text,
    /// Node 0's position, global frame, m.
    pub start: [f64; 3],
    /// The shaft's axis, a unit vector in the global frame.
    pub axis: [f64; 3],
    /// The nodes, from the start.
    pub nodes: List<ShaftNode>,
    /// The sections, from the start.
    pub sections: List<Section>,
    /// The disks.
    pub disks: List<Disk>,
    /// Its elements' Rayleigh damping β (C = β K), s.
    pub damping: f64,
    /// The spin every node starts with.
    pub spin: Spin,
}

/// A node of a shaft.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaftNode {
    /// Its body.
    pub body: BodyId,
    /// Its axial position from the shaft's start, m.
    pub x: f64,
}

/// A stretch of a shaft of one cross-section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Its length, m.
    pub length: f64,
    /// Outer diameter, m.
    pub diameter: f64,
    /// Inner diameter, m (0: solid).
    pub inner_diameter: f64,
    /// Its number of elements.
    pub elements: u32,
}

/// A rigid disk on a shaft node.
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    /// Its name (a marker of the node).
    pub name: Text,
    /// The node, by index in [`Shaft::nodes`].
    pub node: u32,
    /// Mass, kg.
    pub mass: f64,
    /// Polar moment of inertia, kg m².
    pub ip: f64,
    /// Diametral moment of inertia, kg m².
    pub id: f64,
}

/// A shaft's spin: its nodes' initial angular velocity about the axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spin {
    /// The spin at the params' defaults, rad/s.
    pub rate: f64,
    /// The param that sets it, when the spin is `slope · param + offset` in one param alone
    /// (`spin = speed_rpm * 2*pi/60`).
    pub param: Option<SpinParam>,
}

/// How a param sets a shaft's spin: rate = `slope` · value + `offset`, rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinParam {
    /// The param.
    pub param: ParamId,
    /// rad/s per unit of the param (2π/60 for rpm).
    pub slope: f64,
    /// rad/s at a zero value.
    pub offset: f64,
}

impl SpinParam {
    /// The param's value that gives `rate` rad/s.
    pub fn value_for(&self, rate: f64) -> f64 {
        (rate - self.offset) / self.slope
    }
}

/// Where a bearing or other element attaches: a point of a body or frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Port {
    /// The body or frame.
    pub on: Attachment,
    /// The point in its frame, m.
    pub point: [f64; 3],
}

/// A body or a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attachment {
    /// A free body.
    Body(BodyId),
    /// A frame (`ground` is frame 0).
    Frame(FrameId),
}

/// The force law of a magnetic bearing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BearingLaw {
    /// F = k_x x − k_i i_c − k_i i₀ (Eq. 11).
    Linear,
    /// The differential electromagnet (Eq. 10).
    Nonlinear,
}

/// One axis of an active magnetic bearing with its control loop.
#[derive(Clone, Debug, PartialEq)]
pub struct Bearing {
    /// Its name.
    pub name: Text,
    /// Its force law.
    pub law: BearingLaw,
    /// The marker on the rotor.
    pub rotor: Port,
    /// The marker on the stator.
    pub stator: Port,
    /// The axis, a unit vector in the stator's frame: the gap is the rotor marker's
    /// displacement from the stator marker along it.
    pub axis: [f64; 3],
    /// The nominal air gap δ₀, m (nonlinear law only).
    pub air_gap: Option<f64>,
    /// The touchdown clearance, m, when the model gives one.
    pub clearance: Option<f64>,
    /// The states of its loop's realisation, stage by stage: sensor, controller, amplifier.
    pub states: [Range<usize>; 3],
    /// Its control signal u, the unknown right after the loop's states: the amplifier's input,
    /// which the controller's output y_c drives through the algebraic row u − y_c(x_c, e) = 0
    /// (coefficient one on u, no rate in the row), so that the current and the force depend
    /// on the controller only through u. A disturbance d added to the controller's output
    /// makes that row u − y_c − d: in the linearised DAE, −∂F/∂d is the unit vector of u's
    /// row, and u is the signal after the summing point (the input and the output of a
    /// loop's sensitivity function, ISO 14839-3).
    pub control: usize,
    /// Its faults and limits, at the params' defaults.
    pub faults: Faults,
    /// With a power loss, the unknown right after the control signal that holds the
    /// amplifier's command i_c (`amb.hold`, algebraic): h = i_c until the power loss and ḣ = 0
    /// after (its row (1 − σ)(h − i_c) + σ ḣ), and the coils carry i_c until the power loss
    /// and h, decaying, after.
    pub hold: Option<usize>,
    /// With a voltage limit, the unknowns of its coils' currents (after the control signal),
    /// each less its bias: the nonlinear law's pair, I₊ − (I₀ − i₀) of the coil on the +axis
    /// side (`amb.coil+`) and I₋ − (I₀ + i₀) of the other (`amb.coil-`), or the linear law's
    /// one current i − i₀ (`amb.coil`); differential, L di/dt = V − R i.
    pub coils: Range<usize>,
    /// Its root functions in [`Description::roots`]: the power loss's and the sensor
    /// failure's times, the current and voltage limits' kinks.
    pub roots: Range<usize>,
}

/// A bearing's faults and limits (its fields `power_loss`, `coil_time_constant`,
/// `max_current`, `max_voltage` with `coil_inductance`, `coil_resistance` and
/// `current_bandwidth`, `sensor_failure`), at the params' defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// The time the amplifier loses its power, s; `None`: never.
    pub power_loss: Option<f64>,
    /// The time constant of the coil currents' decay after the power loss, s (0: they fall
    /// to zero at once).
    pub coil_time_constant: f64,
    /// The amplifier's current limit, A; `None`: no limit.
    pub max_current: Option<f64>,
    /// The amplifier's voltage limit, V; `None`: no limit (the coils carry the command at
    /// once).
    pub max_voltage: Option<f64>,
    /// The inductance of each coil, H (with a voltage limit).
    pub coil_inductance: Option<f64>,
    /// The resistance of each coil, Ω (0 without a voltage limit).
    pub coil_resistance: f64,
    /// The current loop's bandwidth, rad/s (with a voltage limit).
    pub current_bandwidth: Option<f64>,
    /// The time the sensor's signal is lost, s; `None`: never.
    pub sensor_failure: Option<f64>,
}

/// The stages of a bearing's loop, in the order of [`Bearing::states`].
pub const STAGES: [&str; 3] = ["sensor", "controller", "amplifier"];

/// A rotating unbalance: a force m e Ω² that turns with its body, Ω the body's spin about the
/// unbalance's axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Unbalance {
    /// Its name.
    pub name: Text,
    /// The body its marker is on.
    pub body: BodyId,
}

/// A set of scalar constraint equations with their multipliers: μ for the positions, η
/// for the velocities (the GGL index-2 form).
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// Its name (the joint's, or the body's for its quaternion's unit norm).
    pub name: Text,
    /// What it constrains.
    pub kind: ConstraintKind,
    /// The μ unknowns, one per scalar equation.
    pub mu: Range<usize>,
    /// The η unknowns, one per scalar equation.
    pub eta: Range<usize>,
}

/// What a constraint is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstraintKind {
    /// A body's quaternion has unit norm (one equation).
    UnitQuaternion(BodyId),
    /// A joint.
    Joint(JointKind),
}

/// The kinds of joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Six equations: the points and orientations locked.
    Fixed,
    /// Five: rotation about the axis free.
    Revolute,
    /// Five: translation along the axis free.
    Prismatic,
    /// Three: the points coincide.
    Spherical,
}

impl JointKind {
    /// Its scalar constraint equations.
    pub const fn equations(self) -> usize {
        match self {
            JointKind::Fixed => 6,
            JointKind::Revolute | JointKind::Prismatic => 5,
            JointKind::Spherical => 3,
        }
    }
}

/// An output column.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Its name (`front_y`; `tip.x` for a component of a vector output).
    pub name: Text,
    /// Its unit when the expression's outermost call fixes it (`gap`: m, `current`: A), or
    /// empty.
    pub unit: Text,
}

/// A root function: a quantity whose sign changes mark a switch of the model's equations
/// (a contact's onset and separation, a fault's time).
#[derive(Clone, Debug, PartialEq)]
pub struct Root {
    /// Its name (`td_front.contact`).
    pub name: Text,
    /// The item it belongs to.
    pub item: Text,
}

/// The kind of a touchdown bearing: which motion of the rotor marker closes its clearance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TouchdownKind {
    /// A stop on both sides along the axis: contact where |x| reaches the clearance, x the
    /// rotor marker's displacement along it (one axis of a radial bearing's clearance).
    Radial,
    /// A ring about the axis: contact where the rotor marker's radial eccentricity in the
    /// plane normal to the axis reaches the clearance (a landing bearing's inner race).
    Annular,
    /// Two thrust faces normal to the axis: contact where the axial displacement reaches
    /// the clearance on either side.
    Axial,
}

/// A touchdown (auxiliary, landing) bearing: a contact between a rotor marker and a stator
/// marker across a clearance.
#[derive(Clone, Debug, PartialEq)]
pub struct Touchdown {
    /// Its name.
    pub name: Text,
    /// Which motion closes the clearance.
    pub kind: TouchdownKind,
    /// The marker on the rotor.
    pub rotor: Port,
    /// The marker on the stator.
    pub stator: Port,
    /// The axis, a unit vector in the stator's frame.
    pub axis: [f64; 3],
    /// The clearance c, m (at the params' defaults).
    pub clearance: f64,
    /// The contact radius on the rotor, m: the friction's lever arm about the axis.
    pub radius: f64,
    /// Its root functions ([`Description::roots`]): the penetration of each contact
    /// (one for an annular bearing, one per side for the others), positive in contact.
    pub roots: Range<usize>,
    /// Its output columns ([`Description::outputs`]), [`TOUCHDOWN_OUTPUTS`] in order.
    pub outputs: Range<usize>,
    /// The race's spin unknown, when the bearing has a race with inertia.
    pub race: Option<usize>,
}

/// The outputs of every touchdown bearing, in the order of [`Touchdown::outputs`], with
/// their units.
/// The rotor marker's displacement from the stator marker is measured in the stator's frame
/// along `y` and `z`, the bearing's transverse axes (y: the stator axis least aligned with the
/// bearing's axis, made orthogonal to it; z = axis × y), and along the axis (`axial`); `whirl`
/// is the angular velocity of the (y, z) displacement about the axis, (y ż − z ẏ)/(y² + z² + ε²)
/// (ε = 10⁻⁶ of the clearance),
/// and `spin` the rotor's angular velocity about the axis relative to the stator: a whirl of
/// the spin's sign is forward, of the other sign backward.
pub const TOUCHDOWN_OUTPUTS: [(&str, &str); 9] = [
    ("penetration", "m"),
    ("normal_force", "N"),
    ("friction_force", "N"),
    ("race_speed", "rad/s"),
    ("y", "m"),
    ("z", "m"),
    ("axial", "m"),
    ("whirl", "rad/s"),
    ("spin", "rad/s"),
];

/// An unknown of the DAE.
#[derive(Clone, Debug, PartialEq)]
pub struct Unknown {
    /// Its name, for tables and messages (`casing.x`, `amb_axial.controller.x0`,
    /// `amb_axial.control`).
    pub name: Text,
    /// What it belongs to.
    pub of: UnknownOf,
}

/// What an unknown belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnknownOf {
    /// Component `k` of a part of a body's motion.
    Body {
        /// The body.
        body: BodyId,
        /// Which part.
        part: BodyPart,
        /// Which component (0..3 for r and v, 0..4 for λ and λ̇).
        k: u8,
    },
    /// State `k` of a stage of a bearing's loop.
    BearingState {
        /// The bearing.
        bearing: BearingId,
        /// The stage, by index in [`STAGES`].
        stage: u8,
        /// Which state of the stage.
        k: u32,
    },
    /// A bearing's control signal, the amplifier's input ([`Bearing::control`]).
    BearingControl {
        /// The bearing.
        bearing: BearingId,
    },
    /// The hold of a bearing's amplifier command after a power loss ([`Bearing::hold`]).
    BearingHold {
        /// The bearing.
        bearing: BearingId,
    },
    /// The current of coil `k` of a bearing with a voltage limit, less its bias
    /// ([`Bearing::coils`]).
    BearingCoil {
        /// The bearing.
        bearing: BearingId,
        /// Which coil: 0 the +axis side's (or the linear law's one), 1 the other.
        k: u8,
    },
    /// The spin of a touchdown bearing's race ([`Touchdown::race`]).
    RaceSpeed {
        /// The touchdown bearing.
        touchdown: TouchdownId,
    },
    /// The multiplier of equation `k` of a constraint.
    Multiplier {
        /// The constraint.
        constraint: ConstraintId,
        /// μ (positions) or η (velocities).
        level: Level,
        /// Which equation.
        k: u32,
    },
}

/// A part of a body's motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyPart {
    /// The position r.
    Position,
    /// The quaternion λ.
    Orientation,
    /// The velocity v.
    Velocity,
    /// The quaternion's rate λ̇.
    Rate,
}

/// The level of a constraint's multiplier.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// μ, of the position constraint Φ = 0.
    Position,
    /// η, of the velocity constraint Φ_q w + Φ_t = 0.
    Velocity,
}

/// The body-frame angular velocity ω' = 2 vec(λ* ⊗ λ̇) of a body whose orientation is the
/// unit quaternion λ, with rate λ̇ (its magnitude is that of the global angular velocity).
pub fn body_angular_velocity(l: [f64; 4], ld: [f64; 4]) -> [f64; 3] {
    // The vector part of the Hamilton product p ⊗ q with p = λ*, q = λ̇.
    let (p, q) = ([l[0], -l[1], -l[2], -l[3]], ld);
    [
        2.0 * (p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]),
        2.0 * (p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]),
        2.0 * (p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]),
    ]
}

impl Description {
    /// The bodies that spin at t = 0 at the params' defaults, with their spin rates, rad/s:
    /// those whose initial angular velocity is not zero. (A model whose params were set
    /// since may spin otherwise: its initial values tell.)
    pub fn spinning_bodies(&self) -> impl Iterator<Item = (BodyId, f64)> + '_ {
        self.bodies.iter().enumerate().filter_map(|(i, b)| {
            let rate = b.initial_spin.iter().map(|w| w * w).sum::<f64>().sqrt();
            (rate > 0.0).then_some((BodyId(i as u32), rate))
        })
    }

    /// The params that set a shaft's spin, each once, in the order of the shafts.
    pub fn spin_params(&self) -> Vec<ParamId> {
        let mut params: Vec<ParamId> = Vec::new();
        for p in self.shafts.iter().filter_map(|s| s.spin.param) {
            if !params.contains(&p.param) {
                params.push(p.param);
            }
        }
        params
    }

    /// The param named `name`.
    pub fn param(&self, name: &str) -> Option<ParamId> {
        let i = self.params.iter().position(|p| p.name == name)?;
        Some(ParamId(i as u32))
    }

    /// The frame named `name`.
    pub fn frame(&self, name: &str) -> Option<FrameId> {
        let i = self.frames.iter().position(|f| f.name == name)?;
        Some(FrameId(i as u32))
    }

    /// The bearing named `name`.
    pub fn bearing(&self, name: &str) -> Option<BearingId> {
        let i = self.bearings.iter().position(|b| b.name == name)?;
        Some(BearingId(i as u32))
    }
}
