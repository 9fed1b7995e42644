//! The modes of the linear model: eigenvalues λ = σ + iω of A_r with their shapes, whirl and
//! what moves.
//!
//! - Frequency ω = |Im λ| (rad/s, and ω/2π Hz), damping ratio ζ = −σ/|λ|, logarithmic
//!   decrement δ = −2πσ/ω (the ratio of successive peaks of a free oscillation is e^δ).
//! - Whirl: a rotor point moving as Re(u e^{iωt}) in the plane across the shaft's axis a, with
//!   components u₁, u₂ along e₁, e₂ (e₁ × e₂ = a), turns about a at the mean rate
//!   ⟨u₁u̇₂ − u₂u̇₁⟩ = −ω Im(ū₁u₂). Summed over the rotor's nodes and set against their
//!   amplitudes, −2 Σ Im(ū₁u₂) / Σ(|u₁|² + |u₂|²) is the orbits' circularity, +1 for circles
//!   turning about +a; a mode whirls forward when it turns as the rotor spins (backward the
//!   other way; at rest, forward means about +a). Between −0.2 and 0.2 the orbits are
//!   near-lines: "mixed".
//! - What moves: the modal participation factors p_j = vⱼ wⱼ (right and left eigenvector
//!   components of each state; they sum to one over the states), each state's share given to
//!   the unknowns of its block of the reduction ([`crate::Reduction::basis`]), and those to
//!   the parts of the machine: the rotor (shaft nodes and the bodies bearings carry or that
//!   spin), the structure (every other body: a casing on its mounts), the controller (the
//!   bearings' loop states). Scale-free: no unit of a state weighs more than another's.
//! - The eigenvalues are those of A_r balanced ([`balance`]): the same eigenvalues, but
//!   computed with a backward error of the balanced matrix's size, which for a rotor's widely
//!   spread units is orders of magnitude below A_r's.
//! - A pair of eigenvalues of a free motion (a rotor's spin angle with no torque about its
//!   axis) is defective, and round-off of size ε splits its zero by about √(ε ‖A_r‖): modes
//!   below 10 times that are marked `free`. A real pair that is defective or nearly (identical
//!   loops' filters, coupled) splits alike into a complex pair with a frequency of round-off:
//!   [`lowest_modes`] takes a mode to oscillate only when its ω is above that bound.

use faer::Mat;
use mbd_runtime::Model;
use mbd_runtime::contract::description::{Attachment, BodyKind, Description, UnknownOf};

use crate::eigen;
pub use crate::eigen::balance;
use crate::operating::OperatingPoint;
use crate::reduce::Reduction;
use crate::{Complex, Error};

/// A mode's whirl.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Whirl {
    /// Turning as the rotor spins.
    Forward,
    /// Turning against the spin.
    Backward,
    /// Orbits near straight lines (|circularity| < 0.2).
    Mixed,
    /// No lateral motion of a rotor (a real mode, an axial or a controller mode).
    None,
}

impl Whirl {
    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Whirl::Forward => "forward",
            Whirl::Backward => "backward",
            Whirl::Mixed => "mixed",
            Whirl::None => "-",
        }
    }
}

/// A part of the machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Shaft nodes and the bodies bearings carry or that spin.
    Rotor,
    /// Every other body.
    Structure,
    /// The bearings' loop states and control signals.
    Controller,
}

impl Part {
    /// The parts, in the order of [`Mode::shares`].
    pub const ALL: [Part; 3] = [Part::Rotor, Part::Structure, Part::Controller];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Part::Rotor => "rotor",
            Part::Structure => "structure",
            Part::Controller => "controller",
        }
    }
}

