//! Lowering of the rotor-bearing elements (Eq. 6–19): shafts elaborated into lumped bodies and
//! beams, the two-marker force elements (beam, mount), magnetic bearings with their control
//! loops, and unbalances.
//!
//! # Two-marker force elements (Eq. 6–9)
//!
//! A beam or mount acts between marker I on side 0 and marker J on side 1. With A the bodies'
//! rotations, s their marker points, R_I, R_J constant element frames in each body's frame
//! (equal at t = 0: R_I = A_I(0)ᵀ A_J(0) R_J), B = A R and p = r + A s:
//!
//! ```text
//! Δr = B_Jᵀ (p_I − p_J) − Δr₀            relative displacement, J's element frame
//! Δθ = ½ vee(R − Rᵀ),  R = B_Jᵀ B_I      relative rotation (small), same frame
//! f  = −K [Δr; Δθ] − C [Δṙ; Δθ̇]          force and moment on I, element frame
//! ```
//!
//! with Δr₀ the initial value (the rest state is the initial configuration; [L, 0, 0] for a
//! beam) and the rates exact time derivatives along q̇ = w. A rigid motion of both markers
//! keeps Δr and R, so it produces no force however large. The force F = B_J f_r and moment
//! T = B_J f_θ act on I at its marker; J gets −F and −T − (p_I − p_J) × F (Eq. 9), so the
//! element is in equilibrium and momentum is conserved.
//!
//! The beam's K is the 6×6 Timoshenko cantilever stiffness of its free end (I), clamped at J,
//! with φ = 12 E I/(κ G A L²) per bending plane:
//!
//! ```text
//! f_x = −EA/L Δx                          m_x = −GJ/L Δθ_x
//! [f_y; m_z] = −c_z [12  −6L; −6L (4+φ_y)L²] [Δy; Δθ_z]    c_z = E I_z/(L³(1+φ_y))
//! [f_z; m_y] = −c_y [12   6L;  6L (4+φ_z)L²] [Δz; Δθ_y]    c_y = E I_y/(L³(1+φ_z))
//! ```
//!
//! whose compliance gives the tip deflection P L³/(3EI) + P L/(κ G A) exactly; C = β K
//! (stiffness-proportional Rayleigh damping). A mount's K and C are diagonal, in J's frame.
//!
//! # A bearing's faults and limits (issue 23)
//!
//! A bearing's optional `power_loss = T_p` (with `coil_time_constant = τ`), `max_current =
//! I_max`, `max_voltage = V_max` (with `coil_inductance = L`, `coil_resistance = R` and
//! `current_bandwidth = ω_c`) and `sensor_failure = T_s` change its loop, with σ_T(t) =
//! 1 − step(T − t) (0 until T, 1 after) and i_c = G_p u the amplifier's command:
//!
//! ```text
//! e   = (1 − σ_Ts) G_s x                           the sensor's signal, lost after T_s
//! i_h = (1 − σ_Tp) i_c + σ_Tp h                    the command, held after T_p
//! 0   = (1 − σ_Tp)(h − i_c) + σ_Tp ḣ               the hold: i_c, then keeps its value
//! s   = exp(−max(t − T_p, 0)/max(τ, MIN_POSITIVE)) the power's envelope: 1, then e^{−(t−T_p)/τ}
//! ```
//!
//! The hold is algebraic (like the control signal, it has no error test of its own: it equals
//! the command, which holds none), set with the initial values, and switches to ḣ = 0 at the
//! power loss's root, where the integrators restart. The hold is its own unknown
//! rather than i_c − h with h accumulating the command's change after T_p: the command of a
//! loop whose rotor falls grows to thousands of amperes, and the coils' current would be the
//! difference of two such numbers. The coils are commanded the held command, limited (lim:
//! min and max, the identity without `max_current`): the nonlinear law's pair I₊* =
//! lim(I₀ − i₀ − i_h), I₋* = lim(I₀ + i₀ + i_h) (lim to [0, I_max]: a unidirectional
//! amplifier), the linear law's one i* = lim(i₀ + i_h) (to ±I_max). Without a voltage limit
//! the coils carry their commands; with one each coil's current is an unknown (counted from
//! its bias I₀ ∓ i₀, or i₀: zero at the start) behind a current loop, and needs no hold, as
//! it holds itself:
//!
//! ```text
//! L di/dt = (1 − σ_Tp)(V − R i),   V = clamp(L ω_c (i* − i) + R i, −V_max, V_max)
//! ```
//!
//! (within the limit i follows i* as 1/(1 + s/ω_c)). The law then takes the currents carried,
//! scaled by s:
//!
//! ```text
//! nonlinear  F = k [(s I₊)²/(δ₀ − x)² − (s I₋)²/(δ₀ + x)²],   current = s ((I₋ − I₊)/2 − i₀)
//! linear     F = s² (k_x x − k_i i),                          current = s (i − i₀)
//! ```
//!
//! (the linear law is Eq. 10's tangent: k_x ∝ I₀² + i₀² and k_i i ∝ I₀ i, so scaling every
//! coil current by s scales it by s²). Without faults both are Eq. 10 and 11 at i_c. The
//! switches are root functions of a second instance of the bearing ([`fault_root_names`]):
//! t − T_p, t − T_s and the limits' kinks, each positive inside its limit and 1 after a power
//! loss (no limit switches then).

use std::collections::HashMap;

use mbd_contract::Rule;
use mbd_contract::description as d;
use mbd_dsl::Span;
use mbd_dsl::ast::{Entry, Expr, ExprKind, Field, Item, ItemKind};

use super::describe::{BearingNotes, DiskNotes, SectionNotes, ShaftNotes};
use super::expr::{Env, Lowerer, SymVal};
use super::sym::{M3, Quat, Sym, V3, transpose};
use super::transfer::lower_transfer;
use super::{
    BodyInit, Builder, DataEnv, Input, Instance, Kernel, KernelDraft, KernelEnv, LowerError,
    Program, Row, SideSyms, identity, items,
};
use crate::dae::{InstanceId, Side, SideRef};
use crate::dag::{Dag, ExprId, Func, Func2, VarId};
use crate::model::{BearingFaults, BodyRef, Law, Link, Load, Marker, Owner};

pub(super) type R<T> = Result<T, LowerError>;

pub(super) fn internal(what: &str) -> LowerError {
    LowerError::Internal(format!(
        "lowering met {what}, which the checker should have rejected"
    ))
}

/// The permeability of vacuum as the paper takes it, 4π·10⁻⁷ N/A².
const MU0: f64 = 4e-7 * std::f64::consts::PI;

/// The two kinds of two-marker force element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LinkKind {
    /// Timoshenko beam: data K (8 numbers) and β.
    Beam,
    /// Bushing: diagonal stiffness and damping, translational and rotational (12 numbers).
    Mount,
}

impl LinkKind {
    /// Data slots after the geometry (s_I, s_J, R_I, R_J, Δr₀: 27).
    fn law_slots(self) -> usize {
        match self {
            LinkKind::Beam => 9,
            LinkKind::Mount => 12,
        }
    }
}

/// A section's properties: area, second moments about the element's y and z axes, torsion
/// constant, shear factor.
#[derive(Clone, Copy, Debug)]
struct Section {
    area: ExprId,
    iy: ExprId,
    iz: ExprId,
    j: ExprId,
    kappa: ExprId,
}

/// A material: E, G, ρ and Poisson's ratio ν = E/(2G) − 1.
#[derive(Clone, Copy, Debug)]
struct Material {
    e: ExprId,
    g: ExprId,
    rho: ExprId,
    nu: ExprId,
}

/// A bearing's force law over DAG expressions.
#[derive(Clone, Copy, Debug)]
pub(crate) enum LawCoefs {
    /// F = k_x x − k_i i_c + F₀ (Eq. 11; F₀ = −k_i i₀ carries a static load).
    Linear {
        /// k_x, N/m.
        kx: ExprId,
        /// k_i, N/A.
        ki: ExprId,
        /// F₀, N.
        f0: ExprId,
    },
    /// F = k [(I₀ − i₀ − i_c)²/(δ₀ − x)² − (I₀ + i₀ + i_c)²/(δ₀ + x)²], k = μ₀AN²/4 (Eq. 10).
    Nonlinear {
        /// k = μ₀AN²/4.
        k: ExprId,
        /// Bias current I₀.
        bias: ExprId,
        /// Static current i₀.
        offset: ExprId,
        /// Air gap δ₀.
        gap: ExprId,
    },
}

impl LawCoefs {
    fn values(&self) -> Vec<ExprId> {
        match *self {
            LawCoefs::Linear { kx, ki, f0 } => vec![kx, ki, f0],
            LawCoefs::Nonlinear {
                k,
                bias,
                offset,
                gap,
            } => vec![k, bias, offset, gap],
        }
    }

    fn from_values(law: Law, v: &[ExprId]) -> LawCoefs {
        match law {
            Law::Linear => LawCoefs::Linear {
                kx: v[0],
                ki: v[1],
                f0: v[2],
            },
            Law::Nonlinear => LawCoefs::Nonlinear {
                k: v[0],
                bias: v[1],
                offset: v[2],
                gap: v[3],
            },
        }
    }

    fn slots(law: Law) -> usize {
        match law {
            Law::Linear => 3,
            Law::Nonlinear => 4,
        }
    }

    /// The force along the axis on the rotor at gap x and control current i_c.
    fn force(&self, dag: &mut Dag, x: ExprId, ic: ExprId) -> ExprId {
        match *self {
            LawCoefs::Linear { kx, ki, f0 } => {
                let a = dag.mul(kx, x);
                let b = dag.mul(ki, ic);
                let ab = dag.sub(a, b);
                dag.add(ab, f0)
            }
            LawCoefs::Nonlinear {
                k,
                bias,
                offset,
                gap,
            } => {
                let i = dag.add(offset, ic);
                let upper = dag.sub(bias, i);
                let lower = dag.add(bias, i);
                pair_force(dag, k, gap, x, upper, lower)
            }
        }
    }
}

impl LawCoefs {
    /// The currents the amplifier commands its coils for the command i_c held as `held`,
    /// limited by `limit` (module docs, faults): the nonlinear law's pair I₀ ∓ (i₀ + i_h) each
    /// within [0, I_max], the linear law's one current i₀ + i_h within ±I_max; and the limit's
    /// kinks (positive inside it; [`kink_names`]).
    fn commands(
        &self,
        dag: &mut Dag,
        held: ExprId,
        offset: ExprId,
        limit: Option<ExprId>,
    ) -> (Vec<ExprId>, Vec<ExprId>) {
        let clamp = |dag: &mut Dag, c: ExprId, low: ExprId, high: ExprId| {
            let above = dag.call2(Func2::Max, c, low);
            dag.call2(Func2::Min, above, high)
        };
        let i = dag.add(offset, held);
        match (*self, limit) {
            (LawCoefs::Linear { .. }, None) => (vec![i], Vec::new()),
            (LawCoefs::Linear { .. }, Some(max)) => {
                let low = dag.neg(max);
                let up = dag.sub(max, i);
                let down = dag.add(max, i);
                (vec![clamp(dag, i, low, max)], vec![up, down])
            }
            (LawCoefs::Nonlinear { bias, .. }, limit) => {
                // The coil on the +axis side carries I₀ − i, the other I₀ + i.
                let plus = dag.sub(bias, i);
                let minus = dag.add(bias, i);
                match limit {
                    None => (vec![plus, minus], Vec::new()),
                    Some(max) => {
                        let zero = dag.constant(0.0);
                        let plus_room = dag.sub(max, plus);
                        let minus_room = dag.sub(max, minus);
                        let kinks = vec![plus_room, plus, minus_room, minus];
                        let coils = vec![clamp(dag, plus, zero, max), clamp(dag, minus, zero, max)];
                        (coils, kinks)
                    }
                }
            }
        }
    }

