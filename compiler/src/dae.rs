//! The DAE IR: what lowering makes of a checked model and every later stage reads (DESIGN §3).
//!
//! Unknowns, per free body i: q_i = [r_i, λ_i] (7) and w_i (7); per scalar constraint k: a
//! multiplier μ_k and a GGL multiplier η_k. Equations, in GGL index-2 form:
//!
//! ```text
//! q̇ − w − Φ_qᵀ η              = 0   (kinematic rows, at the q unknowns)
//! M(q) ẇ + Q(q, w) − P + Φ_qᵀ μ = 0   (dynamic rows, at the w unknowns)
//! Φ(q, t)                      = 0   (at the μ unknowns)
//! Φ_q w + Φ_t                  = 0   (at the η unknowns)
//! ```
//!
//! with M_i = diag(m I, 4 GᵀJG) and Q = (V − ½Vᵀ) q̇, V = ∂(M q̇)/∂q, derived symbolically.
//!
//! Each element kind is one [`Kernel`]: a DAG over *side* inputs (the pose q, its rate, the
//! velocity v and acceleration a of each body or frame the element touches), its own unknowns
//! (multipliers), per-instance data (masses, offsets, axes: functions of the params, computed
//! by the model's [`Program`] of data), params and time. An [`Instance`] binds a kernel to the
//! model: which bodies or frames are its sides, where its own unknowns and data are. The same
//! kernel therefore serves every instance of its kind, whether its sides are bodies or
//! prescribed frames. Loads and outputs, whose expressions differ per instance, get a kernel
//! each.
//!
//! A [`Dae`] holds the model's [`Description`], the differential flags of its unknowns, the
//! data [`Program`] (per-instance data from the params), the frames' motion programs, the
//! bodies' places in the unknowns, the kernels and their instances. Unknowns in order: 14 per
//! body (q, w), the bearings' loop unknowns (each bearing's transfer-function states, then its
//! control signal), then μ and η of every scalar constraint. After
//! `lower`, a kernel has its residual rows and acceleration-level constraints;
//! [`crate::differentiate`] adds its Jacobian; [`crate::cse`] schedules all three as
//! instruction tapes for the interpreter and the emitter.

use std::fmt;

use mbd_contract::Description;
pub use mbd_contract::description::{BodyId, FrameId};

use crate::dag::{Dag, ExprId};

/// Why a checked model could not be lowered.
#[derive(Clone, Debug, PartialEq)]
pub enum LowerError {
    /// The model uses an element the compiler cannot lower yet.
    Unsupported(String),
    /// A compiler bug: the checker let through what lowering cannot handle.
    Internal(String),
}

impl fmt::Display for LowerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LowerError::Unsupported(what) => write!(f, "not supported yet: {what}"),
            LowerError::Internal(what) => write!(f, "internal compiler error: {what}"),
        }
    }
}

impl std::error::Error for LowerError {}

/// Which part of a side's motion an input is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// The pose q = [r, λ] (y of a body's q block).
    Q,
    /// Its rate q̇ (y' of the q block).
    QDot,
    /// The velocity variable w (y of the w block; a frame's q̇).
    V,
    /// Its rate ẇ (y' of the w block; a frame's q̈).
    A,
}

/// What a kernel input stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Component `k` (0..7) of `part` of side `side`.
    Side {
        /// Which side.
        side: Side,
        /// Which part.
        part: Part,
        /// Which component.
        k: usize,
    },
    /// The element's own unknown `k` (its value, or its rate if `rate`): multipliers μ, η,
    /// then loop unknowns (a bearing's transfer-function states, then its control signal,
    /// whose rate no kernel reads).
    Own {
        /// Which.
        k: usize,
        /// y' rather than y.
        rate: bool,
    },
    /// Own unknown `k` of another instance (an output or load that reads a bearing's loop
    /// states and control signal).
    Other {
        /// The instance.
        instance: InstanceId,
        /// Which of its own unknowns.
        k: usize,
    },
    /// Per-instance data slot `k`.
    Data(usize),
    /// Param `k` (source order).
    Param(usize),
    /// Time.
    Time,
    /// Signal `signal`'s value (`order` 0), rate (1) or second rate (2) at the time.
    Signal {
        /// Which signal (description order).
        signal: usize,
        /// Which derivative.
        order: usize,
    },
}