/// A mode (module docs).
#[derive(Clone, Debug)]
pub struct Mode {
    /// λ = σ + iω, 1/s (of a pair, the one with ω ≥ 0).
    pub eigenvalue: Complex,
    /// ω = Im λ, the damped frequency, rad/s.
    pub frequency: f64,
    /// |λ|, the natural frequency, rad/s.
    pub natural: f64,
    /// ζ = −σ/|λ|.
    pub damping_ratio: f64,
    /// δ = −2πσ/ω (infinite for a real mode that decays, −∞ for one that grows).
    pub log_decrement: f64,
    /// The whirl of the rotor's orbits.
    pub whirl: Whirl,
    /// −2 Σ Im(ū₁u₂) / Σ(|u₁|² + |u₂|²) over the rotor's points, relative to the spin's sense.
    pub circularity: f64,
    /// Participation of the rotor, the structure and the controller ([`Part::ALL`]), summing
    /// to one.
    pub shares: [f64; 3],
    /// The body or bearing that takes part most.
    pub dominant: String,
    /// A free motion (module docs).
    pub free: bool,
    /// The DAE's unknowns in the mode, x = P v, scaled so that the largest translation of a
    /// body is 1 and real (or the largest unknown, in a mode without translation).
    pub shape: Vec<Complex>,
}

impl Mode {
    /// The frequency in Hz.
    pub fn hz(&self) -> f64 {
        self.frequency / std::f64::consts::TAU
    }

    /// Whether it grows: σ > 0.
    pub fn unstable(&self) -> bool {
        self.eigenvalue.re > 0.0
    }

    /// The part that takes part most.
    pub fn part(&self) -> Part {
        let mut best = 0;
        for i in 1..3 {
            if self.shares[i] > self.shares[best] {
                best = i;
            }
        }
        Part::ALL[best]
    }
}

/// The modes of the reduced model at `op`, by natural frequency |λ| (as ROSS's `wn`), then
/// by damped frequency (module docs).
pub fn modes<M: Model>(op: &OperatingPoint<M>, reduction: &Reduction) -> Result<Vec<Mode>, Error> {
    analyse(op, reduction, Select::All).map(|a| a.modes)
}

/// The `count` modes of lowest natural frequency that oscillate (ω above round-off, module
/// docs) and are not free, as [`modes`] gives them: the lines of a Campbell diagram. Only
/// their eigenvectors are taken further (participation, shapes), so this costs the
/// eigenvalue problem and O(count · n k).
pub fn lowest_modes<M: Model>(
    op: &OperatingPoint<M>,
    reduction: &Reduction,
    count: usize,
) -> Result<Vec<Mode>, Error> {
    analyse(op, reduction, Select::Lowest(count)).map(|a| a.modes)
}

/// Which modes [`analyse`] describes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Select {
    /// Every mode ([`modes`]).
    All,
    /// The lowest that oscillate and are not free ([`lowest_modes`]).
    Lowest(usize),
    /// The one nearest an estimate of its eigenvalue, and no other eigenvalue
    /// ([`crate::eigen::nearest_to`]; none where that does not converge).
    Near(Complex),
}

/// What [`analyse`] finds.
pub(crate) struct Analysed {
    /// The modes selected, by natural frequency, then by damped frequency.
    pub modes: Vec<Mode>,
    /// Every eigenvalue that is not a free motion (of a pair, the one with ω ≥ 0); none for
    /// [`Select::Near`].
    pub eigenvalues: Vec<Complex>,
}

