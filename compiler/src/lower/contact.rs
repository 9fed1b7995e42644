//! Touchdown (auxiliary) bearings: a contact across a clearance between a rotor marker and
//! a stator marker, with a Hunt–Crossley normal law, regularised Coulomb friction and
//! optionally a race that spins on its own.
//!
//! Each bearing is three instances over the same data: the contact's forces (and its race's
//! spin equation), its outputs ([`TOUCHDOWN_OUTPUTS`]) and its roots (the penetration of
//! each contact, positive in contact: where the integrators locate onset and separation and
//! restart their steps). The kinematics are the rotor marker's displacement d from the stator
//! marker and its rate, both in the stator's frame, resolved on the bearing's axis a and its
//! transverse axes e₁, e₂ (e₁ the stator axis least aligned with a made orthogonal, e₂ = a × e₁):
//! x = a·d, y = e₁·d, z = e₂·d; and the rotor's spin relative to the stator about a, Ω.
//!
//! **Normal law** of each contact with penetration δ and its rate δ̇ (Hunt and Crossley 1975):
//! F_n = k max(δ, 0)ⁿ max(1 + α δ̇, 0). For a free impact m δ̈ = −F_n with approach speed v₀,
//! m v dv/(1 + αv) = −k δⁿ dδ integrates to (m/α²)(αv − ln(1 + αv)) + k δⁿ⁺¹/(n + 1) = const,
//! so the rebound speed v_r = e v₀ solves −αev₀ − ln(1 − αev₀) = αv₀ − ln(1 + αv₀): e depends
//! on α v₀ alone, whatever k, n and m. Given `restitution` e at `impact_speed` v₀, α = x(e)/v₀
//! with x the root of that equation in (0, 1/e) ([`damping_for_restitution`]); a faster impact
//! rebounds with less, a slower one with more.
//!
//! **Annular**: e = √(y² + z² + ε²) with ε = 10⁻⁶ c (so that the normal n = (y, z)/e and the
//! Jacobian stay finite on the axis, and e − √(y² + z²) < 10⁻¹² c at contact); δ = e − c,
//! δ̇ = (y ẏ + z ż)/e. The contact point is at r n from the rotor marker; the rotor's surface
//! there slides along t = a × n at v_t = t·(ẏ, ż) + Ω r, the race's at ω_race (e + r), so
//! the slip is v_s = v_t − ω_race (e + r). Friction on the rotor: F_f = −μ F_n v_s/√(v_s² + v_ε²)
//! along t (Coulomb's law regularised over the slip speed v_ε). Force on the rotor
//! f = −F_n n + F_f t at the contact point; on the stator −f there. A race takes the
//! friction's moment about the axis, −(e + r) F_f, and its drag −c_d ω_race:
//! I_race ω̇_race = −(e + r) F_f − c_d ω_race, and passes the forces and the drag's
//! reaction on to the stator.
//!
//! **Radial and axial**: two contacts along the axis, δ₊ = x − c and δ₋ = −x − c, with the
//! forces F₊ along −a and F₋ along +a. An axial bearing's faces rub the rotor at its radius r:
//! slip Ω r − ω_race r, a friction moment r F_f about the axis with F_f = −μ (F₊ + F₋) v_s/
//! √(v_s² + v_ε²) and no net friction force.

use mbd_contract::description::{self as d, TOUCHDOWN_OUTPUTS, TouchdownKind};
use mbd_dsl::ast::{Field, Item};

use super::describe::TouchdownNotes;
use super::rotor::{R, element_arg, generalised_force, internal, push_load, unit};
use super::sym::{Sym, V3};
use super::{Builder, DataEnv, Input, Instance, KernelDraft, Row, Side, side_kinematics};
use crate::dae::Kernel;
use crate::dag::{Dag, ExprId, Func2};
use crate::model::Touchdown;

/// Data slots of every touchdown kernel: s_rotor (3), s_stator (3), a (3), e₁ (3), e₂ (3),
/// c, k, n, α, μ, v_ε, r, ε, I_race, c_d.
const DATA: usize = 25;

