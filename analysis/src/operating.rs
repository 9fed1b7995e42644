//! The operating point: the static equilibrium of a model under its loads (gravity, bias
//! forces) with its rotors at steady spin, in co-rotating unknowns.
//!
//! A body spinning at Ω has λ(t) = λ̃ ⊗ σ(t) with σ the spin about its own axis
//! ([`mbd_runtime::CoRotating`]): in the unknowns ỹ of that change an axisymmetric rotor at
//! steady spin is a constant, ỹ' = 0, and its equations F̃(t, ỹ, ỹ') do not depend on t. The
//! operating point is the root of
//!
//! ```text
//! F̃(0, ỹ, 0) = 0,
//! ```
//!
//! found from the model's consistent initial values by Newton's method on F̃_y. Two things make
//! that system singular or unsolvable for a spinning rotor, and both come from its spin angle:
//! nothing turns it back (every angle is an equilibrium: F̃_y has it in its null space), and a
//! shaft bent by its weight and damped in its own frame (rotating damping) dissipates energy,
//! so a drag torque slows it down and no steady spin exists without a drive. The operating
//! point is therefore that of a rotor *held at its speed*: per spinning body, a drive torque
//! about its spin axis (its load distributed as the body's inertia, E v with v the rate of a
//! unit spin) is one more unknown, and a gauge row (no turn about that axis) one more equation.
//! Their bordered Newton system is regular whenever the rest of the machine has a unique
//! equilibrium; the drive torque found is the rotor's drag at that speed, reported in a note.
//! The linear model is then that of the machine without the drives (a rotor that holds its
//! speed by a motor's torque, the usual assumption of rotordynamics: the spin's own free
//! motion is the pair of zero eigenvalues the modes mark as free). A step that leaves the
//! model's domain (a rotor pushed through its air gap) is halved. The convergence test is the
//! integrators': the weighted norm of the step over the differential unknowns below one, with
//! a relative tolerance of 1e-10. After a full Newton step the matrix's factors are kept for
//! the next (a chord step, on the residual at the new iterate), and kept on while each chord
//! step is at most a tenth of the one before: the error a chord step leaves is about that
//! ratio times the step, so a converged chord step is within a tenth of the tolerance. A
//! chord step that contracts less, or a halved step, takes the matrix afresh next; one that
//! grows is undone and taken again as a Newton step.
//!
//! The point must be steady. It is checked at two more instants (a quarter turn of the fastest
//! spin and one second later): a moving frame (a deck at sea, a hub that does not turn with the
//! shaft) leaves a residual there, and the analysis is refused, naming the equation. A rotor
//! that is not axisymmetric (a rigid body whose inertia differs about the two axes across its
//! spin) keeps a steady equilibrium, but its co-rotating Jacobian turns with it: the linear
//! model is periodic (Floquet theory would be needed), and the operating point carries a note
//! saying that the analyses give the model at its angle at t = 0.

use mbd_runtime::contract::description::{
    BodyKind, BodyPart, Level, STAGES, SpinParam, UnknownOf, body_angular_velocity,
};
use mbd_runtime::{CoRotating, CscPattern, Description, Expansion, LinearSolver, Model, SparseLu};
use std::sync::Arc;

use faer::Mat;
use faer::linalg::solvers::SolveLstsq;

use crate::Error;

/// The param that sets a rotor's speed, as the model's description finds it (a shaft's
/// `spin = slope · param + offset`).
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedParam {
    /// The param's name.
    pub name: String,
    /// How it sets the spin, rad/s.
    pub spin: SpinParam,
}