/// The modes `select` asks for, and every eigenvalue (module docs).
pub(crate) fn analyse<M: Model>(
    op: &OperatingPoint<M>,
    reduction: &Reduction,
    select: Select,
) -> Result<Analysed, Error> {
    let k = reduction.states();
    if k == 0 {
        return Ok(Analysed {
            modes: Vec::new(),
            eigenvalues: Vec::new(),
        });
    }
    let d = op
        .model
        .description()
        .ok_or_else(|| Error::new("the model has no description to read its modes by"))?;
    // The eigenvalues of the balanced D⁻¹ A_r D and the chosen ones' vectors (right u = D u',
    // module docs): every vector for every mode, by inverse iteration for a few.
    let (balanced, scale) = balance(&reduction.a);
    let largest = reduction
        .a
        .col_iter()
        .flat_map(|c| c.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let free_below = 10.0 * (f64::EPSILON * largest).sqrt();
    // One of each pair (ω ≥ 0), by |λ|, then ω; a stable sort keeps the solver's order of
    // equals.
    let by_size = |lambda: &[Complex]| {
        let mut order: Vec<usize> = (0..k).filter(|&m| lambda[m].im >= 0.0).collect();
        order.sort_by(|&a, &b| {
            (lambda[a].norm())
                .total_cmp(&lambda[b].norm())
                .then(lambda[a].im.total_cmp(&lambda[b].im))
        });
        order
    };
    let pick = |lambda: &[Complex]| -> Vec<usize> {
        let order = by_size(lambda);
        match select {
            Select::Lowest(count) => order
                .into_iter()
                .filter(|&m| oscillates(lambda[m], free_below))
                .take(count)
                .collect(),
            _ => order,
        }
    };
    let (lambda, selected, vectors, eigenvalues) = match select {
        Select::Near(estimate) => match eigen::nearest_to(balanced.as_ref(), estimate) {
            Some((lambda, vectors)) => (vec![lambda], vec![0], vectors, Vec::new()),
            None => {
                return Ok(Analysed {
                    modes: Vec::new(),
                    eigenvalues: Vec::new(),
                });
            }
        },
        _ => {
            let few = matches!(select, Select::Lowest(_));
            let (lambda, selected, vectors) = eigen::eigenpairs(balanced.as_ref(), few, pick)?;
            let eigenvalues: Vec<Complex> = by_size(&lambda)
                .iter()
                .map(|&m| lambda[m])
                .filter(|l| l.norm() >= free_below)
                .collect();
            (lambda, selected, vectors, eigenvalues)
        }
    };
    let chosen = selected.len();
    let (u, left) = (&vectors.right, &vectors.left);
    // The chosen modes' unknowns x = P v, real and imaginary parts by two real products.
    let (shapes_re, shapes_im) = {
        let re = Mat::<f64>::from_fn(k, chosen, |j, t| scale[j] * u[(j, t)].re);
        let im = Mat::<f64>::from_fn(k, chosen, |j, t| scale[j] * u[(j, t)].im);
        (&reduction.p * &re, &reduction.p * &im)
    };
    let parts = unknown_parts(d, &op.spins);
    let (owners, owner_names) = unknown_owners(d);
    let rotor = rotor_points(d, &op.spins, &op.y);
    let n = op.n();
    let mut modes = Vec::with_capacity(chosen);
    for (t, &m) in selected.iter().enumerate() {
        let lambda = lambda[m];
        // Participation by state, then by unknown through the basis.
        let mut by_unknown = vec![0.0; n];
        for j in 0..k {
            let p = (u[(j, t)] * left[(j, t)]).norm();
            for (i, share) in reduction.basis(j) {
                by_unknown[i] += p * share;
            }
        }
        let total: f64 = by_unknown.iter().sum();
        let mut shares = [0.0; 3];
        let mut by_owner = vec![0.0; owner_names.len()];
        for i in 0..n {
            if let Some(part) = parts[i] {
                shares[part as usize] += by_unknown[i] / total.max(f64::MIN_POSITIVE);
            }
            if let Some(owner) = owners[i] {
                by_owner[owner] += by_unknown[i];
            }
        }
        let dominant = by_owner
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or_else(String::new, |(o, _)| owner_names[o].clone());
        let mut shape: Vec<Complex> = (0..n)
            .map(|i| Complex::new(shapes_re[(i, t)], shapes_im[(i, t)]))
            .collect();
        normalise(d, &op.y, &mut shape);
        let (sigma, omega) = (lambda.re, lambda.im);
        let circularity = if omega > 0.0 {
            rotor.circularity(&shape)
        } else {
            0.0
        };
        let whirl = if omega <= 0.0 || rotor.lateral(&shape) < 1e-6 || shares[0] < 0.05 {
            Whirl::None
        } else if circularity >= 0.2 {
            Whirl::Forward
        } else if circularity <= -0.2 {
            Whirl::Backward
        } else {
            Whirl::Mixed
        };
        let norm = lambda.norm();
        modes.push(Mode {
            eigenvalue: lambda,
            frequency: omega,
            natural: norm,
            damping_ratio: if norm > 0.0 { -sigma / norm } else { 0.0 },
            log_decrement: if omega > 0.0 {
                -std::f64::consts::TAU * sigma / omega
            } else if sigma < 0.0 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            },
            whirl,
            circularity,
            shares,
            dominant,
            free: norm < free_below,
            shape,
        });
    }
    Ok(Analysed { modes, eigenvalues })
}