/// The contact kinematics of one instance, in the stator's frame.
struct Kinematics {
    /// Displacement along e₁, e₂ and a, and their rates.
    y: ExprId,
    z: ExprId,
    x: ExprId,
    ydot: ExprId,
    zdot: ExprId,
    xdot: ExprId,
    /// The rotor's spin relative to the stator about a.
    spin: ExprId,
    /// The rotor marker's displacement from the stator marker, global.
    diff: V3,
    /// The stator's axes (stator to global).
    stator: [[ExprId; 3]; 3],
    /// The rotor's pose, for its generalised force.
    rotor_pose: (super::sym::Quat, [[ExprId; 3]; 3]),
    stator_pose: super::sym::Quat,
}

/// The law's data.
struct Law {
    s_rotor: V3,
    s_stator: V3,
    axes: [V3; 3],
    c: ExprId,
    k: ExprId,
    n: ExprId,
    alpha: ExprId,
    mu: ExprId,
    v_eps: ExprId,
    r: ExprId,
    eps: ExprId,
    race_inertia: ExprId,
    race_drag: ExprId,
}

fn law(data: &[ExprId]) -> Law {
    let v = |at: usize| [data[at], data[at + 1], data[at + 2]];
    Law {
        s_rotor: v(0),
        s_stator: v(3),
        axes: [v(6), v(9), v(12)],
        c: data[15],
        k: data[16],
        n: data[17],
        alpha: data[18],
        mu: data[19],
        v_eps: data[20],
        r: data[21],
        eps: data[22],
        race_inertia: data[23],
        race_drag: data[24],
    }
}

fn kinematics(d: &mut KernelDraft, law: &Law) -> Kinematics {
    let (rotor, stator) = (d.sides[0], d.sides[1]);
    let kr = side_kinematics(&mut d.dag, &rotor, law.s_rotor);
    let ks = side_kinematics(&mut d.dag, &stator, law.s_stator);
    let mut s = Sym { dag: &mut d.dag };
    let diff = s.sub(kr.position, ks.position);
    // The rate of d = A_sᵀ diff: A_sᵀ (ḋiff − ω_s × diff).
    let dv = s.sub(kr.velocity, ks.velocity);
    let turn = s.cross(ks.angular_velocity, diff);
    let dv = s.sub(dv, turn);
    let local = s.mat_t_vec(&ks.rotation, diff);
    let local_rate = s.mat_t_vec(&ks.rotation, dv);
    let w = s.sub(kr.angular_velocity, ks.angular_velocity);
    let w_local = s.mat_t_vec(&ks.rotation, w);
    let [a, e1, e2] = law.axes;
    let lambda = |q: &[ExprId; 7]| [q[3], q[4], q[5], q[6]];
    Kinematics {
        y: s.dot(e1, local),
        z: s.dot(e2, local),
        x: s.dot(a, local),
        ydot: s.dot(e1, local_rate),
        zdot: s.dot(e2, local_rate),
        xdot: s.dot(a, local_rate),
        spin: s.dot(a, w_local),
        diff,
        stator: ks.rotation,
        rotor_pose: (lambda(&rotor.q), kr.rotation),
        stator_pose: lambda(&stator.q),
    }
}

/// k max(δ, 0)ⁿ max(1 + α δ̇, 0).
fn normal_force(dag: &mut Dag, law: &Law, delta: ExprId, rate: ExprId) -> ExprId {
    let zero = dag.constant(0.0);
    let one = dag.constant(1.0);
    let p = dag.call2(Func2::Max, delta, zero);
    let pn = dag.pow(p, law.n);
    let ar = dag.mul(law.alpha, rate);
    let factor = dag.add(one, ar);
    let factor = dag.call2(Func2::Max, factor, zero);
    let kp = dag.mul(law.k, pn);
    dag.mul(kp, factor)
}

/// −μ F_n v/√(v² + v_ε²).
fn friction(dag: &mut Dag, law: &Law, normal: ExprId, slip: ExprId) -> ExprId {
    let v2 = dag.mul(slip, slip);
    let e2 = dag.mul(law.v_eps, law.v_eps);
    let sum = dag.add(v2, e2);
    let root = dag.call(crate::dag::Func::Sqrt, sum);
    let ratio = dag.div(slip, root);
    let mf = dag.mul(law.mu, normal);
    let f = dag.mul(mf, ratio);
    dag.neg(f)
}