    /// The current each coil's unknown is counted from, at i_c = 0 (module docs, faults): the
    /// nonlinear law's I₀ ∓ i₀, the linear law's i₀.
    fn biases(&self, dag: &mut Dag, offset: ExprId) -> Vec<ExprId> {
        match *self {
            LawCoefs::Linear { .. } => vec![offset],
            LawCoefs::Nonlinear { bias, .. } => vec![dag.sub(bias, offset), dag.add(bias, offset)],
        }
    }

    /// The control current and the force at gap x of the coils' currents `coils` (those of
    /// [`LawCoefs::commands`]) scaled by the power's envelope: the nonlinear law's
    /// k [I₊²/(δ₀ − x)² − I₋²/(δ₀ + x)²] with the current (I₋ − I₊)/2 − s i₀, the linear law's
    /// s² (k_x x − k_i i) with s (i − i₀).
    fn delivered(
        &self,
        dag: &mut Dag,
        x: ExprId,
        coils: &[ExprId],
        offset: ExprId,
        envelope: Option<ExprId>,
    ) -> R<(ExprId, ExprId)> {
        let scaled = |dag: &mut Dag, c: ExprId| match envelope {
            Some(s) => dag.mul(s, c),
            None => c,
        };
        match (*self, coils) {
            (LawCoefs::Linear { kx, ki, .. }, &[i]) => {
                let kxx = dag.mul(kx, x);
                let kii = dag.mul(ki, i);
                let force = dag.sub(kxx, kii);
                let control = dag.sub(i, offset);
                // Every coil current scaled by s: k_x ∝ I₀², k_i i ∝ I₀ i, so F ∝ s².
                let force = match envelope {
                    Some(s) => {
                        let s2 = dag.powi(s, 2);
                        dag.mul(s2, force)
                    }
                    None => force,
                };
                Ok((scaled(dag, control), force))
            }
            (LawCoefs::Nonlinear { k, gap, .. }, &[plus, minus]) => {
                let plus = scaled(dag, plus);
                let minus = scaled(dag, minus);
                let force = pair_force(dag, k, gap, x, plus, minus);
                // The control part of the pair's differential current, (I₋ − I₊)/2 − s i₀.
                let half = dag.constant(0.5);
                let difference = dag.sub(minus, plus);
                let differential = dag.mul(half, difference);
                let static_part = scaled(dag, offset);
                let current = dag.sub(differential, static_part);
                Ok((current, force))
            }
            _ => Err(internal("a bearing's coils other than its law's")),
        }
    }
}

/// The names of a bearing's root functions after its own (`amb.power_loss`): the fault
/// times, the current limit's kinks, then the voltage limit's, each positive inside its
/// limit: for the linear law I_max ∓ (i₀ + i_c), for the nonlinear law I_max − I₊, I₊,
/// I_max − I₋, I₋ (I₊ = I₀ − i₀ − i_c the command of the coil on the +axis side, I₋ =
/// I₀ + i₀ + i_c the other's); V_max ∓ V of each coil's current loop.
pub(crate) fn fault_root_names(law: Law, faults: BearingFaults) -> Vec<&'static str> {
    let mut names = Vec::new();
    if faults.power_loss {
        names.push("power_loss");
    }
    if faults.sensor_failure {
        names.push("sensor_failure");
    }
    if faults.max_current {
        names.extend(kink_names(law));
    }
    if faults.max_voltage {
        names.extend(match law {
            Law::Linear => &["voltage_up", "voltage_down"][..],
            Law::Nonlinear => &[
                "voltage_up+",
                "voltage_down+",
                "voltage_up-",
                "voltage_down-",
            ],
        });
    }
    names
}

/// The current limit's kinks, in the order [`LawCoefs::commands`] gives them.
fn kink_names(law: Law) -> &'static [&'static str] {
    match law {
        Law::Linear => &["saturation+", "saturation-"],
        Law::Nonlinear => &["saturation+", "cutoff+", "saturation-", "cutoff-"],
    }
}

/// The coils of a bearing's voltage limit (module docs, faults).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Coils {
    /// V_max.
    pub max_voltage: ExprId,
    /// L.
    pub inductance: ExprId,
    /// R.
    pub resistance: ExprId,
    /// ω_c.
    pub bandwidth: ExprId,
}

/// A bearing's faults and limits over DAG expressions (module docs, faults).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FaultCoefs {
    /// The power loss's time T_p and the coil time constant τ.
    pub power: Option<(ExprId, ExprId)>,
    /// The current limit I_max.
    pub limit: Option<ExprId>,
    /// The voltage limit and the coils.
    pub voltage: Option<Coils>,
    /// The sensor failure's time T_s.
    pub sensor: Option<ExprId>,
    /// The static current i₀ (the linear law keeps only F₀ = −k_i i₀), with any fault.
    pub offset: Option<ExprId>,
}

impl FaultCoefs {
    /// The data slots: those of the faults given, then i₀ (none without faults).
    fn values(&self, faults: BearingFaults) -> Vec<ExprId> {
        let power = self.power.into_iter().flat_map(|(t, tau)| [t, tau]);
        let voltage = self
            .voltage
            .into_iter()
            .flat_map(|c| [c.max_voltage, c.inductance, c.resistance, c.bandwidth]);
        let offset = self.offset.filter(|_| faults.any());
        power
            .chain(self.limit)
            .chain(voltage)
            .chain(self.sensor)
            .chain(offset)
            .collect()
    }

    fn from_values(faults: BearingFaults, v: &[ExprId]) -> R<FaultCoefs> {
        if v.len() != Self::slots(faults) {
            return Err(internal("a bearing's fault data of another length"));
        }
        let mut at = 0;
        let mut take = |n: usize| {
            let slots = &v[at..at + n];
            at += n;
            slots
        };
        let power = faults.power_loss.then(|| {
            let s = take(2);
            (s[0], s[1])
        });
        let limit = faults.max_current.then(|| take(1)[0]);
        let voltage = faults.max_voltage.then(|| {
            let s = take(4);
            Coils {
                max_voltage: s[0],
                inductance: s[1],
                resistance: s[2],
                bandwidth: s[3],
            }
        });
        let sensor = faults.sensor_failure.then(|| take(1)[0]);
        let offset = faults.any().then(|| take(1)[0]);
        Ok(FaultCoefs {
            power,
            limit,
            voltage,
            sensor,
            offset,
        })
    }

    fn slots(faults: BearingFaults) -> usize {
        2 * usize::from(faults.power_loss)
            + usize::from(faults.max_current)
            + 4 * usize::from(faults.max_voltage)
            + usize::from(faults.sensor_failure)
            + usize::from(faults.any())
    }

    /// The power's envelope s(t) = exp(−max(t − T_p, 0)/max(τ, MIN_POSITIVE)): 1 until T_p,
    /// e^{−(t − T_p)/τ} after, and 0 after T_p for τ = 0 (the quotient overflows to ∞,
    /// never 0/0).
    fn envelope(&self, dag: &mut Dag, t: ExprId) -> Option<ExprId> {
        let (at, tau) = self.power?;
        let since = dag.sub(t, at);
        let zero = dag.constant(0.0);
        let since = dag.call2(Func2::Max, since, zero);
        let tiny = dag.constant(f64::MIN_POSITIVE);
        let tau = dag.call2(Func2::Max, tau, tiny);
        let ratio = dag.div(since, tau);
        let exponent = dag.neg(ratio);
        Some(dag.call(Func::Exp, exponent))
    }
}

/// Eq. 10's force of a coil pair carrying `upper` (the coil on the +axis side) and `lower`:
/// k [upper²/(δ₀ − x)² − lower²/(δ₀ + x)²].
fn pair_force(
    dag: &mut Dag,
    k: ExprId,
    gap: ExprId,
    x: ExprId,
    upper: ExprId,
    lower: ExprId,
) -> ExprId {
    let g_minus = dag.sub(gap, x);
    let g_plus = dag.add(gap, x);
    let pull = |dag: &mut Dag, i: ExprId, g: ExprId| {
        let r = dag.div(i, g);
        dag.powi(r, 2)
    };
    let a = pull(dag, upper, g_minus);
    let b = pull(dag, lower, g_plus);
    let d = dag.sub(a, b);
    dag.mul(k, d)
}

/// σ(t) = 1 for t > `at`, 0 until then: 1 − step(at − t).
fn after(dag: &mut Dag, t: ExprId, at: ExprId) -> ExprId {
    let left = dag.sub(at, t);
    let before = dag.call(Func::Step, left);
    let one = dag.constant(1.0);
    dag.sub(one, before)
}

/// One stage of a bearing's loop (sensor, controller or amplifier) in controllable canonical
/// form: ẋ_k = x_{k+1} (k < n − 1), ẋ_{n−1} = u − Σ a_k x_k, y = Σ c_k x_k + d u.
#[derive(Clone, Debug)]
pub(crate) struct Stage {
    /// a_0 … a_{n−1} of the monic denominator.
    pub den: Vec<ExprId>,
    /// C.
    pub c: Vec<ExprId>,
    /// D.
    pub d: ExprId,
    /// The leading denominator coefficient divided by (nonzero at run time).
    pub leading: ExprId,
}

impl Stage {
    fn order(&self) -> usize {
        self.den.len()
    }

    /// The output and the state rates for input `u` and states `x`.
    fn run(&self, dag: &mut Dag, x: &[ExprId], u: ExprId) -> (ExprId, Vec<ExprId>) {
        let n = self.order();
        let du = dag.mul(self.d, u);
        let terms: Vec<ExprId> = (0..n).map(|k| dag.mul(self.c[k], x[k])).collect();
        let y = dag.sum(terms.into_iter().chain([du]));
        let mut rates: Vec<ExprId> = x.iter().skip(1).copied().collect();
        if n > 0 {
            let terms: Vec<ExprId> = (0..n).map(|k| dag.mul(self.den[k], x[k])).collect();
            let ax = dag.sum(terms);
            rates.push(dag.sub(u, ax));
        }
        (y, rates)
    }
}

/// What a bearing's kernel needs: the axis (unit, stator frame), the law, the loop and its
/// faults.
#[derive(Clone, Debug)]
pub(crate) struct BearingCoefs {
    /// Unit axis in the stator's frame.
    pub axis: V3,
    /// Force law.
    pub law: LawCoefs,
    /// Sensor, controller, amplifier.
    pub stages: [Stage; 3],
    /// Power loss, current limit, sensor failure.
    pub faults: FaultCoefs,
}