impl SpeedParam {
    /// The param that sets the spin of the model's shafts: `named`, which must set some
    /// shaft's spin, or the only param that does. An error names the params that do.
    pub fn find(description: &Description, named: Option<&str>) -> Result<SpeedParam, Error> {
        let spins: Vec<SpinParam> = {
            let mut list: Vec<SpinParam> = Vec::new();
            for p in description.shafts.iter().filter_map(|s| s.spin.param) {
                if !list.iter().any(|q| q.param == p.param) {
                    list.push(p);
                }
            }
            list
        };
        let name_of = |p: &SpinParam| description.params[p.param.index()].name.to_string();
        let listed = || {
            let names: Vec<String> = spins.iter().map(|p| format!("`{}`", name_of(p))).collect();
            names.join(", ")
        };
        match named {
            Some(name) => {
                if description.param(name).is_none() {
                    let known: Vec<&str> = description.params.iter().map(|p| &*p.name).collect();
                    return Err(Error::new(format!(
                        "--param {name}: the model has no param `{name}` (its params: {})",
                        if known.is_empty() {
                            "none".into()
                        } else {
                            known.join(", ")
                        }
                    )));
                }
                spins
                    .iter()
                    .find(|p| name_of(p) == name)
                    .map(|p| SpeedParam {
                        name: name.into(),
                        spin: *p,
                    })
                    .ok_or_else(|| {
                        Error::new(format!(
                            "--param {name}: param `{name}` sets no shaft's spin (a shaft's `spin` must be a multiple of it plus a constant){}",
                            if spins.is_empty() {
                                String::new()
                            } else {
                                format!("; the params that do: {}", listed())
                            }
                        ))
                    })
            }
            None => match spins.as_slice() {
                [p] => Ok(SpeedParam {
                    name: name_of(p),
                    spin: *p,
                }),
                [] => Err(Error::new(
                    "the model has no param that sets a shaft's spin, so a speed cannot be set: give a shaft `spin = <param> * <factor>` (rpm: `speed_rpm * 2*pi/60`)",
                )),
                _ => Err(Error::new(format!(
                    "the model has several params that set a shaft's spin ({}): name one with --param",
                    listed()
                ))),
            },
        }
    }

    /// The param's value for a speed in rpm.
    pub fn value_for_rpm(&self, rpm: f64) -> f64 {
        self.spin.value_for(rpm * std::f64::consts::PI / 30.0)
    }
}

/// A model's operating point (module docs).
pub struct OperatingPoint<M: Model> {
    /// The model in co-rotating unknowns (the bodies that spin at its initial values).
    pub model: CoRotating<M>,
    /// ỹ at the operating point (ỹ' = 0), at t = 0.
    pub y: Vec<f64>,
    /// ỹ₀, the model's initial values the search started from (for [`OperatingPoint::guess`]).
    initial: Vec<f64>,
    /// The rows' scales its residuals were judged by.
    scale: Vec<f64>,
    /// The fastest spin of a body, rad/s (0 when nothing spins).
    pub spin: f64,
    /// Each body's angular velocity in its own frame at the operating point (the
    /// description's bodies, in order), rad/s.
    pub spins: Vec<[f64; 3]>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// What the analyses should say about the point: a linearisation that turns with the
    /// rotor (one that is not axisymmetric), loads that change in time.
    pub notes: Vec<String>,
}

/// A start for the search for an operating point: a neighbouring point's correction of its
/// model's initial values ([`OperatingPoint::guess`]).
#[derive(Clone)]
pub struct Guess {
    /// ỹ − ỹ₀.
    correction: Vec<f64>,
    /// The rows' scales the point's residuals were judged by: a neighbouring speed's are as
    /// good, and reusing them saves a Jacobian.
    scale: Vec<f64>,
    /// The co-rotating Jacobian's pattern, which does not depend on the speed.
    expansion: Arc<Expansion>,
}

impl std::fmt::Debug for Guess {
    /// The correction's size, not the pattern it carries (megabytes for a large model).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Guess")
            .field("unknowns", &self.correction.len())
            .finish_non_exhaustive()
    }
}

/// Whether the search for an operating point checks that it stays one (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Steadiness {
    /// At two later instants: an error for a point that moves, notes for the rest.
    Check,
    /// Not at all: the caller has checked it at another speed.
    Assume,
}

/// Iterations before the search for the operating point gives up.
const MAX_ITERATIONS: usize = 100;
/// The relative tolerance of the operating point's unknowns.
const RTOL: f64 = 1e-10;

impl<M: Model> OperatingPoint<M> {
    /// The operating point of `model` at its current params (module docs). The model's
    /// unbalances should be switched off first (`Model::switch_unbalances`): they are
    /// inputs of the linear model, not part of its equilibrium.
    pub fn find(model: M) -> Result<Self, Error> {
        Self::find_with(model, Steadiness::Check)
    }

    /// [`OperatingPoint::find`], its steadiness checked or assumed: a sweep over speeds checks
    /// it at its ends only, since what makes a point unsteady (a moving frame, loads in time, a
    /// rotor that is not axisymmetric) does not depend on the speed, and the check costs half
    /// the search's Jacobians.
    pub fn find_with(model: M, steadiness: Steadiness) -> Result<Self, Error> {
        Self::find_from(model, steadiness, None)
    }