/// What one instance's contacts give: in the stator's frame, the force on the rotor at the
/// contact point, that point's offset from the rotor marker, the friction's moment about the
/// axis that a race takes, and the outputs.
struct Contact {
    /// Penetration of each contact (the roots).
    penetrations: Vec<ExprId>,
    /// Force on the rotor, stator frame.
    force: V3,
    /// The contact point's offset from the rotor marker, stator frame.
    arm: V3,
    /// The friction's moment about the axis on the race (or the stator).
    race_moment: ExprId,
    normal: ExprId,
    friction: ExprId,
}

fn contact(dag: &mut Dag, kind: TouchdownKind, law: &Law, k: &Kinematics, race: ExprId) -> Contact {
    let zero = dag.constant(0.0);
    let [a, e1, e2] = law.axes;
    let mut s = Sym { dag };
    match kind {
        TouchdownKind::Annular => {
            let y2 = s.dag.mul(k.y, k.y);
            let z2 = s.dag.mul(k.z, k.z);
            let eps2 = s.dag.mul(law.eps, law.eps);
            let sum = s.dag.sum([y2, z2, eps2]);
            let e = s.dag.call(crate::dag::Func::Sqrt, sum);
            let delta = s.dag.sub(e, law.c);
            let (ny, nz) = (s.dag.div(k.y, e), s.dag.div(k.z, e));
            let yy = s.dag.mul(k.y, k.ydot);
            let zz = s.dag.mul(k.z, k.zdot);
            let num = s.dag.add(yy, zz);
            let rate = s.dag.div(num, e);
            let normal = normal_force(s.dag, law, delta, rate);
            // t = a × n = (−n_z, n_y) in (e₁, e₂).
            let ty = s.dag.neg(nz);
            let tz = ny;
            let a1 = s.dag.mul(ty, k.ydot);
            let a2 = s.dag.mul(tz, k.zdot);
            let surface = s.dag.mul(k.spin, law.r);
            let v_t = s.dag.sum([a1, a2, surface]);
            let lever = s.dag.add(e, law.r);
            let race_surface = s.dag.mul(race, lever);
            let slip = s.dag.sub(v_t, race_surface);
            let friction = friction(s.dag, law, normal, slip);
            let n_vec = {
                let a = s.scale(ny, e1);
                let b = s.scale(nz, e2);
                s.add(a, b)
            };
            let t_vec = {
                let a = s.scale(ty, e1);
                let b = s.scale(tz, e2);
                s.add(a, b)
            };
            let pushed = s.scale(normal, n_vec);
            let pushed = s.neg(pushed);
            let rubbed = s.scale(friction, t_vec);
            let force = s.add(pushed, rubbed);
            let arm = s.scale(law.r, n_vec);
            let fl = s.dag.mul(lever, friction);
            let race_moment = s.dag.neg(fl);
            Contact {
                penetrations: vec![delta],
                force,
                arm,
                race_moment,
                normal,
                friction,
            }
        }
        TouchdownKind::Radial | TouchdownKind::Axial => {
            let plus = s.dag.sub(k.x, law.c);
            let neg_x = s.dag.neg(k.x);
            let minus = s.dag.sub(neg_x, law.c);
            let neg_rate = s.dag.neg(k.xdot);
            let f_plus = normal_force(s.dag, law, plus, k.xdot);
            let f_minus = normal_force(s.dag, law, minus, neg_rate);
            let net = s.dag.sub(f_minus, f_plus);
            let force = s.scale(net, a);
            let normal = s.dag.add(f_plus, f_minus);
            let (friction, race_moment) = if kind == TouchdownKind::Axial {
                let surface = s.dag.mul(k.spin, law.r);
                let race_surface = s.dag.mul(race, law.r);
                let slip = s.dag.sub(surface, race_surface);
                let friction = friction(s.dag, law, normal, slip);
                let m = s.dag.mul(law.r, friction);
                (friction, s.dag.neg(m))
            } else {
                (zero, zero)
            };
            Contact {
                penetrations: vec![plus, minus],
                force,
                arm: [zero; 3],
                race_moment,
                normal,
                friction,
            }
        }
    }
}