/// The bearing's signals: the loop's state rates, the controller's output, the amplifier's
/// command, the control current, the force, the limits' kinks and the coils' rates.
pub(super) struct BearingSignals {
    /// ẋ of every state, in stage order.
    pub rates: Vec<ExprId>,
    /// The controller's output y_c, which the control signal u follows (its row u − y_c).
    pub control: ExprId,
    /// The amplifier's output G_p u, the command i_c before the hold, the limit and the
    /// envelope, A.
    pub command: ExprId,
    /// Control current i_c as the coils carry it (module docs, faults), A.
    pub current: ExprId,
    /// Force on the rotor along the axis, N.
    pub force: ExprId,
    /// The current and voltage limits' kinks ([`fault_root_names`] after the times), empty
    /// without limits.
    pub kinks: Vec<ExprId>,
    /// With a voltage limit, the rates of the coils' currents.
    pub coil_rates: Vec<ExprId>,
}

/// What a bearing's faults read beyond the loop: the time (with a power loss or a sensor
/// failure), the hold h (with a power loss and no voltage limit) and the coils' currents
/// less their biases (with a voltage limit).
#[derive(Clone, Default)]
pub(super) struct FaultInputs {
    /// t.
    pub t: Option<ExprId>,
    /// h.
    pub hold: Option<ExprId>,
    /// The coils' unknowns.
    pub coils: Vec<ExprId>,
}

impl BearingCoefs {
    /// The loop and the force for gap `x`, loop states `states` and control signal `u`: the
    /// sensor and the controller take the gap to y_c = G_c G_s x (the sensor's signal zero
    /// after its failure), the amplifier takes u (not y_c) to the command i_c = G_p u, held
    /// after a power loss (the hold h), limited, scaled by the power's envelope, and the law gives
    /// the force of x and those coil currents (module docs, faults).
    fn signals(
        &self,
        dag: &mut Dag,
        gap: ExprId,
        states: &[ExprId],
        u: ExprId,
        inputs: FaultInputs,
    ) -> R<BearingSignals> {
        let [a, b, c] = self.orders();
        let [sensor, controller, amplifier] = &self.stages;
        let time = || {
            inputs
                .t
                .ok_or_else(|| internal("a bearing's fault without the time"))
        };
        let (e, mut rates) = sensor.run(dag, &states[..a], gap);
        let e = match self.faults.sensor {
            Some(at) => {
                // step(T_s − t): 1 until the failure, 0 after.
                let left = dag.sub(at, time()?);
                let healthy = dag.call(Func::Step, left);
                dag.mul(healthy, e)
            }
            None => e,
        };
        let (control, r) = controller.run(dag, &states[a..a + b], e);
        rates.extend(r);
        let (command, r) = amplifier.run(dag, &states[a + b..a + b + c], u);
        rates.extend(r);
        let faults = &self.faults;
        let Some(offset) = faults.offset else {
            // No faults: Eq. 10 or 11 at the command.
            let force = self.law.force(dag, gap, command);
            return Ok(BearingSignals {
                rates,
                control,
                command,
                current: command,
                force,
                kinks: Vec::new(),
                coil_rates: Vec::new(),
            });
        };
        let (envelope, lost) = match faults.power {
            Some((at, _)) => {
                let t = time()?;
                (faults.envelope(dag, t), Some(after(dag, t, at)))
            }
            None => (None, None),
        };
        let one = dag.constant(1.0);
        // The command until the power loss, the hold h after: (1 − σ) i_c + σ h (the coils'
        // own currents hold themselves under a voltage limit).
        let held = match (lost, faults.voltage, inputs.hold) {
            (Some(lost), None, Some(h)) => {
                let powered = dag.sub(one, lost);
                let live = dag.mul(powered, command);
                let kept = dag.mul(lost, h);
                dag.add(live, kept)
            }
            (Some(_), None, None) => return Err(internal("a power loss without its hold")),
            _ => command,
        };
        let (commands, mut kinks) = self.law.commands(dag, held, offset, faults.limit);
        let (coils, coil_rates) = match faults.voltage {
            None => (commands, Vec::new()),
            Some(v) => {
                if inputs.coils.len() != commands.len() {
                    return Err(internal("a voltage limit without its coils"));
                }
                let biases = self.law.biases(dag, offset);
                let (mut currents, mut coil_rates, mut limits) =
                    (Vec::new(), Vec::new(), Vec::new());
                let gain = dag.mul(v.inductance, v.bandwidth);
                let low = dag.neg(v.max_voltage);
                for ((&wanted, &bias), &d) in commands.iter().zip(&biases).zip(&inputs.coils) {
                    // L di/dt = clamp(L ω_c (i* − i) + R i, ±V_max) − R i, held after the
                    // power loss.
                    let i = dag.add(bias, d);
                    let error = dag.sub(wanted, i);
                    let drive = dag.mul(gain, error);
                    let ri = dag.mul(v.resistance, i);
                    let voltage = dag.add(drive, ri);
                    let above = dag.call2(Func2::Max, voltage, low);
                    let applied = dag.call2(Func2::Min, above, v.max_voltage);
                    let net = dag.sub(applied, ri);
                    let rate = dag.div(net, v.inductance);
                    let rate = match lost {
                        Some(lost) => {
                            let powered = dag.sub(one, lost);
                            dag.mul(powered, rate)
                        }
                        None => rate,
                    };
                    limits.push(dag.sub(v.max_voltage, voltage));
                    limits.push(dag.add(v.max_voltage, voltage));
                    currents.push(i);
                    coil_rates.push(rate);
                }
                kinks.extend(limits);
                (currents, coil_rates)
            }
        };
        let (current, force) = self.law.delivered(dag, gap, &coils, offset, envelope)?;
        Ok(BearingSignals {
            rates,
            control,
            command,
            current,
            force,
            kinks,
            coil_rates,
        })
    }

    fn orders(&self) -> [usize; 3] {
        self.stages.each_ref().map(Stage::order)
    }
}

/// Lowers bearing `index`'s axis, law and loop (with `env`'s params).
pub(crate) fn bearing_coefs(
    lower: &Lowerer<'_>,
    dag: &mut Dag,
    env: &mut dyn Env,
    index: usize,
) -> R<BearingCoefs> {
    let model = lower.model;
    let item = items(model, ItemKind::Bearing)
        .nth(index)
        .ok_or_else(|| internal("a bearing index"))?;
    let bearing = model
        .bearings
        .get(index)
        .ok_or_else(|| internal("a bearing index"))?;
    let law = bearing.law;
    let field = |name: &str| item.fields().find(|f| f.name.text == name);
    let scalar = |dag: &mut Dag, env: &mut dyn Env, name: &str| -> R<Option<ExprId>> {
        match field(name) {
            Some(f) => match lower.value(dag, env, &f.value)? {
                SymVal::Scalar(x) => Ok(Some(x)),
                _ => Err(internal(&format!("a bearing's `{name}` that is no scalar"))),
            },
            None => Ok(None),
        }
    };
    let axis = match element_arg(item, "axis") {
        Some(e) => match lower.value(dag, env, e)? {
            SymVal::Vec3(v) => unit(dag, v),
            _ => return Err(internal("a bearing axis that is no vector")),
        },
        None => return Err(internal("a bearing without an axis")),
    };
    let zero = dag.constant(0.0);
    let offset = scalar(dag, env, "static_current")?.unwrap_or(zero);
    let magnet = match scalar(dag, env, "mu0_a_n2")? {
        Some(c) => Some(c),
        None => match (scalar(dag, env, "pole_area")?, scalar(dag, env, "turns")?) {
            (Some(a), Some(n)) => {
                let mu0 = dag.constant(MU0);
                let n2 = dag.powi(n, 2);
                let an2 = dag.mul(a, n2);
                Some(dag.mul(mu0, an2))
            }
            _ => None,
        },
    };
    let bias = scalar(dag, env, "bias_current")?;
    let gap = scalar(dag, env, "air_gap")?;
    let quarter = dag.constant(0.25);
    let law = match (law, magnet, bias, gap) {
        (Law::Nonlinear, Some(c), Some(bias), Some(gap)) => LawCoefs::Nonlinear {
            k: dag.mul(quarter, c),
            bias,
            offset,
            gap,
        },
        (Law::Linear, _, _, _) => {
            let (kx, ki) = match (scalar(dag, env, "kx")?, scalar(dag, env, "ki")?) {
                (Some(kx), Some(ki)) => (kx, ki),
                _ => match (magnet, bias, gap) {
                    // The exact tangent of Eq. 10 at x = 0, i_c = 0:
                    // k_i = μ₀AN² I₀/δ₀², k_x = μ₀AN² (I₀² + i₀²)/δ₀³ (Eq. 11-12; i₀ = 0
                    // gives Eq. 12).
                    (Some(c), Some(bias), Some(gap)) => {
                        let g2 = dag.powi(gap, 2);
                        let g3 = dag.powi(gap, 3);
                        let ci = dag.mul(c, bias);
                        let ki = dag.div(ci, g2);
                        let b2 = dag.powi(bias, 2);
                        let o2 = dag.powi(offset, 2);
                        let sq = dag.add(b2, o2);
                        let cs = dag.mul(c, sq);
                        (dag.div(cs, g3), ki)
                    }
                    _ => return Err(internal("a linear bearing without ki, kx or a magnet")),
                },
            };
            // F(0, 0) = −k_i i₀ (Eq. 10 at x = 0, i_c = 0).
            let kio = dag.mul(ki, offset);
            LawCoefs::Linear {
                kx,
                ki,
                f0: dag.neg(kio),
            }
        }
        _ => return Err(internal("a nonlinear bearing without its magnet")),
    };
    let mut stages = Vec::new();
    for part in ["sensor", "controller", "amplifier"] {
        let stage = match field(part) {
            Some(f) => {
                let proper = lower_transfer(lower, dag, env, &f.value)?.proper(dag)?;
                let n = proper.order();
                let d = proper.num[n];
                let c = (0..n)
                    .map(|k| {
                        let p = dag.mul(d, proper.den[k]);
                        dag.sub(proper.num[k], p)
                    })
                    .collect();
                Stage {
                    den: proper.den.clone(),
                    c,
                    d,
                    leading: proper.leading(),
                }
            }
            None => {
                let one = dag.constant(1.0);
                Stage {
                    den: Vec::new(),
                    c: Vec::new(),
                    d: one,
                    leading: one,
                }
            }
        };
        stages.push(stage);
    }
    let stages = stages
        .try_into()
        .map_err(|_| internal("a bearing without its three stages"))?;
    let power = match scalar(dag, env, "power_loss")? {
        Some(at) => Some((at, scalar(dag, env, "coil_time_constant")?.unwrap_or(zero))),
        None => None,
    };
    let voltage = match (
        scalar(dag, env, "max_voltage")?,
        scalar(dag, env, "coil_inductance")?,
        scalar(dag, env, "current_bandwidth")?,
    ) {
        (Some(max_voltage), Some(inductance), Some(bandwidth)) => Some(Coils {
            max_voltage,
            inductance,
            resistance: scalar(dag, env, "coil_resistance")?.unwrap_or(zero),
            bandwidth,
        }),
        (None, _, _) => None,
        _ => return Err(internal("a voltage limit without its coils")),
    };
    let faults = FaultCoefs {
        power,
        limit: scalar(dag, env, "max_current")?,
        voltage,
        sensor: scalar(dag, env, "sensor_failure")?,
        offset: bearing.faults.any().then_some(offset),
    };
    let given = BearingFaults {
        power_loss: faults.power.is_some(),
        max_current: faults.limit.is_some(),
        max_voltage: faults.voltage.is_some(),
        sensor_failure: faults.sensor.is_some(),
    };
    if given != bearing.faults {
        return Err(internal("a bearing's faults other than checked"));
    }
    Ok(BearingCoefs {
        axis,
        law,
        stages,
        faults,
    })
}