    /// [`OperatingPoint::find_with`], Newton started from the model's initial values moved by
    /// a previous point's correction ([`OperatingPoint::guess`]): a sweep's neighbouring
    /// speed, whose deflections under the loads differ little, so that Newton takes one or two
    /// iterations instead of four or five. A guess of the wrong size is ignored; a search from
    /// it that fails is tried again from the initial values.
    pub fn find_from(
        model: M,
        steadiness: Steadiness,
        guess: Option<&Guess>,
    ) -> Result<Self, Error> {
        let (y0, _) = model.initial(0.0)?;
        let spins = spins_of(&model, &y0);
        let spin = spins
            .iter()
            .map(|w| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt())
            .fold(0.0, f64::max);
        let co = CoRotating::described_reusing(model, None, &y0, guess.map(|g| &g.expansion))?;
        let n = co.n_unknowns();
        let (mut initial, mut yp) = (y0, vec![0.0; n]);
        co.inner_to_own(0.0, &mut initial, &mut yp);
        let guess = guess.filter(|g| g.correction.len() == n && g.scale.len() == n);
        // The rows' scales from the initial values (or the guess's, from its own), whatever
        // the start.
        let scale = match guess {
            Some(g) => g.scale.clone(),
            None => row_scales(&co, &initial, &residual_at(&co, &initial)),
        };
        let cold = initial.clone();
        let found = match guess {
            Some(g) => {
                let start = initial
                    .iter()
                    .zip(&g.correction)
                    .map(|(y, d)| y + d)
                    .collect();
                search(&co, start, &scale, &spins).or_else(|_| search(&co, cold, &scale, &spins))
            }
            None => search(&co, cold, &scale, &spins),
        }?;
        let Found {
            y,
            iterations,
            mut notes,
        } = found;
        if steadiness == Steadiness::Check {
            let mut checked = steady(&co, &y, &scale, spin)?;
            checked.append(&mut notes);
            notes = checked;
        }
        Ok(OperatingPoint {
            model: co,
            y,
            initial,
            scale,
            spin,
            spins,
            iterations,
            notes,
        })
    }
}

/// What [`search`] finds: the point, its iterations and its notes (the drive's torque).
struct Found {
    y: Vec<f64>,
    iterations: usize,
    notes: Vec<String>,
}

/// F̃(0, ỹ, 0).
fn residual_at<M: Model>(co: &CoRotating<M>, y: &[f64]) -> Vec<f64> {
    let n = co.n_unknowns();
    let mut r = vec![0.0; n];
    co.residual(0.0, y, &vec![0.0; n], &mut r);
    r
}