/// What every touchdown kernel starts from: its draft with the data and the race's inputs,
/// the law, the race's spin and (with `rate`) its rate, the kinematics and the contacts.
struct Drafted {
    d: KernelDraft,
    law: Law,
    omega: ExprId,
    omega_dot: Option<ExprId>,
    k: Kinematics,
    c: Contact,
}

/// The start of a touchdown kernel of `kind`, with its race's spin as an input when it has a
/// race (and its rate with `rate`), else zero.
fn drafted(kind: TouchdownKind, race: bool, rate: bool) -> Drafted {
    let mut d = KernelDraft::new(2);
    let data = d.data(DATA);
    let law = law(&data);
    let (omega, omega_dot) = if race {
        let (_, w) = d.dag.var("race".to_string());
        d.inputs.push(Input::Own { k: 0, rate: false });
        let wd = rate.then(|| {
            let (_, wd) = d.dag.var("race_dot".to_string());
            d.inputs.push(Input::Own { k: 0, rate: true });
            wd
        });
        (w, wd)
    } else {
        (d.dag.constant(0.0), None)
    };
    let k = kinematics(&mut d, &law);
    let c = contact(&mut d.dag, kind, &law, &k, omega);
    Drafted {
        d,
        law,
        omega,
        omega_dot,
        k,
        c,
    }
}

/// The contact's forces on the rotor and stator, and the race's spin equation.
fn force_kernel(kind: TouchdownKind, race: bool) -> Kernel {
    let Drafted {
        mut d,
        law,
        omega,
        omega_dot,
        k,
        c,
    } = drafted(kind, race, true);
    let mut s = Sym { dag: &mut d.dag };
    let [a, ..] = law.axes;
    // The rotor: f at the contact point, r n from its marker, and an axial bearing's friction
    // as the couple r F_f a about the axis (its forces around the face cancel).
    let arm_moment = s.cross(c.arm, c.force);
    let couple = if kind == TouchdownKind::Axial {
        let m = s.dag.mul(law.r, c.friction);
        Some(s.scale(m, a))
    } else {
        None
    };
    let torque_local = match couple {
        Some(m) => s.add(arm_moment, m),
        None => arm_moment,
    };
    let force = s.mat_vec(&k.stator, c.force);
    let torque = s.mat_vec(&k.stator, torque_local);
    let (lr, ar) = k.rotor_pose;
    let on_rotor = generalised_force(&mut s, lr, &ar, law.s_rotor, force, Some(torque));
    // The stator: −f at the contact point (its moment about the stator marker) and the
    // couple reversed, less what a race keeps of the friction's moment about the axis, plus
    // the race's drag.
    let arm_global = s.mat_vec(&k.stator, c.arm);
    let point = s.add(k.diff, arm_global);
    let reaction = s.neg(force);
    let mut stator_torque = s.cross(point, reaction);
    if let Some(m) = couple {
        let m = s.mat_vec(&k.stator, m);
        stator_torque = s.sub(stator_torque, m);
    }
    let mut residual = Vec::new();
    if let Some(omega_dot) = omega_dot {
        let drag = s.dag.mul(law.race_drag, omega);
        let kept = s.dag.neg(c.race_moment);
        // The stator feels the race's drag and not the friction's moment the race takes.
        let on_stator = s.dag.add(kept, drag);
        let m = s.scale(on_stator, a);
        let m = s.mat_vec(&k.stator, m);
        stator_torque = s.add(stator_torque, m);
        let net = s.dag.sub(c.race_moment, drag);
        let accel = s.dag.div(net, law.race_inertia);
        residual.push((Row::State(0), s.dag.sub(omega_dot, accel)));
    }
    let (_, as_) = (k.stator_pose, k.stator);
    let on_stator = generalised_force(
        &mut s,
        k.stator_pose,
        &as_,
        law.s_stator,
        reaction,
        Some(stator_torque),
    );
    let mut rows = Vec::new();
    push_load(&mut rows, s.dag, Side(0), on_rotor);
    push_load(&mut rows, s.dag, Side(1), on_stator);
    rows.extend(residual);
    let doc = format!(
        "a{} touchdown bearing{}: Hunt-Crossley contact across its clearance with regularised Coulomb friction",
        match kind {
            TouchdownKind::Annular => "n annular",
            TouchdownKind::Radial => " radial",
            TouchdownKind::Axial => "n axial",
        },
        if race { " with a spinning race" } else { "" }
    );
    let own = usize::from(race);
    let mut kernel = d.finish(
        &kernel_name(kind, race, ""),
        &doc,
        rows,
        Vec::new(),
        own,
        DATA,
    );
    kernel.states = own;
    kernel
}