/// A named argument of an element call (`axis = ..` of `magnetic(..)`).
pub(super) fn element_arg<'i>(item: &'i Item, name: &str) -> Option<&'i Expr> {
    match &item.value.as_ref()?.kind {
        ExprKind::Call { args, .. } => args
            .iter()
            .find(|a| a.name.as_ref().is_some_and(|n| n.text == name))
            .map(|a| &a.value),
        _ => None,
    }
}

pub(super) fn unit(dag: &mut Dag, v: V3) -> V3 {
    let mut s = Sym { dag };
    let n = s.norm(v);
    v.map(|c| s.dag.div(c, n))
}

/// The quaternion of the body's rotation and the rotation matrix of a side.
pub(super) fn pose(s: &mut Sym<'_>, side: &SideSyms) -> (V3, Quat, M3) {
    let lambda = [side.q[3], side.q[4], side.q[5], side.q[6]];
    let a = s.body_rotation(lambda);
    ([side.q[0], side.q[1], side.q[2]], lambda, a)
}

/// The generalised force (Eq. 5, 8) of a global force `f` at body point `offset` and a global
/// torque `torque` on a body at rotation `lambda` (matrix `a`): [F; 2 Gᵀ (Aᵀ T + s̃' Aᵀ F)].
pub(super) fn generalised_force(
    s: &mut Sym<'_>,
    lambda: Quat,
    a: &M3,
    offset: V3,
    f: V3,
    torque: Option<V3>,
) -> [ExprId; 7] {
    let local_f = s.mat_t_vec(a, f);
    let mut moment = s.cross(offset, local_f);
    if let Some(t) = torque {
        let local_t = s.mat_t_vec(a, t);
        moment = s.add(moment, local_t);
    }
    let g = s.g_matrix(lambda);
    let p = s.g_t_times(&g, moment);
    let two = s.c(2.0);
    let p = p.map(|x| s.dag.mul(two, x));
    [f[0], f[1], f[2], p[0], p[1], p[2], p[3]]
}

/// Pushes −P of a side into the residual's dynamic rows.
pub(super) fn push_load(
    residual: &mut Vec<(Row, ExprId)>,
    dag: &mut Dag,
    side: Side,
    p: [ExprId; 7],
) {
    for (k, x) in p.into_iter().enumerate() {
        residual.push((Row::Dyn { side, k }, dag.neg(x)));
    }
}

/// `m` from its columns.
fn from_columns(c: [V3; 3]) -> M3 {
    [0, 1, 2].map(|r| [c[0][r], c[1][r], c[2][r]])
}

fn v3(data: &[ExprId], at: usize) -> V3 {
    [data[at], data[at + 1], data[at + 2]]
}

fn m3(data: &[ExprId], at: usize) -> M3 {
    [0, 1, 2].map(|r| v3(data, at + 3 * r))
}

/// The kernel of a beam or mount (module docs). Data: s_I, s_J, R_I, R_J (row-major), Δr₀,
/// then for a beam EA/L, GJ/L, 12c_y, 6Lc_y, (4+φ_z)L²c_y, 12c_z, 6Lc_z, (4+φ_y)L²c_z, β; for
/// a mount k (3), c (3), k_θ (3), c_θ (3).
fn link_kernel(kind: LinkKind) -> Kernel {
    let mut d = KernelDraft::new(2);
    let data = d.data(27 + kind.law_slots());
    let (si, sj, ri, rj, r0) = (
        v3(&data, 0),
        v3(&data, 3),
        m3(&data, 6),
        m3(&data, 15),
        v3(&data, 24),
    );
    let law = &data[27..];
    let (side_i, side_j) = (d.sides[0], d.sides[1]);
    let mut s = Sym { dag: &mut d.dag };
    let (xi, li, ai) = pose(&mut s, &side_i);
    let (xj, lj, aj) = pose(&mut s, &side_j);
    let arm_i = s.mat_vec(&ai, si);
    let arm_j = s.mat_vec(&aj, sj);
    let pi = s.add(xi, arm_i);
    let pj = s.add(xj, arm_j);
    let bi = s.mat_mul(&ai, &ri);
    let bj = s.mat_mul(&aj, &rj);
    let diff = s.sub(pi, pj);
    let local = s.mat_t_vec(&bj, diff);
    let dr = s.sub(local, r0);
    let rel = s.mat_mul(&transpose(&bj), &bi);
    let half = s.c(0.5);
    let mut vee = |a: (usize, usize), b: (usize, usize)| {
        let x = s.dag.sub(rel[a.0][a.1], rel[b.0][b.1]);
        s.dag.mul(half, x)
    };
    let dtheta = [
        vee((2, 1), (1, 2)),
        vee((0, 2), (2, 0)),
        vee((1, 0), (0, 1)),
    ];
    let u: Vec<ExprId> = dr.iter().chain(&dtheta).copied().collect();
    let along_v: HashMap<VarId, ExprId> = [side_i, side_j]
        .iter()
        .flat_map(|side| (0..7).map(move |k| (side.vars[0][k], side.v[k])))
        .collect();
    let udot = d.dag.tangent(&u, &along_v);
    let dag = &mut d.dag;
    let f: Vec<ExprId> = match kind {
        LinkKind::Beam => {
            let (ka, kt) = (law[0], law[1]);
            let (ay, by, cy, az, bz, cz, beta) =
                (law[2], law[3], law[4], law[5], law[6], law[7], law[8]);
            // w = u + β u̇: C = β K.
            let w: Vec<ExprId> = (0..6)
                .map(|k| {
                    let bd = dag.mul(beta, udot[k]);
                    dag.add(u[k], bd)
                })
                .collect();
            let lin = |dag: &mut Dag, terms: &[(ExprId, ExprId)]| {
                let t: Vec<ExprId> = terms.iter().map(|&(k, x)| dag.mul(k, x)).collect();
                let sum = dag.sum(t);
                dag.neg(sum)
            };
            let nbz = dag.neg(bz);
            vec![
                lin(dag, &[(ka, w[0])]),
                lin(dag, &[(az, w[1]), (nbz, w[5])]),
                lin(dag, &[(ay, w[2]), (by, w[4])]),
                lin(dag, &[(kt, w[3])]),
                lin(dag, &[(by, w[2]), (cy, w[4])]),
                lin(dag, &[(nbz, w[1]), (cz, w[5])]),
            ]
        }
        LinkKind::Mount => (0..6)
            .map(|k| {
                let (stiff, damp) = if k < 3 {
                    (law[k], law[3 + k])
                } else {
                    (law[3 + k], law[6 + k])
                };
                let a = dag.mul(stiff, u[k]);
                let b = dag.mul(damp, udot[k]);
                let ab = dag.add(a, b);
                dag.neg(ab)
            })
            .collect(),
    };
    let mut s = Sym { dag };
    let force = s.mat_vec(&bj, [f[0], f[1], f[2]]);
    let torque = s.mat_vec(&bj, [f[3], f[4], f[5]]);
    let pi_gen = generalised_force(&mut s, li, &ai, si, force, Some(torque));
    let fj = s.neg(force);
    let arm_torque = s.cross(diff, force);
    let tj_sum = s.add(torque, arm_torque);
    let tj = s.neg(tj_sum);
    let pj_gen = generalised_force(&mut s, lj, &aj, sj, fj, Some(tj));
    let mut residual = Vec::new();
    push_load(&mut residual, s.dag, Side(0), pi_gen);
    push_load(&mut residual, s.dag, Side(1), pj_gen);
    let (name, doc) = match kind {
        LinkKind::Beam => (
            "beam",
            "a massless Timoshenko beam with Rayleigh damping (Eq. 6-9)",
        ),
        LinkKind::Mount => (
            "mount",
            "a linear six-degree-of-freedom bushing (spring-damper in the second marker's frame)",
        ),
    };
    d.finish(name, doc, residual, Vec::new(), 0, 27 + kind.law_slots())
}

/// A bearing kernel's inputs and what they give: the loop's states and their rates, the
/// control signal, the hold and its rate, the time, and the signals at the gap.
struct BearingParts {
    draft: KernelDraft,
    /// The loop's states x (variable, expression).
    states: Vec<(VarId, ExprId)>,
    /// Their rates ẋ.
    rates_in: Vec<ExprId>,
    /// The control signal u.
    u: (VarId, ExprId),
    /// The hold h and its rate ḣ (with a power loss and no voltage limit).
    hold: Option<(ExprId, ExprId)>,
    /// The coils' unknowns' rates (with a voltage limit).
    coil_rates_in: Vec<ExprId>,
    /// The time (with a power loss or a sensor failure).
    t: Option<ExprId>,
    coefs: BearingCoefs,
    signals: BearingSignals,
    /// The axis in global coordinates, the rotor marker's displacement from the stator's,
    /// the rotor's and the stator's quaternions, rotations and marker points.
    axis: V3,
    diff: V3,
    rotor: (Quat, M3, V3),
    stator: (Quat, M3, V3),
}