/// Whether an eigenvalue (of a pair, the one with ω ≥ 0) is a mode that oscillates: ω above
/// the round-off bound `free_below` (module docs), and so |λ| too (not a free motion).
pub(crate) fn oscillates(lambda: Complex, free_below: f64) -> bool {
    lambda.im >= free_below
}

/// The part each unknown belongs to (none for multipliers).
fn unknown_parts(d: &Description, spins: &[[f64; 3]]) -> Vec<Option<Part>> {
    let carried: Vec<bool> = (0..d.bodies.len())
        .map(|b| {
            let body = &d.bodies[b];
            matches!(body.kind, BodyKind::ShaftNode { .. })
                || spins.get(b).is_some_and(|w| w.iter().any(|w| *w != 0.0))
                || d.bearings.iter().any(|br| {
                    br.rotor.on
                        == Attachment::Body(mbd_runtime::contract::description::BodyId(b as u32))
                })
        })
        .collect();
    d.unknowns
        .iter()
        .map(|u| match u.of {
            UnknownOf::Body { body, .. } => Some(if carried[body.index()] {
                Part::Rotor
            } else {
                Part::Structure
            }),
            UnknownOf::BearingState { .. }
            | UnknownOf::BearingControl { .. }
            | UnknownOf::BearingHold { .. }
            | UnknownOf::BearingCoil { .. } => Some(Part::Controller),
            UnknownOf::RaceSpeed { .. } => Some(Part::Structure),
            UnknownOf::Multiplier { .. } => None,
        })
        .collect()
}

/// The body or bearing each unknown belongs to (a shaft's nodes by the shaft), as an index
/// into the owners' names, in the order of their first unknown.
fn unknown_owners(d: &Description) -> (Vec<Option<usize>>, Vec<String>) {
    let mut names: Vec<String> = Vec::new();
    let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    let owners = d
        .unknowns
        .iter()
        .map(|u| {
            let name = match u.of {
                UnknownOf::Body { body, .. } => match d.bodies[body.index()].kind {
                    BodyKind::ShaftNode { shaft, .. } => &d.shafts[shaft.index()].name,
                    BodyKind::Rigid => &d.bodies[body.index()].name,
                },
                UnknownOf::BearingState { bearing, .. }
                | UnknownOf::BearingControl { bearing }
                | UnknownOf::BearingHold { bearing }
                | UnknownOf::BearingCoil { bearing, .. } => &d.bearings[bearing.index()].name,
                UnknownOf::RaceSpeed { touchdown } => &d.touchdowns[touchdown.index()].name,
                UnknownOf::Multiplier { .. } => return None,
            };
            Some(*index.entry(&**name).or_insert_with(|| {
                names.push(name.to_string());
                names.len() - 1
            }))
        })
        .collect();
    (owners, names)
}