/// Where a kernel's residual output goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    /// Kinematic row `k` of side `side` (dropped for frames).
    Kin {
        /// Which side.
        side: Side,
        /// Which component.
        k: usize,
    },
    /// Dynamic row `k` of side `side` (dropped for frames).
    Dyn {
        /// Which side.
        side: Side,
        /// Which component.
        k: usize,
    },
    /// The element's position constraint `k` (the row of its μ_k).
    Position(usize),
    /// The element's velocity constraint `k` (the row of its η_k).
    Velocity(usize),
    /// The equation of the element's loop unknown `k` (the row of that unknown): a
    /// transfer-function state's ẋ − (A x + B u), or a control signal's u − y_c.
    State(usize),
    /// Output column `k` of the element (outputs only).
    Output(usize),
    /// Root function `k` of the element (root kernels only).
    Root(usize),
}

/// One element kind's equations.
#[derive(Clone, Debug)]
pub struct Kernel {
    /// A name for generated code and messages (`body`, `joint_revolute`, `force_shaker`).
    pub name: String,
    /// What it is and where it comes from.
    pub doc: String,
    /// The expressions.
    pub dag: Dag,
    /// What each DAG input is, by [`crate::dag::VarId::index`].
    pub inputs: Vec<Input>,
    /// Residual outputs and where each goes.
    pub residual: Vec<(Row, ExprId)>,
    /// ∂residual\[row\]/∂input for every input that is an unknown or its rate.
    pub jacobian: Vec<(usize, usize, ExprId)>,
    /// The acceleration-level constraints (the second time derivative of each position
    /// constraint), for consistent initialisation: (local constraint, expression).
    pub accel: Vec<(usize, ExprId)>,
    /// Number of sides.
    pub sides: usize,
    /// Number of own unknowns: 2 m multipliers (μ then η), then the loop unknowns.
    pub own: usize,
    /// Number of own loop unknowns (the last of the own unknowns): a bearing's
    /// transfer-function states, then its control signal.
    pub states: usize,
    /// Number of data slots.
    pub data: usize,
}

impl Kernel {
    /// Number of scalar constraints m of an instance.
    pub fn constraints(&self) -> usize {
        (self.own - self.states) / 2
    }
}

/// What a side of an instance is bound to, by the numbering the model's description uses too.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideRef {
    /// A body of [`Dae::bodies`].
    Body(BodyId),
    /// A frame of [`Dae::frames`] (frame 0 is ground).
    Frame(FrameId),
}

/// An index newtype into one list: `index()` and `Index<$name> for $container`.
macro_rules! index_id {
    ($(#[$doc:meta])* $name:ident: $container:ident.$list:ident[$item:ident]) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub struct $name(pub u32);

        impl $name {
            /// The index.
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl std::ops::Index<$name> for $container {
            type Output = $item;
            fn index(&self, id: $name) -> &$item {
                &self.$list[id.index()]
            }
        }
    };
}

index_id!(
    /// A side of a kernel (0 for a one-sided element; 0 and 1, marker I and J, for a two-sided
    /// one): its index into each instance's [`Instance::sides`].
    Side: Instance.sides[SideRef]
);
index_id!(
    /// A kernel, by its index in [`Dae::kernels`].
    KernelId: Dae.kernels[Kernel]
);
index_id!(
    /// An instance, by its index in [`Dae::instances`].
    InstanceId: Dae.instances[Instance]
);

impl Side {
    /// The first side (marker I, or the only one).
    pub const FIRST: Side = Side(0);
}

/// A kernel applied to one element.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Its kernel.
    pub kernel: KernelId,
    /// The element's name.
    pub name: String,
    /// What each side is.
    pub sides: Vec<SideRef>,
    /// Global unknowns of its own unknowns.
    pub own: Vec<usize>,
    /// Global data slot of each local data slot.
    pub data: Vec<usize>,
    /// First global constraint index (its μ_k is unknown `mu + constraint + k`).
    pub constraint: usize,
    /// First of its loop unknowns, counted over all instances' ([`Dae::states`]).
    pub state: usize,
    /// First output column.
    pub output: usize,
    /// First root function ([`Description::roots`](mbd_contract::Description)).
    pub root: usize,
    /// The item it comes from.
    pub span: mbd_dsl::Span,
}

/// A straight-line program over params (and time and signals, for frames).
#[derive(Clone, Debug, Default)]
pub struct Program {
    /// The expressions.
    pub dag: Dag,
    /// What each input is (params, time and signals only).
    pub inputs: Vec<Input>,
    /// The outputs.
    pub outputs: Vec<ExprId>,
}

impl Program {
    /// The values of the program's inputs: params from `params`, the signals' values (3
    /// each) from `signals`, time `t`.
    pub fn input_values<'a>(
        inputs: &'a [Input],
        params: &'a [f64],
        signals: &'a [f64],
        t: f64,
    ) -> impl Iterator<Item = f64> + 'a {
        inputs.iter().map(move |i| match *i {
            Input::Param(p) => params.get(p).copied().unwrap_or(f64::NAN),
            Input::Signal { signal, order } => {
                signals.get(3 * signal + order).copied().unwrap_or(f64::NAN)
            }
            _ => t,
        })
    }

    /// Evaluates the program once (allocating; for compile-time use), with every signal
    /// zero.
    pub fn eval(&self, params: &[f64], t: f64) -> Vec<f64> {
        let tape = crate::dag::Tape::new(&self.dag, &self.outputs);
        let signals = vec![0.0; 3 * self.signals()];
        let inputs: Vec<f64> = Program::input_values(&self.inputs, params, &signals, t).collect();
        let mut scratch = vec![0.0; tape.ops.len()];
        let mut out = vec![0.0; tape.outputs.len()];
        tape.eval(&inputs, &mut scratch, &mut out);
        out
    }

    /// One more than the largest signal the program reads.
    fn signals(&self) -> usize {
        let reads = self.inputs.iter().filter_map(|i| match *i {
            Input::Signal { signal, .. } => Some(signal + 1),
            _ => None,
        });
        reads.max().unwrap_or(0)
    }
}