/// The inputs and the signals of a bearing kernel with `law`, stage orders `orders` and
/// `faults`. Data: s_rotor, s_stator, the unit axis in the stator frame, the law's
/// coefficients, per stage a_0…a_{n−1}, c_0…c_{n−1}, d, then the faults' (T_p and τ, I_max,
/// V_max, L, R and ω_c, T_s, those given, then i₀ with any). Own unknowns: the loop's states
/// x, the control signal u, then with a power loss and no voltage limit the hold h, with a
/// voltage limit each coil's current less its bias (I₀ ∓ i₀, nonlinear law; i₀, linear law).
fn bearing_parts(law: Law, orders: [usize; 3], faults: BearingFaults) -> R<BearingParts> {
    let mut d = KernelDraft::new(2);
    let n_states: usize = orders.iter().sum();
    let n_law = LawCoefs::slots(law);
    let n_stages = orders.iter().map(|n| 2 * n + 1).sum::<usize>();
    let n_data = bearing_data_slots(law, orders, faults);
    let data = d.data(n_data);
    let mut states = Vec::with_capacity(n_states);
    let mut rates_in = Vec::with_capacity(n_states);
    for k in 0..n_states {
        states.push(d.dag.var(format!("x{k}")));
        d.inputs.push(Input::Own { k, rate: false });
    }
    for k in 0..n_states {
        let (_, x) = d.dag.var(format!("xdot{k}"));
        d.inputs.push(Input::Own { k, rate: true });
        rates_in.push(x);
    }
    // The control signal: algebraic, so its rate is no input.
    let u = d.dag.var("u".to_string());
    d.inputs.push(Input::Own {
        k: n_states,
        rate: false,
    });
    let hold = faults.hold().then(|| {
        let (_, h) = d.dag.var("h".to_string());
        d.inputs.push(Input::Own {
            k: n_states + 1,
            rate: false,
        });
        let (_, hdot) = d.dag.var("hdot".to_string());
        d.inputs.push(Input::Own {
            k: n_states + 1,
            rate: true,
        });
        (h, hdot)
    });
    let first_coil = n_states + 1 + usize::from(faults.hold());
    let (mut coils, mut coil_rates_in) = (Vec::new(), Vec::new());
    for k in first_coil..first_coil + faults.coils(law) {
        let (_, i) = d.dag.var(format!("coil{k}"));
        d.inputs.push(Input::Own { k, rate: false });
        let (_, rate) = d.dag.var(format!("coildot{k}"));
        d.inputs.push(Input::Own { k, rate: true });
        coils.push(i);
        coil_rates_in.push(rate);
    }
    let t = (faults.power_loss || faults.sensor_failure).then(|| {
        let (_, t) = d.dag.var("t".to_string());
        d.inputs.push(Input::Time);
        t
    });
    let (sr, ss, axis) = (v3(&data, 0), v3(&data, 3), v3(&data, 6));
    let law_coefs = LawCoefs::from_values(law, &data[9..9 + n_law]);
    let mut at = 9 + n_law;
    let stages = orders.map(|n| {
        let stage = Stage {
            den: data[at..at + n].to_vec(),
            c: data[at + n..at + 2 * n].to_vec(),
            d: data[at + 2 * n],
            leading: data[at + 2 * n],
        };
        at += 2 * n + 1;
        stage
    });
    let fault_coefs = FaultCoefs::from_values(faults, &data[9 + n_law + n_stages..])?;
    let coefs = BearingCoefs {
        axis,
        law: law_coefs,
        stages,
        faults: fault_coefs,
    };
    let (rotor, stator) = (d.sides[0], d.sides[1]);
    let mut s = Sym { dag: &mut d.dag };
    let (xr, lr, ar) = pose(&mut s, &rotor);
    let (xs, ls, as_) = pose(&mut s, &stator);
    let arm_r = s.mat_vec(&ar, sr);
    let arm_s = s.mat_vec(&as_, ss);
    let pr = s.add(xr, arm_r);
    let ps = s.add(xs, arm_s);
    let e = s.mat_vec(&as_, axis);
    let diff = s.sub(pr, ps);
    let gap = s.dot(e, diff);
    let x: Vec<ExprId> = states.iter().map(|s| s.1).collect();
    let inputs = FaultInputs {
        t,
        hold: hold.map(|h| h.0),
        coils,
    };
    let signals = coefs.signals(s.dag, gap, &x, u.1, inputs)?;
    Ok(BearingParts {
        draft: d,
        states,
        rates_in,
        u,
        hold,
        coil_rates_in,
        t,
        coefs,
        signals,
        axis: e,
        diff,
        rotor: (lr, ar, sr),
        stator: (ls, as_, ss),
    })
}

/// The number of data slots of a bearing kernel ([`bearing_parts`]).
fn bearing_data_slots(law: Law, orders: [usize; 3], faults: BearingFaults) -> usize {
    9 + LawCoefs::slots(law)
        + orders.iter().map(|n| 2 * n + 1).sum::<usize>()
        + FaultCoefs::slots(faults)
}

/// The number of own unknowns of a bearing: its loop's states, its control signal, and its
/// faults' hold or coil currents.
fn bearing_unknowns(law: Law, orders: [usize; 3], faults: BearingFaults) -> usize {
    orders.iter().sum::<usize>() + 1 + faults.unknowns(law)
}

/// The kernel of a bearing with `law`, stage orders `orders` and `faults` (Eq. 10-12, 15-19;
/// data and own unknowns in [`bearing_parts`]). Rows: ẋ − (A x + B (x, u)) of each state,
/// u − y_c(x_c, e) of u, with a power loss and no voltage limit (1 − σ)(h − i_c) + σ ḣ of the
/// hold h, and with a voltage limit each coil's di/dt − (1 − σ)(V − R i)/L
/// (module docs, faults); the amplifier runs from u, so that u is the loop's input point
/// between the controller and the amplifier.
fn bearing_kernel(law: Law, orders: [usize; 3], faults: BearingFaults) -> R<Kernel> {
    let BearingParts {
        mut draft,
        states,
        rates_in,
        u,
        hold,
        coil_rates_in,
        t,
        coefs,
        signals,
        axis,
        diff,
        rotor: (lr, ar, sr),
        stator: (ls, as_, ss),
    } = bearing_parts(law, orders, faults)?;
    let n_states = states.len();
    let mut s = Sym {
        dag: &mut draft.dag,
    };
    let force = s.scale(signals.force, axis);
    let on_rotor = generalised_force(&mut s, lr, &ar, sr, force, None);
    let reaction = s.neg(force);
    let arm_torque = s.cross(diff, force);
    let torque = s.neg(arm_torque);
    let on_stator = generalised_force(&mut s, ls, &as_, ss, reaction, Some(torque));
    let mut residual = Vec::new();
    push_load(&mut residual, s.dag, Side(0), on_rotor);
    push_load(&mut residual, s.dag, Side(1), on_stator);
    for (k, (&xd, &rate)) in rates_in.iter().zip(&signals.rates).enumerate() {
        residual.push((Row::State(k), s.dag.sub(xd, rate)));
    }
    residual.push((Row::State(n_states), s.dag.sub(u.1, signals.control)));
    if let (Some((h, hdot)), Some((at, _)), Some(t)) = (hold, coefs.faults.power, t) {
        // (1 − σ)(h − i_c) + σ ḣ: h is the command until the power loss (an algebraic row,
        // h = i_c exactly) and keeps its value after it (ḣ = 0); the switch is a root, where
        // the integrators restart.
        let lag = s.dag.sub(h, signals.command);
        let lost = after(s.dag, t, at);
        let one = s.dag.constant(1.0);
        let powered = s.dag.sub(one, lost);
        let follow = s.dag.mul(powered, lag);
        let keep = s.dag.mul(lost, hdot);
        residual.push((Row::State(n_states + 1), s.dag.add(follow, keep)));
    }
    let first_coil = n_states + 1 + usize::from(faults.hold());
    for (k, (&rate_in, &rate)) in coil_rates_in.iter().zip(&signals.coil_rates).enumerate() {
        residual.push((Row::State(first_coil + k), s.dag.sub(rate_in, rate)));
    }
    let law_name = law_name(law);
    let name = bearing_kernel_name(law, orders, faults, "");
    let doc = format!(
        "a magnetic bearing axis, {law_name} law (Eq. {}), loop of sensor, controller and amplifier with {} states (Eq. 15-18) and the control signal between controller and amplifier, force on the rotor and reaction on the stator (Eq. 19){}",
        if law == Law::Linear { "11" } else { "10" },
        n_states,
        fault_doc(faults),
    );
    let own = bearing_unknowns(law, orders, faults);
    let n_data = bearing_data_slots(law, orders, faults);
    let mut kernel = draft.finish(&name, &doc, residual, Vec::new(), own, n_data);
    kernel.states = own;
    Ok(kernel)
}

/// The root functions of a bearing with faults ([`fault_root_names`]): t − T_p, t − T_s and
/// the current and voltage limits' kinks (1 after a power loss), over the bearing kernel's
/// inputs.
fn bearing_roots_kernel(law: Law, orders: [usize; 3], faults: BearingFaults) -> R<Kernel> {
    let BearingParts {
        mut draft,
        t,
        coefs,
        signals,
        ..
    } = bearing_parts(law, orders, faults)?;
    let dag = &mut draft.dag;
    let mut roots = Vec::new();
    let time = || t.ok_or_else(|| internal("a bearing's fault time without the time"));
    if let Some((at, _)) = coefs.faults.power {
        roots.push(dag.sub(time()?, at));
    }
    if let Some(at) = coefs.faults.sensor {
        roots.push(dag.sub(time()?, at));
    }
    // After a power loss no limit switches (the coils' currents are held): its kinks are 1
    // from then, (1 − σ) kink + σ, so that the commands the controller goes on making cross
    // none.
    match coefs.faults.power {
        Some((at, _)) => {
            let lost = after(dag, time()?, at);
            let one = dag.constant(1.0);
            let powered = dag.sub(one, lost);
            for &kink in &signals.kinks {
                let live = dag.mul(powered, kink);
                roots.push(dag.add(live, lost));
            }
        }
        None => roots.extend(&signals.kinks),
    }
    if roots.len() != fault_root_names(law, faults).len() {
        return Err(internal("a bearing's roots other than named"));
    }
    let residual = roots
        .into_iter()
        .enumerate()
        .map(|(k, e)| (Row::Root(k), e))
        .collect();
    let name = bearing_kernel_name(law, orders, faults, "_roots");
    let doc = format!(
        "the root functions of a magnetic bearing axis, {} law{}: its faults' times and its current limit's kinks",
        law_name(law),
        fault_doc(faults)
    );
    let own = bearing_unknowns(law, orders, faults);
    let n_data = bearing_data_slots(law, orders, faults);
    let mut kernel = draft.finish(&name, &doc, residual, Vec::new(), own, n_data);
    kernel.states = own;
    Ok(kernel)
}

/// The faults of a bearing kernel, for its doc.
fn fault_doc(faults: BearingFaults) -> String {
    let mut parts = Vec::new();
    if faults.power_loss {
        parts.push("a power loss (the command held, the coil currents decaying)");
    }
    if faults.max_current {
        parts.push("a current limit");
    }
    if faults.max_voltage {
        parts.push("a voltage limit (the coil currents unknowns)");
    }
    if faults.sensor_failure {
        parts.push("a sensor failure");
    }
    match parts.len() {
        0 => String::new(),
        _ => format!(", with {}", parts.join(", ")),
    }
}

fn law_name(law: Law) -> &'static str {
    match law {
        Law::Linear => "linear",
        Law::Nonlinear => "nonlinear",
    }
}

/// The name of the bearing kernel for `law`, stage orders and faults, with `suffix`
/// (`bearing_nonlinear_0_2_0`, `bearing_linear_0_2_0_power_limit_roots`).
fn bearing_kernel_name(
    law: Law,
    orders: [usize; 3],
    faults: BearingFaults,
    suffix: &str,
) -> String {
    let orders: Vec<String> = orders.iter().map(|n| n.to_string()).collect();
    let mut name = format!("bearing_{}_{}", law_name(law), orders.join("_"));
    for (given, part) in [
        (faults.power_loss, "_power"),
        (faults.max_current, "_limit"),
        (faults.max_voltage, "_voltage"),
        (faults.sensor_failure, "_sensor"),
    ] {
        if given {
            name.push_str(part);
        }
    }
    name + suffix
}