/// Scales a mode's unknowns so that its largest body motion is 1 and real: a translation, or
/// a rotation as the motion of a point 1 m from the axis (a conical mode's centre stays at
/// rest); in a mode where no body moves, its largest unknown.
fn normalise(d: &Description, y: &[f64], shape: &mut [Complex]) {
    let mut best: Option<(f64, Complex)> = None;
    let mut consider = |size: f64, value: Complex| {
        if size > best.map_or(0.0, |b| b.0) {
            best = Some((size, value));
        }
    };
    for body in d.bodies.iter() {
        for i in body.unknowns.position() {
            consider(shape[i].norm(), shape[i]);
        }
        let l = body.unknowns.orientation();
        if let Some(lambda) = y.get(l.clone()).and_then(|s| <[f64; 4]>::try_from(s).ok()) {
            let dl: Vec<Complex> = l.map(|i| shape[i]).collect();
            let c = [lambda[0], -lambda[1], -lambda[2], -lambda[3]];
            for theta in quat_vec_product(&dl, c) {
                consider(2.0 * theta.norm(), theta * 2.0);
            }
        }
    }
    let scale = best.map(|b| b.1).or_else(|| {
        shape
            .iter()
            .copied()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
    });
    if let Some(scale) = scale.filter(|s| s.norm() > 0.0) {
        let inv = scale.inv();
        for x in shape.iter_mut() {
            *x *= inv;
        }
    }
}

/// The rotor's points whose orbits say how a mode whirls: each shaft node's translation across
/// its shaft's axis, and for a spinning rigid body the points one metre either side of its
/// centre along its spin axis (so that a conical whirl, which leaves the centre at rest, is
/// seen).
struct RotorPoints {
    /// (position unknowns, orientation unknowns and the point's offset along the axis, e₁, e₂,
    /// the sense of the spin: +1 or −1).
    points: Vec<Point>,
}

struct Point {
    position: std::ops::Range<usize>,
    tilt: Option<(std::ops::Range<usize>, [f64; 4], f64)>,
    e1: [f64; 3],
    e2: [f64; 3],
    axis: [f64; 3],
    sense: f64,
}

fn rotor_points(d: &Description, spins: &[[f64; 3]], y: &[f64]) -> RotorPoints {
    let mut points = Vec::new();
    for shaft in d.shafts.iter() {
        let (e1, e2) = across(shaft.axis);
        let sense = if shaft.spin.rate < 0.0 { -1.0 } else { 1.0 };
        for node in shaft.nodes.iter() {
            points.push(Point {
                position: d.bodies[node.body.index()].unknowns.position(),
                tilt: None,
                e1,
                e2,
                axis: shaft.axis,
                sense,
            });
        }
    }
    for (body, w) in d.bodies.iter().zip(spins) {
        if matches!(body.kind, BodyKind::ShaftNode { .. }) {
            continue;
        }
        let w = *w;
        let rate = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        if rate == 0.0 {
            continue;
        }
        let l = body.unknowns.orientation();
        let Some(lambda) = y.get(l.clone()).and_then(|s| <[f64; 4]>::try_from(s).ok()) else {
            continue;
        };
        let axis = rotate(lambda, w.map(|x| x / rate));
        let (e1, e2) = across(axis);
        for offset in [-1.0, 1.0] {
            points.push(Point {
                position: body.unknowns.position(),
                tilt: Some((l.clone(), lambda, offset)),
                e1,
                e2,
                axis,
                sense: 1.0,
            });
        }
    }
    RotorPoints { points }
}

impl RotorPoints {
    /// Each point's complex displacement in the mode (global frame).
    fn displacement(&self, p: &Point, shape: &[Complex]) -> [Complex; 3] {
        let mut u = [Complex::new(0.0, 0.0); 3];
        for (k, i) in p.position.clone().enumerate() {
            u[k] = shape[i];
        }
        if let Some((l, lambda, offset)) = &p.tilt {
            // δθ = 2 vec(δλ ⊗ λ*) (a small rotation in the global frame), and the point's
            // displacement δθ × (offset a).
            let dl: Vec<Complex> = l.clone().map(|i| shape[i]).collect();
            let c = [lambda[0], -lambda[1], -lambda[2], -lambda[3]];
            let theta = quat_vec_product(&dl, c).map(|x| x * 2.0);
            let arm = p.axis.map(|x| x * offset);
            let cross = [
                theta[1] * arm[2] - theta[2] * arm[1],
                theta[2] * arm[0] - theta[0] * arm[2],
                theta[0] * arm[1] - theta[1] * arm[0],
            ];
            for k in 0..3 {
                u[k] += cross[k];
            }
        }
        u
    }