/// Newton's search for the operating point from `start` (module docs).
fn search<M: Model>(
    co: &CoRotating<M>,
    start: Vec<f64>,
    scale: &[f64],
    spins: &[[f64; 3]],
) -> Result<Found, Error> {
    let n = co.n_unknowns();
    let mut y = start;
    let zero = vec![0.0; n];
    let atol = tolerances(co);
    let mut r = vec![0.0; n];
    co.residual(0.0, &y, &zero, &mut r);
    let size = |r: &[f64]| {
        r.iter()
            .zip(scale)
            .map(|(r, s)| (r / s).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let drives = Drives::of(co, &y, spins);
    let p = co.pattern();
    let mut torque = vec![0.0; drives.len()];
    let mut solver: Option<Newton> = None;
    // Whether the last step kept the factors of an earlier iterate's matrix (a chord step),
    // and the step's size before it.
    let mut reuse = false;
    let mut previous = f64::INFINITY;
    let mut iterations = 0;
    let mut converged = size(&r) == 0.0;
    while !converged && iterations < MAX_ITERATIONS {
        iterations += 1;
        let m = drives.len();
        let chord = reuse && solver.is_some();
        // F̃_y for a fresh matrix, and F̃_y' for the drives' loads E v (which the residual
        // takes at every iterate, whatever the matrix): neither for a chord step without
        // drives.
        let (fy, e) = if chord && m == 0 {
            (Vec::new(), Vec::new())
        } else {
            parts(&co, 0.0, &y)
        };
        let loads = drives.loads(p, &e);
        let singular = || {
            Error::new(
                "the search for the operating point met a singular Jacobian: the model has no unique static equilibrium (a body nothing holds, a motion no spring or bearing resists)",
            )
        };
        if !chord {
            let mut triplets = Vec::with_capacity(p.nnz() + 2 * m * 8);
            for col in 0..n {
                for k in p.col_range(col) {
                    triplets.push((p.row_idx()[k], col, fy[k]));
                }
            }
            for (b, (load, gauge)) in loads.iter().zip(&drives.gauges).enumerate() {
                for &(i, x) in load {
                    triplets.push((i, n + b, x));
                }
                for &(i, x) in gauge {
                    triplets.push((n + b, i, x));
                }
            }
            let newton = match solver.take() {
                Some(newton) if newton.fits(&triplets) => newton,
                _ => Newton::new(n + m, &triplets).map_err(|_| singular())?,
            };
            let newton = solver.insert(newton);
            newton.factor(&triplets).map_err(|_| singular())?;
        }
        let Some(newton) = solver.as_mut() else {
            return Err(singular());
        };
        let lu = &mut newton.lu;
        // The drives' torques enter the residual as −(their loads): F̃ + Σ τ_b E v_b.
        let mut rhs: Vec<f64> = r.iter().map(|x| -x).collect();
        for (load, t) in loads.iter().zip(&torque) {
            for &(i, x) in load {
                rhs[i] -= x * t;
            }
        }
        rhs.extend(std::iter::repeat_n(0.0, m));
        lu.solve(&mut rhs).map_err(|_| singular())?;
        let (step, torque_step) = rhs.split_at(n);
        let weighted = {
            let d = co.differential();
            let (mut sum, mut count) = (0.0, 0usize);
            for i in (0..n).filter(|&i| d[i]) {
                let w = RTOL * y[i].abs() + atol[i];
                sum += (step[i] / w).powi(2);
                count += 1;
            }
            (sum / count.max(1) as f64).sqrt()
        };
        if !weighted.is_finite() {
            return Err(singular());
        }
        // A step that leaves the model's domain (a rotor through its air gap) is halved,
        // up to 30 times.
        let mut alpha = 1.0;
        let start = y.clone();
        let mut finite = false;
        for _ in 0..30 {
            for ((y, s), y0) in y.iter_mut().zip(step).zip(&start) {
                *y = y0 + alpha * s;
            }
            co.residual(0.0, &y, &zero, &mut r);
            finite = size(&r).is_finite();
            if finite {
                break;
            }
            alpha *= 0.5;
        }
        if !finite {
            break;
        }
        for (t, d) in torque.iter_mut().zip(torque_step) {
            *t += alpha * d;
        }
        // A chord step's size against the step before it is the iteration's contraction ρ,
        // and the error left after it about ρ times the step: the factors are kept while
        // ρ ≤ 0.1 (a tenth of the tolerance left) and taken afresh otherwise, or after a
        // halved step. A chord step that grows (ρ > 1) is undone, and taken again as a
        // Newton step.
        let contraction = weighted / previous;
        if chord && contraction > 1.0 {
            y.copy_from_slice(&start);
            for (t, d) in torque.iter_mut().zip(torque_step) {
                *t -= alpha * d;
            }
            co.residual(0.0, &y, &zero, &mut r);
            reuse = false;
            continue;
        }
        let contracting = !chord || contraction <= 0.1;
        converged = weighted <= 1.0 && alpha == 1.0 && contracting;
        reuse = alpha == 1.0 && contracting;
        previous = weighted;
    }
    if !converged {
        let worst = worst_row(&r, scale);
        let described = co
            .description()
            .map_or_else(|| format!("row {worst}"), |d| equation_name(d, worst));
        return Err(Error::new(format!(
            "the operating point did not converge in {iterations} Newton iterations: the worst residual is {} in {described} (is the model statically stable at this speed? a bearing loop that cannot carry the load?)",
            shown(r[worst])
        )));
    }
    let mut notes = Vec::new();
    let drag = drives.torque(p, &full_rates(co, &y), &torque);
    if drag != 0.0 {
        notes.push(format!(
                "the rotor's spin is held by a drive torque of {} N m against its drag at this speed (the material damping of a shaft bent by its loads): no steady spin without it",
                shown(drag)
            ));
    }
    Ok(Found {
        y,
        iterations,
        notes,
    })
}

/// The bordered Newton matrix's pattern and LU (the runtime's simplicial LU, as the
/// integrator's), kept over the iterations: its symbolic analysis once, and each entry's slot
/// once for a sequence of entries that repeats.
struct Newton {
    pattern: CscPattern,
    lu: SparseLu,
    /// The (row, column) of each entry of the last sequence factorised, and its slot.
    keys: Vec<(usize, usize)>,
    slots: Vec<usize>,
}

impl Newton {
    /// The pattern of `entries` (row, column, value; repeats summed) and its symbolic LU.
    fn new(n: usize, entries: &[(usize, usize, f64)]) -> Result<Newton, ()> {
        let pattern =
            CscPattern::from_entries(n, entries.iter().map(|t| (t.0, t.1))).map_err(|_| ())?;
        let lu = SparseLu::new(&pattern).map_err(|_| ())?;
        Ok(Newton {
            pattern,
            lu,
            keys: Vec::new(),
            slots: Vec::new(),
        })
    }

    /// Whether `entries` are the last sequence factorised, place by place.
    fn repeats(&self, entries: &[(usize, usize, f64)]) -> bool {
        self.keys.len() == entries.len()
            && self
                .keys
                .iter()
                .zip(entries)
                .all(|(k, t)| k.0 == t.0 && k.1 == t.1)
    }

    /// Whether every entry falls inside the pattern.
    fn fits(&self, entries: &[(usize, usize, f64)]) -> bool {
        self.repeats(entries)
            || entries
                .iter()
                .all(|t| self.pattern.find(t.0, t.1).is_some())
    }

    /// Factorises the matrix of `entries`, which [`Newton::fits`].
    fn factor(&mut self, entries: &[(usize, usize, f64)]) -> Result<(), ()> {
        if !self.repeats(entries) {
            self.keys = entries.iter().map(|t| (t.0, t.1)).collect();
            self.slots = entries
                .iter()
                .map(|t| self.pattern.find(t.0, t.1).ok_or(()))
                .collect::<Result<_, _>>()?;
        }
        let mut values = vec![0.0; self.pattern.nnz()];
        for (t, &k) in entries.iter().zip(&self.slots) {
            values[k] += t.2;
        }
        self.lu.factor(&values).map_err(|_| ())
    }
}

impl<M: Model> OperatingPoint<M> {
    /// This point's correction of the model's initial values, ỹ − ỹ₀: a start for the search
    /// at a neighbouring speed ([`OperatingPoint::find_from`]).
    pub fn guess(&self) -> Guess {
        Guess {
            correction: self
                .y
                .iter()
                .zip(&self.initial)
                .map(|(y, y0)| y - y0)
                .collect(),
            scale: self.scale.clone(),
            expansion: self.model.expansion(),
        }
    }

    /// The number of unknowns.
    pub fn n(&self) -> usize {
        self.y.len()
    }

    /// The Jacobian parts at the operating point in the model's pattern: (pattern, F̃_y,
    /// F̃_y'), the values by the pattern's entries.
    pub fn jacobian_values(&self) -> (&mbd_runtime::CscPattern, Vec<f64>, Vec<f64>) {
        let (fy, fp) = parts(&self.model, 0.0, &self.y);
        (self.model.pattern(), fy, fp)
    }

    /// The Jacobian parts at the operating point, dense: (F̃_y, F̃_y').
    pub fn jacobians(&self) -> (Mat<f64>, Mat<f64>) {
        let n = self.n();
        let (p, fy, fp) = self.jacobian_values();
        let (mut a, mut e) = (Mat::<f64>::zeros(n, n), Mat::<f64>::zeros(n, n));
        for col in 0..n {
            for k in p.col_range(col) {
                let row = p.row_idx()[k];
                a[(row, col)] = fy[k];
                e[(row, col)] = fp[k];
            }
        }
        (a, e)
    }
}

/// Each body's body-frame angular velocity 2 vec(λ* ⊗ λ̇) in the model's own initial values
/// `y0`, rad/s.
fn spins_of(model: &impl Model, y0: &[f64]) -> Vec<[f64; 3]> {
    let Some(d) = model.description() else {
        return Vec::new();
    };
    d.bodies
        .iter()
        .map(|b| {
            let l = y0
                .get(b.unknowns.orientation())
                .and_then(|s| <[f64; 4]>::try_from(s).ok());
            let w = y0
                .get(b.unknowns.rates())
                .and_then(|s| <[f64; 4]>::try_from(s).ok());
            match (l, w) {
                (Some(l), Some(w)) => body_angular_velocity(l, w),
                _ => [0.0; 3],
            }
        })
        .collect()
}

/// What holds each spinning body's spin steady at the operating point (module docs): a drive
/// torque about its axis, distributed as the body's inertia, and a gauge that keeps its spin
/// angle where it is.
///
/// For a body with co-rotating quaternion λ̃ spinning about its body axis a, v = λ̃ ⊗ [0, a/2]
/// is the quaternion's rate of a unit angular velocity about a. At the angle unknowns, v is
/// the direction of a turn about a (the gauge row vᵀ δλ̃ = 0 allows none); at the rate
/// unknowns, E v is the generalised force of an angular acceleration about a times the body's
/// inertia (the drive's load, scaled by a torque τ per unit polar inertia).
struct Drives {
    /// Per spinning body: v at its angle unknowns (the gauge row).
    gauges: Vec<Vec<(usize, f64)>>,
    /// Per spinning body: v at its rate unknowns.
    rates: Vec<Vec<(usize, f64)>>,
}

impl Drives {
    /// The drives of the bodies that spin at the operating point (about their spin axis), and
    /// of those that could but stand still: shaft nodes (about their x axis) and bodies whose
    /// description gives a spin at the params' defaults (about its axis). A rotor at rest is
    /// as free to turn about its axis as a spinning one.
    fn of(model: &impl Model, y: &[f64], spins: &[[f64; 3]]) -> Drives {
        let (mut gauges, mut rates) = (Vec::new(), Vec::new());
        let unit = |w: [f64; 3]| {
            let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            (norm > 0.0).then(|| w.map(|x| x / norm))
        };
        if let Some(d) = model.description() {
            for (body, w) in d.bodies.iter().zip(spins) {
                let axis = unit(*w).or(match body.kind {
                    BodyKind::ShaftNode { .. } => Some([1.0, 0.0, 0.0]),
                    BodyKind::Rigid => unit(body.initial_spin),
                });
                let Some(a) = axis else {
                    continue;
                };
                let l = body.unknowns.orientation();
                let lambda: [f64; 4] = match y.get(l.clone()).map(<[f64; 4]>::try_from) {
                    Some(Ok(q)) => q,
                    _ => continue,
                };
                let v = quat_mul(lambda, [0.0, a[0] / 2.0, a[1] / 2.0, a[2] / 2.0]);
                gauges.push(l.zip(v).collect());
                rates.push(body.unknowns.rates().zip(v).collect());
            }
        }
        Drives { gauges, rates }
    }

    fn len(&self) -> usize {
        self.gauges.len()
    }

    /// Each drive's load E v (sparse), from F̃_y' in the model's pattern.
    fn loads(&self, p: &mbd_runtime::CscPattern, e: &[f64]) -> Vec<Vec<(usize, f64)>> {
        self.rates
            .iter()
            .map(|v| {
                let mut load: Vec<(usize, f64)> = Vec::new();
                for &(col, x) in v {
                    for k in p.col_range(col) {
                        let row = p.row_idx()[k];
                        match load.iter_mut().find(|(r, _)| *r == row) {
                            Some((_, acc)) => *acc += e[k] * x,
                            None => load.push((row, e[k] * x)),
                        }
                    }
                }
                load
            })
            .collect()
    }

    /// The drives' total torque about their axes, N m: τ_b vᵀ E v per body, E = F̃_y'.
    fn torque(&self, p: &mbd_runtime::CscPattern, e: &[f64], torque: &[f64]) -> f64 {
        self.loads(p, e)
            .iter()
            .zip(&self.rates)
            .zip(torque)
            .map(|((load, v), t)| {
                let inertia: f64 = v
                    .iter()
                    .map(|&(i, x)| x * load.iter().find(|(r, _)| *r == i).map_or(0.0, |(_, l)| *l))
                    .sum();
                inertia * t
            })
            .sum()
    }
}

/// F̃_y' of the model at (0, y, 0) in its pattern.
fn full_rates(model: &impl Model, y: &[f64]) -> Vec<f64> {
    parts(model, 0.0, y).1
}

/// F̃_y and F̃_y' at (t, y, 0) in the model's pattern: from one evaluation where the model
/// gives the two parts, else from two Jacobians ((F̃_y + F̃_y') − F̃_y).
fn parts(model: &impl Model, t: f64, y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let zero = vec![0.0; y.len()];
    let nnz = model.pattern().nnz();
    let (mut fy, mut fp) = (vec![0.0; nnz], vec![0.0; nnz]);
    if !model.jacobian_parts(t, y, &zero, &mut fy, &mut fp) {
        model.jacobian(t, y, &zero, 0.0, &mut fy);
        model.jacobian(t, y, &zero, 1.0, &mut fp);
        for (e, a) in fp.iter_mut().zip(&fy) {
            *e -= a;
        }
    }
    (fy, fp)
}

/// The Hamilton product p ⊗ q.
fn quat_mul(p: [f64; 4], q: [f64; 4]) -> [f64; 4] {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// Absolute tolerances of the operating point's unknowns by what they are.
fn tolerances(model: &impl Model) -> Vec<f64> {
    let n = model.n_unknowns();
    let Some(d) = model.description() else {
        return vec![1e-13; n];
    };
    (0..n)
        .map(|i| match d.unknowns.get(i).map(|u| u.of) {
            Some(UnknownOf::Body { part, .. }) => match part {
                BodyPart::Position | BodyPart::Orientation => 1e-13,
                BodyPart::Velocity | BodyPart::Rate => 1e-11,
            },
            _ => 1e-13,
        })
        .collect()
}

/// Each row's scale: Σⱼ |∂Fᵢ/∂yⱼ| (|yⱼ| + 10⁻³) + |Fᵢ| at the start, the size of the terms
/// that cancel in it (a beam's force from node positions of 0.4 m, a weight against a bearing
/// force) or, where the state holds none (a moment about an axis nothing is turned about),
/// that of a motion of a millimetre or a milliradian. A residual is judged against it.
fn row_scales(model: &impl Model, y: &[f64], r0: &[f64]) -> Vec<f64> {
    let n = model.n_unknowns();
    let p = model.pattern();
    let mut values = vec![0.0; p.nnz()];
    model.jacobian(0.0, y, &vec![0.0; n], 0.0, &mut values);
    let mut s: Vec<f64> = r0.iter().map(|r| r.abs()).collect();
    for (col, y) in y.iter().enumerate() {
        for k in p.col_range(col) {
            s[p.row_idx()[k]] += values[k].abs() * (y.abs() + 1e-3);
        }
    }
    let largest = s.iter().copied().fold(0.0, f64::max);
    s.iter()
        .map(|x| x.max(1e-12 * largest).max(f64::MIN_POSITIVE))
        .collect()
}

/// The row whose residual is largest against its scale.
fn worst_row(r: &[f64], scale: &[f64]) -> usize {
    (0..r.len())
        .max_by(|&a, &b| {
            let (ra, rb) = ((r[a] / scale[a]).abs(), (r[b] / scale[b]).abs());
            ra.total_cmp(&rb)
        })
        .unwrap_or(0)
}

/// Checks that the operating point stays one (module docs), at a quarter turn of the fastest
/// spin and a second later. The differential unknowns must stay; the algebraic ones (the
/// multipliers, whose rows turn with a rotating frame's constraint equations) are solved
/// again there by least squares. A residual that changes (from t = 0's) with a Jacobian that
/// does not is a load that changes in time (a shaker's force): an input the linear model
/// leaves out, said in a note. A Jacobian whose differential rows and columns change is a
/// rotor that is not axisymmetric: a note too, if the residual stays; both changing is no
/// steady point: an error naming the equation.
fn steady(model: &impl Model, y: &[f64], scale: &[f64], spin: f64) -> Result<Vec<String>, Error> {
    let n = y.len();
    let zero = vec![0.0; n];
    let quarter = if spin > 0.0 {
        std::f64::consts::FRAC_PI_2 / spin
    } else {
        0.25
    };
    let p = model.pattern();
    // F̃_y at t (the later instants need no F̃_y').
    let jacobian = |t: f64, y: &[f64]| {
        let mut fy = vec![0.0; p.nnz()];
        model.jacobian(t, y, &zero, 0.0, &mut fy);
        fy
    };
    let (j0, e0) = parts(model, 0.0, y);
    // Differential columns and rows: those with an entry of F̃_y'.
    let (mut d_col, mut d_row) = (vec![false; n], vec![false; n]);
    for (col, differential) in d_col.iter_mut().enumerate() {
        for k in p.col_range(col) {
            if e0[k] != 0.0 {
                *differential = true;
                d_row[p.row_idx()[k]] = true;
            }
        }
    }
    // The multipliers, re-solved at the later instants (their rows turn with a rotating
    // frame's constraints); not the bearings' control signals, which would absorb a changing
    // load on the rotor into a change of the signal and name its row instead of the load's.
    let controls: Vec<usize> = model
        .description()
        .map(|d| d.bearings.iter().map(|b| b.control).collect())
        .unwrap_or_default();
    let algebraic: Vec<usize> = (0..n)
        .filter(|&j| !d_col[j] && !controls.contains(&j))
        .collect();
    let mut row_max = vec![0.0f64; n];
    for col in 0..n {
        for k in p.col_range(col) {
            let row = p.row_idx()[k];
            row_max[row] = row_max[row].max(j0[k].abs());
        }
    }
    let mut r0 = vec![0.0; n];
    model.residual(0.0, y, &zero, &mut r0);
    let (mut turned, mut loaded) = (false, None);
    for t in [quarter, quarter + 1.0] {
        // The algebraic unknowns at t: y + δz with F̃_z δz = −(F̃(t) − F̃(0)) least squares.
        let mut r = vec![0.0; n];
        model.residual(t, y, &zero, &mut r);
        let jt = jacobian(t, y);
        let mut y_t = y.to_vec();
        if !algebraic.is_empty() {
            let mut fz = Mat::<f64>::zeros(n, algebraic.len());
            for (c, &col) in algebraic.iter().enumerate() {
                for k in p.col_range(col) {
                    fz[(p.row_idx()[k], c)] = jt[k];
                }
            }
            let rhs = Mat::<f64>::from_fn(n, 1, |i, _| r0[i] - r[i]);
            let dz = fz.qr().solve_lstsq(&rhs);
            for (c, &col) in algebraic.iter().enumerate() {
                if dz[(c, 0)].is_finite() {
                    y_t[col] += dz[(c, 0)];
                }
            }
            model.residual(t, &y_t, &zero, &mut r);
        }
        let change: Vec<f64> = r.iter().zip(&r0).map(|(a, b)| a - b).collect();
        let worst = worst_row(&change, scale);
        if (change[worst] / scale[worst]).abs() > 1e-8 || !change[worst].is_finite() {
            loaded.get_or_insert((t, worst, change[worst]));
        }
        let j1 = jacobian(t, &y_t);
        for col in (0..n).filter(|&c| d_col[c]) {
            for k in p.col_range(col) {
                let row = p.row_idx()[k];
                turned |= d_row[row] && (j1[k] - j0[k]).abs() > 1e-9 * row_max[row];
            }
        }
    }
    let name = |row: usize| {
        model
            .description()
            .map_or_else(|| format!("row {row}"), |d| equation_name(d, row))
    };
    let mut notes = Vec::new();
    if let Some((t, row, value)) = loaded {
        if turned {
            return Err(Error::new(format!(
                "the model has no steady operating point: at t = {} s the equilibrium of t = 0 leaves {} in {} and its Jacobian has changed (a frame that moves, a hub that does not turn with its shaft; set the deck's motion to zero for a linear analysis)",
                shown(t),
                shown(value),
                name(row)
            )));
        }
        notes.push(format!(
            "the model's loads change in time (at t = {} s, {} in {}): the operating point balances those of t = 0, and the linear model leaves their variation out",
            shown(t),
            shown(value),
            name(row)
        ));
    } else if turned {
        notes.push("the model's linearisation turns with its rotor (a rotor that is not axisymmetric, or a load fixed to it): its linear model is periodic, and these results are those of the rotor's angle at t = 0".to_string());
    }
    Ok(notes)
}

pub(crate) use mbd_runtime::contract::rules::shown;

/// The equation of row `row` in words: rows share their indices with the unknowns, and each
/// row is the equation its unknown's owner contributes there.
pub fn equation_name(d: &Description, row: usize) -> String {
    let Some(unknown) = d.unknowns.get(row) else {
        return format!("row {row}");
    };
    let xyz = ["x", "y", "z"];
    let what = match unknown.of {
        UnknownOf::Body { body, part, k } => {
            let name = &d.bodies[body.index()].name;
            let k = k as usize;
            match part {
                BodyPart::Position => {
                    format!("the kinematics of `{name}`'s position {}", xyz[k.min(2)])
                }
                BodyPart::Orientation => format!("the kinematics of `{name}`'s quaternion λ{k}"),
                BodyPart::Velocity => {
                    format!("the force balance of `{name}` along {}", xyz[k.min(2)])
                }
                BodyPart::Rate => {
                    format!("the moment balance of `{name}` (its quaternion's row λ{k})")
                }
            }
        }
        UnknownOf::BearingState { bearing, stage, k } => format!(
            "the {} state {k} of bearing `{}`",
            STAGES.get(stage as usize).copied().unwrap_or("loop"),
            d.bearings[bearing.index()].name
        ),
        UnknownOf::BearingControl { bearing } => format!(
            "the control signal of bearing `{}` (the amplifier's input)",
            d.bearings[bearing.index()].name
        ),
        UnknownOf::BearingHold { bearing } => format!(
            "the hold of bearing `{}`'s amplifier command after its power loss",
            d.bearings[bearing.index()].name
        ),
        UnknownOf::BearingCoil { bearing, k } => format!(
            "the current of coil {k} of bearing `{}` (L di/dt = V - R i)",
            d.bearings[bearing.index()].name
        ),
        UnknownOf::RaceSpeed { touchdown } => format!(
            "the spin balance of touchdown bearing `{}`'s race",
            d.touchdowns[touchdown.index()].name
        ),
        UnknownOf::Multiplier {
            constraint,
            level,
            k,
        } => format!(
            "constraint `{}` ({} level, equation {k})",
            d.constraints[constraint.index()].name,
            match level {
                Level::Position => "position",
                Level::Velocity => "velocity",
            }
        ),
    };
    format!("{what} [row of `{}`]", unknown.name)
}