/// The kernel of an unbalance: a force m e Ω² rotating with the body, Ω = ω'·a the spin rate
/// about the body-frame axis a, in the direction cos φ e₁ + sin φ e₂ of the body frame (e₁, e₂
/// perpendicular to a), at the marker. Data: s, a, e₁, e₂, m e, cos φ, sin φ.
fn unbalance_kernel() -> Kernel {
    let mut d = KernelDraft::new(1);
    let data = d.data(15);
    let (offset, axis, e1, e2) = (v3(&data, 0), v3(&data, 3), v3(&data, 6), v3(&data, 9));
    let (amount, c, sn) = (data[12], data[13], data[14]);
    let body = d.sides[0];
    let mut s = Sym { dag: &mut d.dag };
    let (_, lambda, a) = pose(&mut s, &body);
    // ω' = 2 G λ̇ with λ̇ = the velocity unknowns.
    let g = s.g_matrix(lambda);
    let w = s.g_times(&g, [body.v[3], body.v[4], body.v[5], body.v[6]]);
    let two = s.c(2.0);
    let w = w.map(|x| s.dag.mul(two, x));
    let spin = s.dot(w, axis);
    let spin2 = s.dag.powi(spin, 2);
    let size = s.dag.mul(amount, spin2);
    let d1 = s.scale(c, e1);
    let d2 = s.scale(sn, e2);
    let dir = s.add(d1, d2);
    let local = s.scale(size, dir);
    let global = s.mat_vec(&a, local);
    let p = generalised_force(&mut s, lambda, &a, offset, global, None);
    let mut residual = Vec::new();
    push_load(&mut residual, s.dag, Side(0), p);
    d.finish(
        "unbalance",
        "a rotating unbalance: m e Ω² in the body frame at its phase",
        residual,
        Vec::new(),
        0,
        15,
    )
}

/// Cowper's shear factor of a circular tube with diameter ratio m = d_i/d:
/// κ = 6(1+ν)(1+m²)² / ((7+6ν)(1+m²)² + (20+12ν)m²); 6(1+ν)/(7+6ν) for a solid circle.
fn cowper(dag: &mut Dag, nu: ExprId, d: ExprId, di: ExprId) -> ExprId {
    let mut c = |v: f64| dag.constant(v);
    let (one, six, seven, twenty, twelve) = (c(1.0), c(6.0), c(7.0), c(20.0), c(12.0));
    let m = dag.div(di, d);
    let m2 = dag.powi(m, 2);
    let q = dag.add(one, m2);
    let q2 = dag.powi(q, 2);
    let onu = dag.add(one, nu);
    let six_onu = dag.mul(six, onu);
    let num = dag.mul(six_onu, q2);
    let sixnu = dag.mul(six, nu);
    let a = dag.add(seven, sixnu);
    let twelvenu = dag.mul(twelve, nu);
    let b = dag.add(twenty, twelvenu);
    let aq = dag.mul(a, q2);
    let bm = dag.mul(b, m2);
    let den = dag.add(aq, bm);
    dag.div(num, den)
}