    /// The orbits' circularity relative to the spin (module docs).
    fn circularity(&self, shape: &[Complex]) -> f64 {
        let (mut turn, mut size) = (0.0, 0.0);
        for p in &self.points {
            let u = self.displacement(p, shape);
            let u1 = u[0] * p.e1[0] + u[1] * p.e1[1] + u[2] * p.e1[2];
            let u2 = u[0] * p.e2[0] + u[1] * p.e2[1] + u[2] * p.e2[2];
            turn += -2.0 * (u1.conj() * u2).im * p.sense;
            size += u1.norm_sqr() + u2.norm_sqr();
        }
        if size > 0.0 { turn / size } else { 0.0 }
    }

    /// The rotor's lateral motion in the mode, against the largest translation (1).
    fn lateral(&self, shape: &[Complex]) -> f64 {
        let mut largest: f64 = 0.0;
        for p in &self.points {
            let u = self.displacement(p, shape);
            let u1 = u[0] * p.e1[0] + u[1] * p.e1[1] + u[2] * p.e1[2];
            let u2 = u[0] * p.e2[0] + u[1] * p.e2[1] + u[2] * p.e2[2];
            largest = largest.max(u1.norm()).max(u2.norm());
        }
        largest
    }
}

/// The vector part of dl ⊗ c for a complex quaternion dl and a real one c.
fn quat_vec_product(p: &[Complex], q: [f64; 4]) -> [Complex; 3] {
    [
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// A unit vector rotated by the unit quaternion λ.
fn rotate(l: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let (w, x, y, z) = (l[0], l[1], l[2], l[3]);
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// Two unit vectors e₁, e₂ across the unit axis a with e₁ × e₂ = a: e₁ from the global axis
/// least aligned with a (y for a shaft along x, so that e₁, e₂ = y, z).
pub fn across(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let candidates = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let pick = candidates
        .iter()
        .min_by(|p, q| {
            let dp = (p[0] * a[0] + p[1] * a[1] + p[2] * a[2]).abs();
            let dq = (q[0] * a[0] + q[1] * a[1] + q[2] * a[2]).abs();
            dp.total_cmp(&dq)
        })
        .copied()
        .unwrap_or([0.0, 1.0, 0.0]);
    let dot = pick[0] * a[0] + pick[1] * a[1] + pick[2] * a[2];
    let e1 = [0, 1, 2].map(|i| pick[i] - dot * a[i]);
    let norm = (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt();
    let e1 = e1.map(|x| x / norm);
    let e2 = [
        a[1] * e1[2] - a[2] * e1[1],
        a[2] * e1[0] - a[0] * e1[2],
        a[0] * e1[1] - a[1] * e1[0],
    ];
    (e1, e2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A critically damped motion's defective double real eigenvalue, split by round-off into a
    /// complex pair of a frequency of round-off (the shafts of the Campbell bench, their
    /// bearings' identical loops coupled, gave −17.9 /s ± 3.5e-9i at rest), is no line; a
    /// lightly damped mode is, and so is one that is nearly critically damped (ζ = 0.995).
    #[test]
    fn a_pair_split_by_round_off_does_not_oscillate() {
        // ‖A_r‖'s largest entry 1e12 (a stiff beam on a light node): the bound is 0.1 /s.
        let free_below = 10.0 * (f64::EPSILON * 1e12).sqrt();
        assert!(!oscillates(Complex::new(-17.9, 3.5e-9), free_below));
        assert!(!oscillates(Complex::new(-147.0, 2.2e-4), free_below));
        assert!(
            !oscillates(Complex::new(0.0, 1e-3), free_below),
            "a free motion"
        );
        assert!(oscillates(Complex::new(-25.3, 381.7), free_below));
        let (zeta, wn) = (0.995f64, 100.0);
        let nearly = Complex::new(-zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
        assert!(oscillates(nearly, free_below));
    }
}