/// The outputs ([`TOUCHDOWN_OUTPUTS`]) or the roots of a touchdown bearing.
fn watch_kernel(kind: TouchdownKind, race: bool, roots: bool) -> Kernel {
    let Drafted {
        mut d,
        law,
        omega,
        k,
        c,
        ..
    } = drafted(kind, race, false);
    let residual: Vec<(Row, ExprId)> = if roots {
        let p = c.penetrations.iter().enumerate();
        p.map(|(i, &e)| (Row::Root(i), e)).collect()
    } else {
        let penetration = match c.penetrations[..] {
            [one] => one,
            [a, b, ..] => d.dag.call2(Func2::Max, a, b),
            [] => d.dag.constant(0.0),
        };
        let whirl = {
            let dag = &mut d.dag;
            let a = dag.mul(k.y, k.zdot);
            let b = dag.mul(k.z, k.ydot);
            let num = dag.sub(a, b);
            let y2 = dag.mul(k.y, k.y);
            let z2 = dag.mul(k.z, k.z);
            let eps2 = dag.mul(law.eps, law.eps);
            let den = dag.sum([y2, z2, eps2]);
            dag.div(num, den)
        };
        let values = [
            penetration,
            c.normal,
            c.friction,
            omega,
            k.y,
            k.z,
            k.x,
            whirl,
            k.spin,
        ];
        values
            .into_iter()
            .enumerate()
            .map(|(i, e)| (Row::Output(i), e))
            .collect()
    };
    let (suffix, what) = if roots {
        ("roots", "roots (each contact's penetration)")
    } else {
        ("outputs", "outputs")
    };
    let own = usize::from(race);
    let mut kernel = d.finish(
        &kernel_name(kind, race, suffix),
        &format!("a touchdown bearing's {what}"),
        residual,
        Vec::new(),
        own,
        DATA,
    );
    kernel.states = own;
    kernel
}

fn kernel_name(kind: TouchdownKind, race: bool, suffix: &str) -> String {
    let kind = match kind {
        TouchdownKind::Annular => "annular",
        TouchdownKind::Radial => "radial",
        TouchdownKind::Axial => "axial",
    };
    let race = if race { "_race" } else { "" };
    let suffix = if suffix.is_empty() {
        String::new()
    } else {
        format!("_{suffix}")
    };
    format!("touchdown_{kind}{race}{suffix}")
}