impl Builder<'_> {
    pub(super) fn value_at_defaults(&self, e: ExprId) -> f64 {
        let defaults: Vec<f64> = self.params.iter().map(|p| p.1).collect();
        let values: Vec<f64> =
            Program::input_values(&self.data.inputs, &defaults, &[], 0.0).collect();
        self.data.dag.eval(e, &values)
    }

    pub(super) fn scalar_of(&mut self, fields: &[&Field], name: &str) -> R<Option<ExprId>> {
        match fields.iter().find(|f| f.name.text == name) {
            Some(f) => match self.data_value(&f.value)? {
                SymVal::Scalar(x) => Ok(Some(x)),
                _ => Err(internal(&format!("`{name}` that is no scalar"))),
            },
            None => Ok(None),
        }
    }

    fn vector_of(&mut self, fields: &[&Field], name: &str) -> R<Option<V3>> {
        match fields.iter().find(|f| f.name.text == name) {
            Some(f) => match self.data_value(&f.value)? {
                SymVal::Vec3(v) => Ok(Some(v)),
                _ => Err(internal(&format!("`{name}` that is no vector"))),
            },
            None => Ok(None),
        }
    }

    /// The material named by an element's `material` field.
    fn material(&mut self, fields: &[&Field]) -> R<Material> {
        let name = match fields.iter().find(|f| f.name.text == "material") {
            Some(Field {
                value:
                    Expr {
                        kind: ExprKind::Name(n),
                        ..
                    },
                ..
            }) => n.text.clone(),
            _ => return Err(internal("an element without a material")),
        };
        let item = match self.model.symbols.get(&name) {
            Some(crate::resolve::Symbol::Item {
                kind: ItemKind::Material,
                item,
                ..
            }) => &self.model.file.items[item],
            _ => return Err(internal("a material that is no material")),
        };
        let fields: Vec<&Field> = item.fields().collect();
        let e = self
            .scalar_of(&fields, "E")?
            .ok_or_else(|| internal("a material without E"))?;
        let rho = self
            .scalar_of(&fields, "rho")?
            .ok_or_else(|| internal("a material without rho"))?;
        let dag = &mut self.data.dag;
        let (one, two) = (dag.constant(1.0), dag.constant(2.0));
        let (g, nu) = match (
            self.scalar_of(&fields, "G")?,
            self.scalar_of(&fields, "nu")?,
        ) {
            (Some(g), _) => {
                let dag = &mut self.data.dag;
                let g2 = dag.mul(two, g);
                let r = dag.div(e, g2);
                (g, dag.sub(r, one))
            }
            (None, Some(nu)) => {
                let dag = &mut self.data.dag;
                let onu = dag.add(one, nu);
                let d = dag.mul(two, onu);
                (dag.div(e, d), nu)
            }
            _ => return Err(internal("a material without G or nu")),
        };
        Ok(Material { e, g, rho, nu })
    }

    /// A circular section (outer `d`, inner `di`): A = π(d² − d_i²)/4, I = π(d⁴ − d_i⁴)/64
    /// about both axes, J = 2I; κ given or Cowper's.
    /// Checks that a circular section's area and second moment of area are normal floats: a
    /// section so thin that π d⁴/64 underflows has lost its stiffness to round-off.
    fn check_section(&mut self, item: String, line: usize, sec: &Section) {
        for (field, value) in [("area", sec.area), ("Iy", sec.iy)] {
            let fields = vec![field.into()];
            self.check_derived(Rule::Normal, item.clone(), line, fields, &[value]);
        }
    }

    fn circle_section(
        &mut self,
        d: ExprId,
        di: ExprId,
        nu: ExprId,
        kappa: Option<ExprId>,
    ) -> Section {
        let dag = &mut self.data.dag;
        let pi = dag.constant(std::f64::consts::PI);
        let d2 = dag.powi(d, 2);
        let di2 = dag.powi(di, 2);
        let d4 = dag.powi(d, 4);
        let di4 = dag.powi(di, 4);
        let a2 = dag.sub(d2, di2);
        let pa = dag.mul(pi, a2);
        let four = dag.constant(4.0);
        let area = dag.div(pa, four);
        let a4 = dag.sub(d4, di4);
        let pi4 = dag.mul(pi, a4);
        let sixty_four = dag.constant(64.0);
        let i = dag.div(pi4, sixty_four);
        let two = dag.constant(2.0);
        let j = dag.mul(two, i);
        let kappa = match kappa {
            Some(k) => k,
            None => cowper(dag, nu, d, di),
        };
        Section {
            area,
            iy: i,
            iz: i,
            j,
            kappa,
        }
    }

    /// The beam law's data (link_kernel): EA/L, GJ/L, the two bending planes, β.
    fn beam_law(&mut self, m: Material, sec: Section, length: ExprId, beta: ExprId) -> Vec<ExprId> {
        let dag = &mut self.data.dag;
        let c = |dag: &mut Dag, v: f64| dag.constant(v);
        let ea = dag.mul(m.e, sec.area);
        let ka = dag.div(ea, length);
        let gj = dag.mul(m.g, sec.j);
        let kt = dag.div(gj, length);
        let l2 = dag.powi(length, 2);
        let l3 = dag.powi(length, 3);
        let kga = {
            let kg = dag.mul(sec.kappa, m.g);
            dag.mul(kg, sec.area)
        };
        let kgal2 = dag.mul(kga, l2);
        let plane = |dag: &mut Dag, i: ExprId| {
            // φ = 12 E I/(κ G A L²), c = E I/(L³(1 + φ)).
            let ei = dag.mul(m.e, i);
            let twelve = c(dag, 12.0);
            let t = dag.mul(twelve, ei);
            let phi = dag.div(t, kgal2);
            let one = c(dag, 1.0);
            let onephi = dag.add(one, phi);
            let den = dag.mul(l3, onephi);
            let cc = dag.div(ei, den);
            let a = dag.mul(twelve, cc);
            let six = c(dag, 6.0);
            let sixl = dag.mul(six, length);
            let b = dag.mul(sixl, cc);
            let four = c(dag, 4.0);
            let fp = dag.add(four, phi);
            let fpl2 = dag.mul(fp, l2);
            let d = dag.mul(fpl2, cc);
            (a, b, d)
        };
        // y-axis moment I_y bends in the x–z plane (Δz, Δθ_y); its φ is φ_z.
        let (ay, by, cy) = plane(dag, sec.iy);
        let (az, bz, cz) = plane(dag, sec.iz);
        vec![ka, kt, ay, by, cy, az, bz, cz, beta]
    }

    fn initial_pose(&mut self, owner: Owner) -> (V3, Quat) {
        let position = match self.initial_position.get(&owner) {
            Some(&p) => p,
            None => Sym {
                dag: &mut self.data.dag,
            }
            .cv([0.0; 3]),
        };
        let rotation = match self.initial_rotation.get(&owner) {
            Some(&q) => q,
            None => identity(&mut self.data.dag),
        };
        (position, rotation)
    }

    /// A two-marker force element between `i` (side 0) and `j` (side 1), with element frame
    /// `rj` in J's body frame (None: J's frame) and its law's data.
    #[allow(
        clippy::too_many_arguments,
        reason = "the parts of one element, named at the call"
    )]
    fn two_marker(
        &mut self,
        kind: LinkKind,
        name: &str,
        i: &Marker,
        j: &Marker,
        rj: Option<M3>,
        law: Vec<ExprId>,
        span: Span,
    ) -> R<()> {
        let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
        let si = self.lower.offset(&mut self.data.dag, &mut env, i)?;
        let sj = self.lower.offset(&mut self.data.dag, &mut env, j)?;
        let (xi0, li0) = self.initial_pose(i.owner);
        let (xj0, lj0) = self.initial_pose(j.owner);
        let mut s = Sym {
            dag: &mut self.data.dag,
        };
        let ai0 = s.rotation(li0);
        let aj0 = s.rotation(lj0);
        let identity3 = {
            let (o, z) = (s.c(1.0), s.c(0.0));
            [[o, z, z], [z, o, z], [z, z, o]]
        };
        let rj = rj.unwrap_or(identity3);
        // R_I = A_I(0)ᵀ A_J(0) R_J, so both element frames agree at t = 0.
        let ajr = s.mat_mul(&aj0, &rj);
        let ri = s.mat_mul(&transpose(&ai0), &ajr);
        let arm_i = s.mat_vec(&ai0, si);
        let arm_j = s.mat_vec(&aj0, sj);
        let pi0 = s.add(xi0, arm_i);
        let pj0 = s.add(xj0, arm_j);
        let diff = s.sub(pi0, pj0);
        let r0 = s.mat_t_vec(&ajr, diff);
        let flat = |m: &M3| m.iter().flatten().copied().collect::<Vec<_>>();
        let data: Vec<ExprId> = si
            .iter()
            .chain(&sj)
            .copied()
            .chain(flat(&ri))
            .chain(flat(&rj))
            .chain(r0)
            .chain(law)
            .collect();
        let first = self.data_slots(&data);
        let kernel_name = match kind {
            LinkKind::Beam => "beam",
            LinkKind::Mount => "mount",
        };
        let kernel = self.kernel(kernel_name, || link_kernel(kind));
        let sides = vec![self.side_of(i.owner)?, self.side_of(j.owner)?];
        self.instances.push(Instance {
            kernel,
            name: name.to_string(),
            sides,
            own: Vec::new(),
            data: (first..first + data.len()).collect(),
            constraint: 0,
            state: 0,
            output: 0,
            root: 0,
            span,
        });
        Ok(())
    }

    /// A `beam` or `mount` item.
    pub(super) fn link(&mut self, link: &Link) -> R<()> {
        let item = items(self.model, link.kind)
            .find(|i| i.name.as_ref().is_some_and(|n| n.text == link.name))
            .ok_or_else(|| internal("a link without its item"))?;
        let fields: Vec<&Field> = item.fields().collect();
        match link.kind {
            ItemKind::Mount => {
                let zero3 = Sym {
                    dag: &mut self.data.dag,
                }
                .cv([0.0; 3]);
                let mut law = Vec::new();
                for n in ["stiffness", "damping", "rot_stiffness", "rot_damping"] {
                    law.extend(self.vector_of(&fields, n)?.unwrap_or(zero3));
                }
                // I = the first marker, measured in the second's frame.
                self.two_marker(
                    LinkKind::Mount,
                    &link.name,
                    &link.a,
                    &link.b,
                    None,
                    law,
                    item.span,
                )
            }
            _ => {
                let m = self.material(&fields)?;
                let kappa = self.scalar_of(&fields, "shear_factor")?;
                let sec = match self.scalar_of(&fields, "diameter")? {
                    Some(d) => {
                        let di = match self.scalar_of(&fields, "inner_diameter")? {
                            Some(x) => x,
                            None => self.data.dag.constant(0.0),
                        };
                        let sec = self.circle_section(d, di, m.nu, kappa);
                        let name = format!("beam `{}`", link.name);
                        self.check_section(name, self.model.line(item.span), &sec);
                        sec
                    }
                    None => {
                        let get = |b: &mut Self, n: &str| {
                            b.scalar_of(&fields, n)?
                                .ok_or_else(|| internal(&format!("a beam without `{n}`")))
                        };
                        let (area, iy, iz, j) = (
                            get(self, "area")?,
                            get(self, "Iy")?,
                            get(self, "Iz")?,
                            get(self, "J")?,
                        );
                        // Without a diameter, the solid circle's Cowper factor.
                        let kappa = match kappa {
                            Some(k) => k,
                            None => {
                                let (one, zero) =
                                    (self.data.dag.constant(1.0), self.data.dag.constant(0.0));
                                cowper(&mut self.data.dag, m.nu, one, zero)
                            }
                        };
                        Section {
                            area,
                            iy,
                            iz,
                            j,
                            kappa,
                        }
                    }
                };
                let beta = match self.scalar_of(&fields, "damping")? {
                    Some(b) => b,
                    None => self.data.dag.constant(0.0),
                };
                // J is the first marker (the axis runs from it to the second, I). The element
                // frame in J's frame: x along the axis, y the J-frame axis least aligned with
                // it made orthogonal, z = x × y.
                let (xj0, lj0) = self.initial_pose(link.a.owner);
                let (xi0, li0) = self.initial_pose(link.b.owner);
                let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
                let sa = self.lower.offset(&mut self.data.dag, &mut env, &link.a)?;
                let sb = self.lower.offset(&mut self.data.dag, &mut env, &link.b)?;
                let mut s = Sym {
                    dag: &mut self.data.dag,
                };
                let aj0 = s.rotation(lj0);
                let ai0 = s.rotation(li0);
                let arm_j = s.mat_vec(&aj0, sa);
                let arm_i = s.mat_vec(&ai0, sb);
                let pj = s.add(xj0, arm_j);
                let pi = s.add(xi0, arm_i);
                let axis = s.sub(pi, pj);
                let length = s.norm(axis);
                let global_x = axis.map(|c| s.dag.div(c, length));
                let x = s.mat_t_vec(&aj0, global_x);
                let rj = self.triad(x);
                let law = self.beam_law(m, sec, length, beta);
                self.two_marker(
                    LinkKind::Beam,
                    &link.name,
                    &link.b,
                    &link.a,
                    Some(rj),
                    law,
                    item.span,
                )
            }
        }
    }

    /// A frame [x, y, z] (as the columns of the returned matrix) with x the unit `x` and y the
    /// coordinate axis least aligned with it (at the params' defaults), made orthogonal.
    pub(super) fn triad(&mut self, x: V3) -> M3 {
        let values = x.map(|c| self.value_at_defaults(c).abs());
        let least = (0..3)
            .min_by(|&a, &b| values[a].total_cmp(&values[b]))
            .unwrap_or(1);
        let mut e = [0.0; 3];
        e[least] = 1.0;
        let mut s = Sym {
            dag: &mut self.data.dag,
        };
        let e = s.cv(e);
        let ex = s.dot(e, x);
        let along = s.scale(ex, x);
        let yu = s.sub(e, along);
        let n = s.norm(yu);
        let y = yu.map(|c| s.dag.div(c, n));
        let z = s.cross(x, y);
        from_columns([x, y, z])
    }

    /// A shaft: its nodes (lumped bodies) and its elements (beams), DESIGN §2.
    ///
    /// Element e of length L, outer and inner diameters d, d_i: m = ρ A L, polar moment
    /// I_p = m (d² + d_i²)/8, diametral moment about its own centre
    /// I_d = m ((d² + d_i²)/16 + L²/12); half of each goes to each end node, whose frame has x
    /// along the shaft (inertia diag(I_p, I_d, I_d)). Disks add theirs at their nodes.
    pub(super) fn shaft(&mut self, index: usize, item: &Item, gravity: V3) -> R<()> {
        let geometry = self
            .model
            .shafts
            .get(index)
            .cloned()
            .ok_or_else(|| internal("a shaft's geometry"))?;
        let fields: Vec<&Field> = item.fields().collect();
        let m = self.material(&fields)?;
        let start = match self.vector_of(&fields, "start")? {
            Some(v) => v,
            None => Sym {
                dag: &mut self.data.dag,
            }
            .cv([0.0; 3]),
        };
        let axis = match self.vector_of(&fields, "axis")? {
            Some(v) => unit(&mut self.data.dag, v),
            None => Sym {
                dag: &mut self.data.dag,
            }
            .cv([1.0, 0.0, 0.0]),
        };
        let zero = self.data.dag.constant(0.0);
        let spin = self.scalar_of(&fields, "spin")?.unwrap_or(zero);
        let beta = self.scalar_of(&fields, "damping")?.unwrap_or(zero);
        let kappa = self.scalar_of(&fields, "shear_factor")?;
        let orientation = self.rotation_from_x(axis);
        let n_nodes = geometry.nodes.len();
        let mut mass = vec![zero; n_nodes];
        let mut ip = vec![zero; n_nodes];
        let mut id = vec![zero; n_nodes];
        let mut elements = Vec::new();
        let mut node = 0;
        let block = item
            .block
            .as_ref()
            .ok_or_else(|| internal("a shaft without a block"))?;
        let mut notes = ShaftNotes {
            start,
            axis,
            spin,
            damping: beta,
            sections: Vec::new(),
            disks: Vec::new(),
        };
        for entry in &block.entries {
            let Entry::Section { block, .. } = entry else {
                continue;
            };
            let sf: Vec<&Field> = block.fields().collect();
            let d = self
                .scalar_of(&sf, "diameter")?
                .ok_or_else(|| internal("a section without a diameter"))?;
            let di = self.scalar_of(&sf, "inner_diameter")?.unwrap_or(zero);
            let sec = self.circle_section(d, di, m.nu, kappa);
            let shaft = item.name.as_ref().map_or("", |n| n.text.as_str());
            let name = format!("section {} of shaft `{shaft}`", notes.sections.len() + 1);
            self.check_section(name, self.model.line(block.span), &sec);
            let elements_here = match self.scalar_of(&sf, "elements")? {
                Some(n) => self.value_at_defaults(n).round() as usize,
                None => return Err(internal("a section without `elements`")),
            };
            notes.sections.push(SectionNotes {
                first_node: node,
                elements: elements_here,
                diameter: d,
                inner_diameter: di,
            });
            for _ in 0..elements_here {
                if node + 1 >= n_nodes {
                    return Err(internal("more shaft elements than nodes"));
                }
                let length = self
                    .data
                    .dag
                    .constant(geometry.nodes[node + 1] - geometry.nodes[node]);
                let dag = &mut self.data.dag;
                let ra = dag.mul(m.rho, sec.area);
                let me = dag.mul(ra, length);
                let d2 = dag.powi(d, 2);
                let di2 = dag.powi(di, 2);
                let dd = dag.add(d2, di2);
                let eighth = dag.constant(0.125);
                let ip_rel = dag.mul(eighth, dd);
                let ip_e = dag.mul(me, ip_rel);
                let sixteenth = dag.constant(1.0 / 16.0);
                let twelfth = dag.constant(1.0 / 12.0);
                let l2 = dag.powi(length, 2);
                let a = dag.mul(sixteenth, dd);
                let b = dag.mul(twelfth, l2);
                let id_rel = dag.add(a, b);
                let id_e = dag.mul(me, id_rel);
                let half = dag.constant(0.5);
                for end in [node, node + 1] {
                    let hm = dag.mul(half, me);
                    mass[end] = dag.add(mass[end], hm);
                    let hp = dag.mul(half, ip_e);
                    ip[end] = dag.add(ip[end], hp);
                    let hd = dag.mul(half, id_e);
                    id[end] = dag.add(id[end], hd);
                }
                elements.push((node, sec, length));
                node += 1;
            }
        }
        let mut disk = 0;
        for entry in &block.entries {
            let Entry::Disk { block, .. } = entry else {
                continue;
            };
            let at = geometry
                .disks
                .get(disk)
                .map(|d| d.1)
                .ok_or_else(|| internal("a disk off the shaft"))?;
            disk += 1;
            let df: Vec<&Field> = block.fields().collect();
            let dm = self.scalar_of(&df, "mass")?.unwrap_or(zero);
            let dp = self.scalar_of(&df, "ip")?.unwrap_or(zero);
            let dd = self.scalar_of(&df, "id")?.unwrap_or(zero);
            notes.disks.push(DiskNotes {
                node: at,
                mass: dm,
                ip: dp,
                id: dd,
            });
            let dag = &mut self.data.dag;
            mass[at] = dag.add(mass[at], dm);
            ip[at] = dag.add(ip[at], dp);
            id[at] = dag.add(id[at], dd);
        }
        self.notes.shafts.push(notes);
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let mut s = Sym {
            dag: &mut self.data.dag,
        };
        let omega = s.scale(spin, axis);
        let velocity = s.cv([0.0; 3]);
        let mut inits = Vec::with_capacity(n_nodes);
        for k in 0..n_nodes {
            let xk = s.c(geometry.nodes[k]);
            let along = s.scale(xk, axis);
            let position = s.add(start, along);
            let z = s.c(0.0);
            let inertia = [[ip[k], z, z], [z, id[k], z], [z, z, id[k]]];
            inits.push(BodyInit {
                mass: mass[k],
                inertia,
                position,
                orientation,
                velocity,
                omega,
            });
        }
        for (k, init) in inits.into_iter().enumerate() {
            self.add_body(
                BodyRef::ShaftNode {
                    shaft: index,
                    node: k,
                },
                format!("{name}[{k}]"),
                init,
                gravity,
                item.span,
            );
        }
        let node_marker = |k: usize| Marker {
            owner: Owner::Body(BodyRef::ShaftNode {
                shaft: index,
                node: k,
            }),
            offset: None,
            offset_value: [0.0; 3],
        };
        for (e, (k, sec, length)) in elements.into_iter().enumerate() {
            let law = self.beam_law(m, sec, length, beta);
            // I = node k + 1, J = node k; node frames have x along the shaft.
            self.two_marker(
                LinkKind::Beam,
                &format!("{name}.element[{e}]"),
                &node_marker(k + 1),
                &node_marker(k),
                None,
                law,
                item.span,
            )?;
        }
        Ok(())
    }

    /// The rotation taking the x axis to the unit vector `u` by the shortest arc,
    /// q = [1 + u_x, 0, −u_z, u_y]/‖·‖; for u near −x (at the defaults), the arc from −x
    /// composed with a half turn about z.
    fn rotation_from_x(&mut self, u: V3) -> Quat {
        let backwards = self.value_at_defaults(u[0]) < 0.0;
        let dag = &mut self.data.dag;
        let one = dag.constant(1.0);
        let zero = dag.constant(0.0);
        let q = if backwards {
            [dag.sub(one, u[0]), zero, u[2], dag.neg(u[1])]
        } else {
            [dag.add(one, u[0]), zero, dag.neg(u[2]), u[1]]
        };
        let squares: Vec<ExprId> = q.iter().map(|&c| dag.powi(c, 2)).collect();
        let n2 = dag.sum(squares);
        let n = dag.call(crate::dag::Func::Sqrt, n2);
        let q = q.map(|c| dag.div(c, n));
        if backwards {
            let half_turn = [zero, zero, zero, one];
            Sym { dag }.quat_mul(q, half_turn)
        } else {
            q
        }
    }

    /// A magnetic bearing axis.
    pub(super) fn bearing(&mut self, index: usize, item: &Item) -> R<()> {
        let bearing = self
            .model
            .bearings
            .get(index)
            .cloned()
            .ok_or_else(|| internal("a bearing"))?;
        let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
        let coefs = bearing_coefs(&self.lower, &mut self.data.dag, &mut env, index)?;
        let sr = self
            .lower
            .offset(&mut self.data.dag, &mut env, &bearing.rotor)?;
        let ss = self
            .lower
            .offset(&mut self.data.dag, &mut env, &bearing.stator)?;
        let mut data: Vec<ExprId> = sr.iter().chain(&ss).chain(&coefs.axis).copied().collect();
        data.extend(coefs.law.values());
        for stage in &coefs.stages {
            data.extend(&stage.den);
            data.extend(&stage.c);
            data.push(stage.d);
        }
        data.extend(coefs.faults.values(bearing.faults));
        let first = self.data_slots(&data);
        let line = self.model.line(item.span);
        for (stage, field) in coefs
            .stages
            .iter()
            .zip(["sensor", "controller", "amplifier"])
        {
            let item = format!("bearing `{}`", bearing.name);
            let fields = vec![field.into()];
            self.check(
                Rule::LeadingCoefficient,
                item,
                line,
                fields,
                &[stage.leading],
            );
        }
        let orders = coefs.orders();
        let fields: Vec<&Field> = item.fields().collect();
        let air_gap = self.scalar_of(&fields, "air_gap")?;
        let clearance = self.scalar_of(&fields, "clearance")?;
        let (law, faults) = (bearing.law, bearing.faults);
        let names = fault_root_names(law, faults);
        let first_root = self.notes.roots.len();
        self.notes.bearings.push(BearingNotes {
            axis: coefs.axis,
            air_gap,
            clearance,
            orders,
            faults: coefs.faults,
            roots: first_root..first_root + names.len(),
        });
        let kernel = self.try_kernel(&bearing_kernel_name(law, orders, faults, ""), || {
            bearing_kernel(law, orders, faults)
        })?;
        let states = self.kernels[kernel.index()].states;
        let sides = vec![
            self.side_of(bearing.rotor.owner)?,
            self.side_of(bearing.stator.owner)?,
        ];
        self.bearing_instances
            .push(InstanceId(self.instances.len() as u32));
        let state = self.states;
        let instance = |kernel, root| Instance {
            kernel,
            name: bearing.name.clone(),
            sides: sides.clone(),
            own: Vec::new(),
            data: (first..first + data.len()).collect(),
            constraint: 0,
            // The roots read the loop's unknowns: the same as the bearing's.
            state,
            output: 0,
            root,
            span: item.span,
        };
        let main = instance(kernel, 0);
        self.instances.push(main);
        if faults.any() {
            let roots = self
                .try_kernel(&bearing_kernel_name(law, orders, faults, "_roots"), || {
                    bearing_roots_kernel(law, orders, faults)
                })?;
            self.instances.push(instance(roots, first_root));
            for name in names {
                self.notes.roots.push(d::Root {
                    name: format!("{}.{name}", bearing.name).into(),
                    item: bearing.name.clone().into(),
                });
            }
        }
        self.states += states;
        Ok(())
    }

    /// An unbalance on a body.
    pub(super) fn unbalance(&mut self, load: &Load) -> R<()> {
        let item = items(self.model, ItemKind::Unbalance)
            .find(|i| i.name.as_ref().is_some_and(|n| n.text == load.name))
            .ok_or_else(|| internal("an unbalance without its item"))?;
        let fields: Vec<&Field> = item.fields().collect();
        let amount = self
            .scalar_of(&fields, "amount")?
            .ok_or_else(|| internal("an unbalance without an amount"))?;
        let zero = self.data.dag.constant(0.0);
        let phase = self.scalar_of(&fields, "phase")?.unwrap_or(zero);
        let axis = match self.vector_of(&fields, "axis")? {
            Some(v) => unit(&mut self.data.dag, v),
            // Shaft nodes spin about their x axis.
            None => Sym {
                dag: &mut self.data.dag,
            }
            .cv([1.0, 0.0, 0.0]),
        };
        let frame = self.triad(axis);
        let e1 = [frame[0][1], frame[1][1], frame[2][1]];
        let e2 = [frame[0][2], frame[1][2], frame[2][2]];
        let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
        let offset = self.lower.offset(&mut self.data.dag, &mut env, &load.on)?;
        let dag = &mut self.data.dag;
        let c = dag.call(crate::dag::Func::Cos, phase);
        let sn = dag.call(crate::dag::Func::Sin, phase);
        let data: Vec<ExprId> = offset
            .iter()
            .chain(&axis)
            .chain(&e1)
            .chain(&e2)
            .copied()
            .chain([amount, c, sn])
            .collect();
        let first = self.data_slots(&data);
        let kernel = self.kernel("unbalance", unbalance_kernel);
        let side = self.side_of(load.on.owner)?;
        let SideRef::Body(body) = side else {
            return Err(internal("an unbalance on a frame"));
        };
        self.notes.unbalances.push(d::Unbalance {
            name: load.name.clone().into(),
            body,
        });
        self.unbalance_instances.push(self.instances.len());
        let sides = vec![side];
        self.instances.push(Instance {
            kernel,
            name: load.name.clone(),
            sides,
            own: Vec::new(),
            data: (first..first + data.len()).collect(),
            constraint: 0,
            state: 0,
            output: 0,
            root: 0,
            span: item.span,
        });
        Ok(())
    }
}