/// A free rigid body's place in the unknowns and its initial values.
#[derive(Clone, Debug)]
pub struct BodyLayout {
    /// Its name (`rotor`, or `shaft[3]` for a node).
    pub name: String,
    /// Index of q_0 (its q block is 7 unknowns from here, then the w block).
    pub q: usize,
    /// Data slots of its initial q (7) and w (7).
    pub initial: usize,
}

/// A frame with prescribed motion: a program from (t, params) to q (7), q̇ (7), q̈ (7).
#[derive(Clone, Debug)]
pub struct FrameLayout {
    /// `ground` or the frame's name.
    pub name: String,
    /// Its motion.
    pub motion: Program,
}

/// The lowered model: unknowns, kernels and their instances.
#[derive(Clone, Debug)]
pub struct Dae {
    /// What the model is: its params, bodies, shafts, bearings, outputs and unknowns.
    pub description: Description,
    /// Which unknowns are differential (not multipliers or control signals).
    pub differential: Vec<bool>,
    /// The per-instance data, from the params.
    pub data: Program,
    /// The frames; frame 0 is ground.
    pub frames: Vec<FrameLayout>,
    /// The bodies.
    pub bodies: Vec<BodyLayout>,
    /// The element kernels.
    pub kernels: Vec<Kernel>,
    /// Their instances.
    pub instances: Vec<Instance>,
    /// Number of scalar constraints.
    pub constraints: usize,
    /// Index of μ_0 (η_0 follows the μs).
    pub mu: usize,
    /// The bearings' loop unknowns (transfer-function states and control signals,
    /// [`mbd_contract::Layout::states`]): after the bodies, before the multipliers.
    pub states: std::ops::Range<usize>,
    /// The instance of each unbalance, in the description's order.
    pub unbalances: Vec<usize>,
    /// The ruled data values the runtime checks whenever a param is set.
    pub checks: Vec<mbd_contract::Check>,
    /// The first data slot of each item's data, and the item as messages name it.
    pub data_owners: Vec<(usize, mbd_contract::Text)>,
    /// The first instance of each item's instances, and the item as messages name it.
    pub instance_owners: Vec<(usize, mbd_contract::Text)>,
}

/// A model as `lower` leaves it: its kernels without their Jacobians, for
/// [`crate::differentiate`], which makes the [`Dae`] the later stages take.
#[derive(Clone, Debug)]
pub struct Lowered(pub(crate) Dae);

impl Lowered {
    /// The model so far (its kernels' Jacobians empty).
    pub fn dae(&self) -> &Dae {
        &self.0
    }
}

impl Dae {
    /// Index of η_0.
    pub fn eta(&self) -> usize {
        self.mu + self.constraints
    }

    /// Number of unknowns.
    pub fn n_unknowns(&self) -> usize {
        self.description.unknowns.len()
    }

    /// The params' defaults, in order.
    pub fn defaults(&self) -> Vec<f64> {
        self.description.params.iter().map(|p| p.default).collect()
    }
}