/// The Hunt–Crossley α v₀ that gives the restitution `e` (module docs): the root x in
/// (0, 1/e) of x − ln(1 + x) + e x + ln(1 − e x), by bisection (the function is positive
/// near 0, where it is x²(1 − e²)/2 + O(x³), and falls to −∞ at 1/e). 0 for e = 1.
pub(crate) fn damping_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let phi = |x: f64| x - x.ln_1p() + e * x + (-e * x).ln_1p();
    let (mut lo, mut hi) = (0.0f64, 1.0 / e);
    // Start above 0, where φ is positive but rounds to zero for tiny x.
    let mut probe = 1e-3 * hi;
    while phi(probe) <= 0.0 && probe > 1e-300 {
        probe *= 0.5;
    }
    lo = lo.max(probe.min(hi));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if phi(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl Builder<'_> {
    /// A touchdown bearing: its three instances (module docs) and its description.
    pub(super) fn touchdown(&mut self, index: usize, item: &Item) -> R<()> {
        let td: Touchdown = self
            .model
            .touchdowns
            .get(index)
            .cloned()
            .ok_or_else(|| internal("a touchdown bearing"))?;
        let fields: Vec<&Field> = item.fields().collect();
        let mut env = DataEnv::new(&mut self.data.inputs, &self.data.dag);
        let s_rotor = self.lower.offset(&mut self.data.dag, &mut env, &td.rotor)?;
        let s_stator = self
            .lower
            .offset(&mut self.data.dag, &mut env, &td.stator)?;
        let axis = match element_arg(item, "axis") {
            Some(e) => match self.data_value(e)? {
                super::SymVal::Vec3(v) => unit(&mut self.data.dag, v),
                _ => return Err(internal("a touchdown axis that is no vector")),
            },
            None => return Err(internal("a touchdown bearing without its axis")),
        };
        let triad = self.triad(axis);
        let axes = [0, 1, 2].map(|j| [triad[0][j], triad[1][j], triad[2][j]]);
        let constant = |b: &mut Self, x: f64| b.data.dag.constant(x);
        let field = |b: &mut Self, name: &str, default: f64| -> R<ExprId> {
            Ok(match b.scalar_of(&fields, name)? {
                Some(e) => e,
                None => constant(b, default),
            })
        };
        let c = field(self, "clearance", f64::NAN)?;
        let k = field(self, "stiffness", f64::NAN)?;
        let n = field(self, "exponent", 1.5)?;
        let e = field(self, "restitution", 1.0)?;
        let e = self
            .data
            .dag
            .as_const(e)
            .ok_or_else(|| internal("a restitution that is no constant"))?;
        let damping = damping_for_restitution(e);
        let x = constant(self, damping);
        let alpha = if damping == 0.0 {
            x
        } else {
            let v0 = field(self, "impact_speed", f64::NAN)?;
            self.data.dag.div(x, v0)
        };
        let mu = field(self, "friction", 0.0)?;
        let v_eps = field(self, "slip_speed", 1e-3)?;
        let r = field(self, "radius", 0.0)?;
        let scale = constant(self, 1e-6);
        let eps = self.data.dag.mul(scale, c);
        let race_inertia = field(self, "race_inertia", 1.0)?;
        let race_drag = field(self, "race_drag", 0.0)?;
        let data: Vec<ExprId> = s_rotor
            .iter()
            .chain(&s_stator)
            .chain(axes.iter().flatten())
            .copied()
            .chain([c, k, n, alpha, mu, v_eps, r, eps, race_inertia, race_drag])
            .collect();
        let first = self.data_slots(&data);
        let sides = vec![
            self.side_of(td.rotor.owner)?,
            self.side_of(td.stator.owner)?,
        ];
        let (kind, race) = (td.kind, td.race);
        let state = self.states;
        let instance = |kernel, output: usize, root: usize| Instance {
            kernel,
            name: td.name.clone(),
            sides: sides.clone(),
            own: Vec::new(),
            data: (first..first + data.len()).collect(),
            constraint: 0,
            // The outputs and roots read the race's spin: the same unknown as the forces'.
            state,
            output,
            root,
            span: item.span,
        };
        let forces = self.kernel(&kernel_name(kind, race, ""), || force_kernel(kind, race));
        let force_instance = self.instances.len();
        self.instances.push(instance(forces, 0, 0));
        let outputs = self.kernel(&kernel_name(kind, race, "outputs"), || {
            watch_kernel(kind, race, false)
        });
        let first_output = self.notes.outputs.len();
        self.instances.push(instance(outputs, first_output, 0));
        for (name, unit) in TOUCHDOWN_OUTPUTS {
            self.notes.outputs.push(d::Output {
                name: format!("{}.{name}", td.name).into(),
                unit: unit.into(),
            });
        }
        let roots = self.kernel(&kernel_name(kind, race, "roots"), || {
            watch_kernel(kind, race, true)
        });
        let first_root = self.notes.roots.len();
        self.instances.push(instance(roots, 0, first_root));
        let names: &[&str] = match kind {
            TouchdownKind::Annular => &["contact"],
            _ => &["contact+", "contact-"],
        };
        for name in names {
            self.notes.roots.push(d::Root {
                name: format!("{}.{name}", td.name).into(),
                item: td.name.clone().into(),
            });
        }
        self.states += usize::from(race);
        self.notes.touchdowns.push(TouchdownNotes {
            name: td.name.clone(),
            kind,
            rotor: td.rotor.clone(),
            stator: td.stator.clone(),
            axis,
            clearance: c,
            radius: r,
            roots: first_root..first_root + names.len(),
            outputs: first_output..first_output + TOUCHDOWN_OUTPUTS.len(),
            instance: force_instance,
        });
        Ok(())
    }
}