impl KernelEnv {
    /// `gap(b)`, `current(b)` or `force(b)` of bearing `index` in a per-instance kernel: the
    /// loop is lowered again into this kernel (the same expressions as the bearing's data), its
    /// states and control signal read from the bearing instance's own unknowns, so that the
    /// current and the force are the bearing kernel's.
    pub(super) fn bearing_signal(
        &mut self,
        dag: &mut Dag,
        lower: &Lowerer<'_>,
        func: &str,
        index: usize,
    ) -> R<ExprId> {
        let bearing = lower
            .model
            .bearings
            .get(index)
            .ok_or_else(|| internal("a bearing"))?;
        let instance = *self
            .bearings
            .get(index)
            .ok_or_else(|| internal("a bearing without an instance"))?;
        let coefs = bearing_coefs(lower, dag, self, index)?;
        let rotor = self.kinematics(dag, lower, &bearing.rotor)?;
        let stator = self.kinematics(dag, lower, &bearing.stator)?;
        let mut s = Sym { dag };
        let e = s.mat_vec(&stator.rotation, coefs.axis);
        let diff = s.sub(rotor.position, stator.position);
        let gap = s.dot(e, diff);
        if func == "gap" {
            return Ok(gap);
        }
        // The states x_0 … x_{n−1}, the control signal u (own unknown n), then the hold h or
        // the coils' currents.
        let n: usize = coefs.orders().iter().sum();
        let faults = bearing.faults;
        let own: Vec<ExprId> = (0..bearing_unknowns(bearing.law, coefs.orders(), faults))
            .map(|k| match self.others.get(&(instance, k)) {
                Some(&x) => x,
                None => {
                    let name = match k.cmp(&n) {
                        std::cmp::Ordering::Less => format!("b{}x{k}", instance.index()),
                        std::cmp::Ordering::Equal => format!("b{}u", instance.index()),
                        std::cmp::Ordering::Greater => format!("b{}f{k}", instance.index()),
                    };
                    let (_, x) = self.input(s.dag, name, Input::Other { instance, k });
                    self.others.insert((instance, k), x);
                    x
                }
            })
            .collect();
        let t = match faults.power_loss || faults.sensor_failure {
            true => Some(self.time(s.dag)?),
            false => None,
        };
        let hold = faults.hold().then(|| own[n + 1]);
        let inputs = FaultInputs {
            t,
            hold,
            coils: own[n + 1 + usize::from(faults.hold())..].to_vec(),
        };
        let signals = coefs.signals(s.dag, gap, &own[..n], own[n], inputs)?;
        Ok(match func {
            "current" => signals.current,
            _ => signals.force,
        })
    }
}
