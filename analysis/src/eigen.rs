//! Dense eigenproblems of the reduced state matrix A_r: its balancing, and its eigenvalues
//! with every right eigenvector ([`all`]) or with the right and left eigenvectors of a few
//! ([`Spectrum`]).
//!
//! A Campbell diagram needs every eigenvalue at each speed (a mode outside its lines may
//! grow) but the vectors of its lines only. [`Spectrum`] takes the eigenvalues from the QR
//! iteration without Schur vectors (at the pump's 238 states, 14 ms against 33 ms with them)
//! and the chosen modes' vectors by inverse iteration on the Hessenberg form H = Qᵀ A Q, whose
//! shifted LU costs O(n²):
//!
//! - Eigenvalues within [`CLUSTER`] · ‖H‖_F of each other (an isotropic rotor's two planes
//!   at rest) are one cluster of m: the block X (n × m) is iterated as X ← (H − σI)⁻¹ X and
//!   orthonormalised, σ the cluster's mean; the vectors are the Ritz vectors of its
//!   Rayleigh quotient XᴴHX (m × m). A block reaches the cluster's invariant subspace, where a
//!   single vector would find one direction of a double eigenvalue's plane twice.
//! - The left vectors (wᵀ A = λ wᵀ) iterate likewise with (H − σI)⁻ᵀ, the same LU; within a
//!   cluster they are made biorthogonal to the right ones, W ← Z (Zᵀ U)⁻ᵀ, so that wᵀu = 1 as
//!   the rows of U⁻¹ give them.
//! - Each vector is accepted when its residual ‖Hu − λu‖ (‖Hᵀw − λw‖) is below
//!   [`RESIDUAL`] · n ε ‖H‖_F ‖u‖: an exact eigenvector of a matrix that far from H, the
//!   backward error of the Schur vectors' own. A vector that is not, or a cluster too large,
//!   gives `None`, and the caller takes [`all`].
//!
//! The vectors are those of A = Q H Qᵀ through Q: u = Q x, w = Q z.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd;
use faer::{Mat, MatRef};

use mbd_runtime::linearise::unblocked_eigen;

use crate::{Complex, Error};

/// The balancing of a matrix before its eigenvalues (Parlett and Reinsch; LAPACK's `dgebal`
/// without permutations): D⁻¹ A D with D diagonal in powers of two, chosen so that each row
/// and column of the off-diagonal part have about equal 1-norms. Exact (a power of two scales
/// without rounding), and it leaves the eigenvalues alone, but the solver's backward error
/// ε‖D⁻¹AD‖ is then far smaller than ε‖A‖ when the states' units spread widely, as a rotor's
/// do (stiff beams on light nodes: ‖A_r‖ ~ 1e12 for the pump): a perturbation of one ulp of
/// A_r moves the pump's lowest eigenvalues by 1e-6 of their size, of the balanced matrix by
/// 1e-8. Returns D⁻¹AD and D's diagonal.
pub fn balance(a: &Mat<f64>) -> (Mat<f64>, Vec<f64>) {
    let k = a.nrows();
    let mut m = a.clone();
    let mut d = vec![1.0; k];
    // LAPACK's bounds on a scale, far inside the range of f64.
    const LIMIT: f64 = 1e100;
    let mut converged = false;
    while !converged {
        converged = true;
        for i in 0..k {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..k).filter(|&j| j != i) {
                c += m[(j, i)].abs();
                r += m[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 || !(c + r).is_finite() {
                continue;
            }
            let total = c + r;
            let (mut f, mut c2, mut r2) = (1.0, c, r);
            while c2 < r2 / 2.0 && d[i] * f < LIMIT {
                c2 *= 2.0;
                r2 /= 2.0;
                f *= 2.0;
            }
            while c2 >= 2.0 * r2 && d[i] * f > 1.0 / LIMIT {
                c2 /= 2.0;
                r2 *= 2.0;
                f /= 2.0;
            }
            if c2 + r2 < 0.95 * total {
                converged = false;
                d[i] *= f;
                for j in 0..k {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
    }
    (m, d)
}

/// The eigenvalues of `a` and its right eigenvectors (column j for eigenvalue j; a complex
/// pair's as conjugate columns), by the double-shift QR iteration on the whole Hessenberg form
/// (faer's unblocked `lahqr`, with its exceptional shifts and iteration limit).
///
/// Not faer's multishift QR (its default above 75 states): faer 0.24.4's looped without end on
/// the Friswell rotor (`tests/rotors/friswell_5_9_1.mbd`) at rest with 12 elements (156 states)
/// and at 4000 rpm with 36 (444 states), swapping blocks over and over in the bubble sort of
/// its aggressive early deflation (seen in a debugger). That sort's window need not shrink when
/// its last swap ends at the window's edge, and a rotor's state matrix has double eigenvalues
/// (an isotropic rotor's two planes) and a defective zero (its free motions), whose computed
/// values each swap perturbs by round-off. The unblocked iteration costs more for large
/// models: 2.3 s against 0.6 s at 300 states, 18 s against 2.6 s at 588 (a debug build of the
/// tests, faer at opt-level 2).
pub(crate) fn all(a: MatRef<'_, f64>) -> Result<(Mat<Complex>, Vec<Complex>), Error> {
    let n = a.nrows();
    let mut vectors = faer::Mat::<f64>::zeros(n, n);
    let lambda = unblocked_eigen(a, Some(vectors.as_mut()))
        .map_err(|e| Error::new(format!("the eigenvalues did not converge: {e:?}")))?;
    // A real eigenvalue's vector is a real column; a pair a ± ib has the columns x ± iy from
    // the real columns x, y.
    let mut u = faer::Mat::<Complex>::zeros(n, n);
    let mut s = vec![Complex::new(0.0, 0.0); n];
    let mut j = 0;
    while j < n {
        let (re, im) = (lambda[j].re, lambda[j].im);
        if im == 0.0 || j + 1 == n {
            s[j] = Complex::new(re, 0.0);
            for i in 0..n {
                u[(i, j)] = Complex::new(vectors[(i, j)], 0.0);
            }
            j += 1;
        } else {
            s[j] = Complex::new(re, im);
            s[j + 1] = Complex::new(re, -im);
            for i in 0..n {
                let (x, y) = (vectors[(i, j)], vectors[(i, j + 1)]);
                u[(i, j)] = Complex::new(x, y);
                u[(i, j + 1)] = Complex::new(x, -y);
            }
            j += 2;
        }
    }
    Ok((u, s))
}

/// The distance, relative to ‖H‖_F, within which eigenvalues are one cluster (module docs).
/// A shift at one eigenvalue (to round-off, ~ε‖H‖) reduces another d away by ε‖H‖/d per
/// iteration: at least 1e-8 outside a cluster. The rounding of a double eigenvalue splits it
/// by ε‖H‖ times its condition, far inside.
const CLUSTER: f64 = 1e-8;

/// The residual a vector must reach, in units of n ε ‖H‖_F (module docs).
const RESIDUAL: f64 = 16.0;

/// The most iterations of a block before its vectors are given up.
const ITERATIONS: usize = 8;

/// The largest cluster iterated as a block.
const LARGEST_CLUSTER: usize = 8;

/// Every eigenvalue of a matrix and its Hessenberg form, for the vectors of a few (module
/// docs).
pub(crate) struct Spectrum {
    /// The eigenvalues, in the solver's order; a complex pair's as conjugates.
    pub eigenvalues: Vec<Complex>,
    /// H, zero below its subdiagonal.
    h: Mat<f64>,
    /// The Householder vectors of Q below the subdiagonal (faer's in-place storage).
    reflectors: Mat<f64>,
    /// Their block factors.
    factors: Mat<f64>,
    /// ‖H‖_F.
    norm: f64,
}

/// The right and left vectors of chosen eigenvalues: column t for the t-th, wᵀu = 1.
pub(crate) struct Vectors {
    pub right: Mat<Complex>,
    pub left: Mat<Complex>,
}

impl Spectrum {
    /// The eigenvalues of `a` (the QR iteration without Schur vectors) and its Hessenberg
    /// form.
    pub fn of(a: MatRef<'_, f64>) -> Result<Spectrum, Error> {
        let eigenvalues = unblocked_eigen(a, None)
            .map_err(|e| Error::new(format!("the eigenvalues did not converge: {e:?}")))?;
        let mut spectrum = Spectrum::hessenberg(a);
        spectrum.eigenvalues = eigenvalues;
        Ok(spectrum)
    }

    /// The Hessenberg form of `a` alone, without its eigenvalues ([`nearest_to`]).
    fn hessenberg(a: MatRef<'_, f64>) -> Spectrum {
        let n = a.nrows();
        let par = faer::Par::Seq;
        let block = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(
            n.saturating_sub(1),
            n.saturating_sub(1),
        )
        .max(1);
        let mut reflectors = a.to_owned();
        let mut factors = Mat::<f64>::zeros(block, n.saturating_sub(1));
        if n > 1 {
            let hessenberg: faer::Spec<evd::hessenberg::HessenbergParams, f64> = Default::default();
            let scratch =
                evd::hessenberg::hessenberg_in_place_scratch::<f64>(n, block, par, hessenberg);
            evd::hessenberg::hessenberg_in_place(
                reflectors.as_mut(),
                factors.as_mut(),
                par,
                MemStack::new(&mut MemBuffer::new(scratch)),
                hessenberg,
            );
        }
        let h = Mat::<f64>::from_fn(
            n,
            n,
            |i, j| {
                if i <= j + 1 { reflectors[(i, j)] } else { 0.0 }
            },
        );
        let norm = h.norm_l2();
        Spectrum {
            eigenvalues: Vec::new(),
            h,
            reflectors,
            factors,
            norm,
        }
    }

    /// The right and left vectors of the eigenvalues `chosen` (indices into
    /// [`Spectrum::eigenvalues`]) by inverse iteration (module docs); `None` where it does
    /// not reach them.
    pub fn vectors(&self, chosen: &[usize]) -> Option<Vectors> {
        let n = self.h.nrows();
        let t = chosen.len();
        let (mut right, mut left) = (Mat::<Complex>::zeros(n, t), Mat::<Complex>::zeros(n, t));
        let mut done = vec![false; t];
        // One LU's storage for every shift.
        let mut lu: Option<ShiftedLu> = None;
        let near = CLUSTER * self.norm;
        let tolerance = RESIDUAL * n as f64 * f64::EPSILON * self.norm;
        for first in 0..t {
            if done[first] {
                continue;
            }
            let centre = self.eigenvalues[chosen[first]];
            // The cluster: every eigenvalue near this one, chosen or not.
            let cluster: Vec<usize> = (0..n)
                .filter(|&j| (self.eigenvalues[j] - centre).norm() <= near)
                .collect();
            if cluster.len() > LARGEST_CLUSTER {
                return None;
            }
            let mean = cluster
                .iter()
                .fold(Complex::new(0.0, 0.0), |s, &j| s + self.eigenvalues[j])
                / cluster.len() as f64;
            match lu.as_mut() {
                Some(lu) => lu.factor(self.h.as_ref(), mean, self.norm),
                None => lu = Some(ShiftedLu::new(self.h.as_ref(), mean, self.norm)),
            }
            let lu = lu.as_ref()?;
            let (u, z) = self.block(lu, &cluster, tolerance)?;
            for (c, &j) in cluster.iter().enumerate() {
                for (s, _) in chosen.iter().enumerate().filter(|&(_, &m)| m == j) {
                    for i in 0..n {
                        right[(i, s)] = u[(i, c)];
                        left[(i, s)] = z[(i, c)];
                    }
                    done[s] = true;
                }
            }
        }
        Some(Vectors {
            right: self.back(right),
            left: self.back(left),
        })
    }

    /// The right and left vectors of H for a cluster's eigenvalues, column c for
    /// `cluster[c]` (module docs).
    fn block(
        &self,
        lu: &ShiftedLu,
        cluster: &[usize],
        tolerance: f64,
    ) -> Option<(Mat<Complex>, Mat<Complex>)> {
        let (n, m) = (self.h.nrows(), cluster.len());
        let h = self.h.as_ref();
        if m == 1 {
            // σ is the eigenvalue: no Ritz step, and the residual from the growth.
            let u = lu.iterate(start_vector(n, 2 * cluster[0]), false, tolerance)?;
            let z = lu.iterate(start_vector(n, 2 * cluster[0] + 1), true, tolerance)?;
            return paired(&u, &z);
        }
        // Right: X ← (H − σI)⁻¹ X until its Ritz vectors' residuals pass.
        let mut x = start(n, m, 2 * cluster[0]);
        let mut right = None;
        for _ in 0..ITERATIONS {
            lu.solve(&mut x, false);
            orthonormalise(&mut x)?;
            let (theta, u) = ritz(h, &x, tolerance)?;
            // Each eigenvalue of the cluster with the nearest Ritz value not yet taken.
            let order = matching(&theta, cluster.iter().map(|&j| self.eigenvalues[j]));
            let u = Mat::<Complex>::from_fn(n, m, |i, c| u[(i, order[c])]);
            if (0..m).all(|c| residual(h, &u, c, self.eigenvalues[cluster[c]], false) <= tolerance)
            {
                right = Some(u);
                break;
            }
        }
        let u = right?;
        // Left: Z ← (H − σI)⁻ᵀ Z, then W = Z (Zᵀ U)⁻ᵀ.
        let mut z = start(n, m, 2 * cluster[0] + 1);
        for _ in 0..ITERATIONS {
            lu.solve(&mut z, true);
            orthonormalise(&mut z)?;
            let zu = z.transpose() * &u;
            let lu_zu = zu.partial_piv_lu();
            // Wᵀ = (ZᵀU)⁻¹ Zᵀ.
            let w = {
                use faer::linalg::solvers::Solve;
                lu_zu.solve(z.transpose().to_owned()).transpose().to_owned()
            };
            if !w
                .col_iter()
                .flat_map(|c| c.iter())
                .all(|v| v.re.is_finite() && v.im.is_finite())
            {
                return None;
            }
            if (0..m).all(|c| residual(h, &w, c, self.eigenvalues[cluster[c]], true) <= tolerance) {
                return Some((u, w));
            }
        }
        None
    }

    /// Q v for each column v (A's vectors from H's).
    fn back(&self, v: Mat<Complex>) -> Mat<Complex> {
        let (n, t) = (v.nrows(), v.ncols());
        if n < 2 || t == 0 {
            return v;
        }
        // Q is real: its product with the real and the imaginary parts side by side.
        let mut parts = Mat::<f64>::from_fn(n, 2 * t, |i, c| {
            if c < t {
                v[(i, c)].re
            } else {
                v[(i, c - t)].im
            }
        });
        let block = self.factors.nrows();
        let scratch = faer::linalg::householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
            n - 1,
            block,
            2 * t,
        );
        faer::linalg::householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
            self.reflectors.as_ref().submatrix(1, 0, n - 1, n - 1),
            self.factors.as_ref(),
            faer::Conj::No,
            parts.as_mut().subrows_mut(1, n - 1),
            faer::Par::Seq,
            MemStack::new(&mut MemBuffer::new(scratch)),
        );
        Mat::<Complex>::from_fn(n, t, |i, c| Complex::new(parts[(i, c)], parts[(i, c + t)]))
    }
}

/// The LU factors of H − σI for an upper Hessenberg H and a complex σ, with partial pivoting
/// (between a row and the one below it: O(n²)), row-major. A pivot that vanishes is replaced
/// by ε‖H‖ (σ is an eigenvalue to round-off, which is the point).
struct ShiftedLu {
    n: usize,
    /// U, row-major (row i from column i).
    u: Vec<Complex>,
    /// Step j's multiplier of row j taken from row j + 1, and whether the rows were swapped
    /// first.
    steps: Vec<(Complex, bool)>,
}

impl ShiftedLu {
    fn new(h: MatRef<'_, f64>, sigma: Complex, norm: f64) -> ShiftedLu {
        let n = h.nrows();
        let mut lu = ShiftedLu {
            n,
            u: vec![Complex::new(0.0, 0.0); n * n],
            steps: Vec::with_capacity(n),
        };
        lu.factor(h, sigma, norm);
        lu
    }

    /// The factors for another shift, in the same storage. Row i of U is nonzero from column
    /// i only, and the eliminations write nothing left of column i − 1, so that the rows'
    /// parts from i − 1 on are all there is to fill.
    fn factor(&mut self, h: MatRef<'_, f64>, sigma: Complex, norm: f64) {
        let n = self.n;
        let u = &mut self.u;
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                u[i * n + j] = Complex::new(h[(i, j)], 0.0);
            }
            u[i * n + i] -= sigma;
        }
        let tiny = f64::EPSILON * norm.max(f64::MIN_POSITIVE);
        let steps = &mut self.steps;
        steps.clear();
        for j in 0..n.saturating_sub(1) {
            let swap = u[(j + 1) * n + j].norm() > u[j * n + j].norm();
            if swap {
                for k in j..n {
                    u.swap(j * n + k, (j + 1) * n + k);
                }
            }
            if u[j * n + j].norm() == 0.0 {
                u[j * n + j] = Complex::new(tiny, 0.0);
            }
            let l = u[(j + 1) * n + j] / u[j * n + j];
            u[(j + 1) * n + j] = Complex::new(0.0, 0.0);
            for k in j + 1..n {
                let p = u[j * n + k];
                u[(j + 1) * n + k] -= l * p;
            }
            steps.push((l, swap));
        }
        if n > 0 && u[(n - 1) * n + n - 1].norm() == 0.0 {
            u[(n - 1) * n + n - 1] = Complex::new(tiny, 0.0);
        }
    }

    /// Each column x of `x` becomes (H − σI)⁻¹ x, or (H − σI)⁻ᵀ x when `transpose`.
    fn solve(&self, x: &mut Mat<Complex>, transpose: bool) {
        let mut b = vec![Complex::new(0.0, 0.0); self.n];
        for c in 0..x.ncols() {
            for (i, v) in b.iter_mut().enumerate() {
                *v = x[(i, c)];
            }
            self.solve_in_place(&mut b, transpose);
            for (i, v) in b.iter().enumerate() {
                x[(i, c)] = *v;
            }
        }
    }

    /// b becomes (H − σI)⁻¹ b, or (H − σI)⁻ᵀ b when `transpose`.
    fn solve_in_place(&self, b: &mut [Complex], transpose: bool) {
        let n = self.n;
        let u = &self.u;
        if !transpose {
            // The eliminations, then U's back substitution by rows.
            for (j, &(l, swap)) in self.steps.iter().enumerate() {
                if swap {
                    b.swap(j, j + 1);
                }
                let p = b[j];
                b[j + 1] -= l * p;
            }
            for i in (0..n).rev() {
                let row = &u[i * n + i + 1..i * n + n];
                let s = row
                    .iter()
                    .zip(&b[i + 1..])
                    .fold(b[i], |s, (a, v)| s - *a * *v);
                b[i] = s / u[i * n + i];
            }
        } else {
            // Uᵀ's forward substitution by U's rows, then the eliminations transposed in
            // reverse order.
            for i in 0..n {
                b[i] /= u[i * n + i];
                let v = b[i];
                for (x, a) in b[i + 1..].iter_mut().zip(&u[i * n + i + 1..i * n + n]) {
                    *x -= *a * v;
                }
            }
            for (j, &(l, swap)) in self.steps.iter().enumerate().rev() {
                let p = b[j + 1];
                b[j] -= l * p;
                if swap {
                    b.swap(j, j + 1);
                }
            }
        }
    }

    /// Inverse iteration from `x` for σ's vector (Hᵀ's when `transpose`), unit, once its
    /// residual is below `tolerance`. With x a unit vector and y = (H − σI)⁻¹ x, the residual
    /// of y/‖y‖ is ‖x‖/‖y‖ = 1/‖y‖, to the solve's rounding (LAPACK's `laein` test).
    fn iterate(
        &self,
        mut x: Vec<Complex>,
        transpose: bool,
        tolerance: f64,
    ) -> Option<Vec<Complex>> {
        unit(&mut x)?;
        for _ in 0..ITERATIONS {
            self.solve_in_place(&mut x, transpose);
            let growth = unit(&mut x)?;
            if 1.0 / growth <= tolerance {
                return Some(x);
            }
        }
        None
    }
}

/// Scales `x` to unit length; its length before, or `None` for a zero or non-finite one.
fn unit(x: &mut [Complex]) -> Option<f64> {
    let norm = x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    if norm.is_finite() && norm > 0.0 {
        x.iter_mut().for_each(|v| *v /= norm);
        Some(norm)
    } else {
        None
    }
}

/// [`start`]'s one vector.
fn start_vector(n: usize, seed: usize) -> Vec<Complex> {
    start(n, 1, seed).col(0).iter().copied().collect()
}

/// A right vector u and a left one z of one eigenvalue as columns, z scaled so that zᵀu = 1;
/// `None` when zᵀu vanishes (or is not finite).
fn paired(u: &[Complex], z: &[Complex]) -> Option<(Mat<Complex>, Mat<Complex>)> {
    let s = z
        .iter()
        .zip(u)
        .fold(Complex::new(0.0, 0.0), |s, (a, b)| s + a * b);
    if !(s.norm().is_finite() && s.norm() != 0.0) {
        return None;
    }
    Some((
        Mat::from_fn(u.len(), 1, |i, _| u[i]),
        Mat::from_fn(z.len(), 1, |i, _| z[i] / s),
    ))
}

/// `m` start vectors in general position (the columns of a fixed pseudo-random sequence from
/// `seed`), entries in [−1, 1].
fn start(n: usize, m: usize, seed: usize) -> Mat<Complex> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15 ^ seed as u64;
    let mut next = move || {
        // xorshift64*.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let r = state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (r >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut x = Mat::<Complex>::zeros(n, m);
    for c in 0..m {
        for i in 0..n {
            x[(i, c)] = Complex::new(next(), 0.0);
        }
    }
    x
}

/// Orthonormalises the columns in place (Gram–Schmidt, twice); `None` if one depends on the
/// others (the block lost rank).
fn orthonormalise(x: &mut Mat<Complex>) -> Option<()> {
    let (n, m) = (x.nrows(), x.ncols());
    for c in 0..m {
        let before = (0..n).map(|i| x[(i, c)].norm_sqr()).sum::<f64>().sqrt();
        if !(before.is_finite() && before > 0.0) {
            return None;
        }
        for _ in 0..2 {
            for p in 0..c {
                let dot = (0..n).fold(Complex::new(0.0, 0.0), |s, i| {
                    s + x[(i, p)].conj() * x[(i, c)]
                });
                for i in 0..n {
                    let v = x[(i, p)];
                    x[(i, c)] -= dot * v;
                }
            }
        }
        let after = (0..n).map(|i| x[(i, c)].norm_sqr()).sum::<f64>().sqrt();
        if after <= 1e-8 * before {
            return None;
        }
        for i in 0..n {
            x[(i, c)] /= after;
        }
    }
    Some(())
}

/// The Ritz values and vectors of H on the orthonormal columns of X: the eigenpairs (θ, y) of
/// S = XᴴHX, vectors X y. When S is θ̄I to `tolerance` (a double eigenvalue's plane, where
/// every vector is an eigenvector and S's own would be round-off's), X's columns.
fn ritz(
    h: MatRef<'_, f64>,
    x: &Mat<Complex>,
    tolerance: f64,
) -> Option<(Vec<Complex>, Mat<Complex>)> {
    let hx = times(h, x);
    let m = x.ncols();
    let small = x.adjoint() * &hx;
    let mean = (0..m).fold(Complex::new(0.0, 0.0), |s, c| s + small[(c, c)]) / m as f64;
    let off = Mat::<Complex>::from_fn(m, m, |r, c| {
        small[(r, c)] - if r == c { mean } else { Complex::new(0.0, 0.0) }
    });
    if off.norm_l2() <= tolerance {
        return Some(((0..m).map(|c| small[(c, c)]).collect(), x.clone()));
    }
    let eigen = small.eigen().ok()?;
    let theta: Vec<Complex> = (0..m).map(|c| eigen.S()[c]).collect();
    Some((theta, x * eigen.U()))
}

/// H X for a real H and complex X.
fn times(h: MatRef<'_, f64>, x: &Mat<Complex>) -> Mat<Complex> {
    let (n, m) = (x.nrows(), x.ncols());
    let re = Mat::<f64>::from_fn(n, m, |i, c| x[(i, c)].re);
    let im = Mat::<f64>::from_fn(n, m, |i, c| x[(i, c)].im);
    let (hre, him) = (h * &re, h * &im);
    Mat::<Complex>::from_fn(n, m, |i, c| Complex::new(hre[(i, c)], him[(i, c)]))
}

/// For each target in turn, the index of the nearest value not yet taken.
fn matching(values: &[Complex], targets: impl Iterator<Item = Complex>) -> Vec<usize> {
    let mut taken = vec![false; values.len()];
    targets
        .map(|t| {
            let best = (0..values.len())
                .filter(|&k| !taken[k])
                .min_by(|&a, &b| (values[a] - t).norm().total_cmp(&(values[b] - t).norm()))
                .unwrap_or(0);
            taken[best] = true;
            best
        })
        .collect()
}

/// ‖H v − λ v‖ / ‖v‖ for column c of `v` (Hᵀ when `transpose`).
fn residual(
    h: MatRef<'_, f64>,
    v: &Mat<Complex>,
    c: usize,
    lambda: Complex,
    transpose: bool,
) -> f64 {
    let n = v.nrows();
    let col = Mat::<Complex>::from_fn(n, 1, |i, _| v[(i, c)]);
    let hv = if transpose {
        times(h.transpose(), &col)
    } else {
        times(h, &col)
    };
    let r: f64 = (0..n)
        .map(|i| (hv[(i, 0)] - lambda * col[(i, 0)]).norm_sqr())
        .sum();
    let norm: f64 = (0..n).map(|i| col[(i, 0)].norm_sqr()).sum();
    if norm > 0.0 {
        (r / norm).sqrt()
    } else {
        f64::INFINITY
    }
}

/// The eigenvalue of `a` nearest `estimate` (of a pair, the one with ω ≥ 0) and its right and
/// left vectors (wᵀu = 1), by Rayleigh-quotient iteration on the Hessenberg form: x ←
/// (H − μI)⁻¹ x, μ ← xᴴHx, until ‖Hx − μx‖ passes the residual test of [`Spectrum`]. No other
/// eigenvalue is computed (a Campbell sweep's refinement of one line's crossing, the QR
/// iteration's cost saved); `None` where it does not converge. It finds the eigenvalue the
/// iteration is drawn to, which from a poor estimate may not be the nearest: the caller checks
/// the mode it gets.
pub(crate) fn nearest_to(a: MatRef<'_, f64>, estimate: Complex) -> Option<(Complex, Vectors)> {
    let spectrum = Spectrum::hessenberg(a);
    let n = a.nrows();
    if n == 0 {
        return None;
    }
    let h = spectrum.h.as_ref();
    let tolerance = RESIDUAL * n as f64 * f64::EPSILON * spectrum.norm;
    let mut mu = estimate;
    let mut lu = ShiftedLu::new(h, mu, spectrum.norm);
    let mut x = start_vector(n, 0);
    let mut found = None;
    for _ in 0..2 * ITERATIONS {
        lu.solve_in_place(&mut x, false);
        unit(&mut x)?;
        let column = Mat::<Complex>::from_fn(n, 1, |i, _| x[i]);
        let hx = times(h, &column);
        let quotient = (0..n).fold(Complex::new(0.0, 0.0), |s, i| s + x[i].conj() * hx[(i, 0)]);
        let r: f64 = (0..n)
            .map(|i| (hx[(i, 0)] - quotient * x[i]).norm_sqr())
            .sum::<f64>()
            .sqrt();
        if r <= tolerance {
            found = Some(quotient);
            break;
        }
        mu = quotient;
        lu.factor(h, mu, spectrum.norm);
    }
    let mut lambda = found?;
    // The left vector at the converged shift.
    lu.factor(h, lambda, spectrum.norm);
    let z = lu.iterate(start_vector(n, 1), true, tolerance)?;
    let (mut right, mut left) = paired(&x, &z)?;
    if lambda.im < 0.0 {
        // The pair's other member: conjugates throughout (H is real).
        lambda = lambda.conj();
        right = Mat::from_fn(n, 1, |i, _| right[(i, 0)].conj());
        left = Mat::from_fn(n, 1, |i, _| left[(i, 0)].conj());
    }
    Some((
        lambda,
        Vectors {
            right: spectrum.back(right),
            left: spectrum.back(left),
        },
    ))
}

/// The eigenvalues of `a` and the right and left vectors (wᵀu = 1) of those `pick` chooses
/// from them (indices, returned): by inverse iteration when `few` ([`Spectrum`]), else (or
/// where that fails) from every right vector ([`all`]) and the chosen rows of their inverse.
pub(crate) fn eigenpairs(
    a: MatRef<'_, f64>,
    few: bool,
    pick: impl Fn(&[Complex]) -> Vec<usize>,
) -> Result<(Vec<Complex>, Vec<usize>, Vectors), Error> {
    if few {
        let spectrum = Spectrum::of(a)?;
        let chosen = pick(&spectrum.eigenvalues);
        if let Some(vectors) = spectrum.vectors(&chosen) {
            return Ok((spectrum.eigenvalues, chosen, vectors));
        }
    }
    let (u, lambda) = all(a)?;
    let chosen = pick(&lambda);
    let (n, t) = (u.nrows(), chosen.len());
    // The left vectors, rows m of U⁻¹: Uᵀ w = e_m.
    let mut unit = Mat::<Complex>::zeros(n, t);
    for (s, &m) in chosen.iter().enumerate() {
        unit[(m, s)] = Complex::new(1.0, 0.0);
    }
    let left = {
        use faer::linalg::solvers::Solve;
        u.partial_piv_lu().solve_transpose(&unit)
    };
    let right = Mat::<Complex>::from_fn(n, t, |i, s| u[(i, chosen[s])]);
    Ok((lambda, chosen, Vectors { right, left }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Hessenberg matrix whose shifted LU must pivot (a subdiagonal larger than the
    /// diagonal below it) solves both ways to round-off.
    #[test]
    fn the_shifted_lu_solves_and_solves_transposed() {
        let n = 9;
        let mut h = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                h[(i, j)] =
                    ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j + 1 { 20.0 } else { 0.0 };
            }
        }
        let sigma = Complex::new(0.5, -1.5);
        let lu = ShiftedLu::new(h.as_ref(), sigma, h.norm_l2());
        assert!(lu.steps.iter().any(|s| s.1), "no row was swapped");
        let b: Vec<Complex> = (0..n)
            .map(|i| Complex::new(i as f64, 1.0 - i as f64))
            .collect();
        for transpose in [false, true] {
            let mut x = b.clone();
            lu.solve_in_place(&mut x, transpose);
            for i in 0..n {
                let mut r = -b[i] - sigma * x[i];
                for (j, xj) in x.iter().enumerate() {
                    let g = if transpose { h[(j, i)] } else { h[(i, j)] };
                    r += *xj * g;
                }
                assert!(
                    r.norm() < 1e-12,
                    "transpose {transpose}, row {i}: residual {r}"
                );
            }
        }
        // Factorised again for another shift, in the same storage, as afresh.
        let other = Complex::new(-2.0, 0.25);
        let mut again = lu;
        again.factor(h.as_ref(), other, h.norm_l2());
        let fresh = ShiftedLu::new(h.as_ref(), other, h.norm_l2());
        assert_eq!(again.u, fresh.u);
        assert_eq!(again.steps, fresh.steps);
    }

    /// A = T D T⁻¹ with D of 2 × 2 blocks [σ ω; −ω σ] (eigenvalues σ ± iω) and a dense T:
    /// the Rayleigh-quotient iteration from near one eigenvalue finds it with its right and
    /// left vectors, and from below the real axis the member of its pair with ω > 0.
    #[test]
    fn the_eigenvalue_nearest_an_estimate_is_found_with_its_vectors() {
        let pairs = [(-1.0, 10.0), (-0.5, 25.0), (-3.0, 40.0), (-0.1, 55.0)];
        let n = 2 * pairs.len();
        let mut d = Mat::<f64>::zeros(n, n);
        for (b, &(sigma, omega)) in pairs.iter().enumerate() {
            let k = 2 * b;
            d[(k, k)] = sigma;
            d[(k + 1, k + 1)] = sigma;
            d[(k, k + 1)] = omega;
            d[(k + 1, k)] = -omega;
        }
        let t = Mat::<f64>::from_fn(n, n, |i, j| {
            if i == j {
                2.0
            } else {
                ((3 * i + 5 * j) % 7) as f64 / 7.0 - 0.4
            }
        });
        let a = {
            use faer::linalg::solvers::Solve;
            let td = &t * &d;
            // A = T D T⁻¹: Aᵀ = T⁻ᵀ (T D)ᵀ solved from Tᵀ Aᵀ = (T D)ᵀ.
            t.transpose()
                .partial_piv_lu()
                .solve(td.transpose().to_owned())
                .transpose()
                .to_owned()
        };
        for estimate in [Complex::new(-2.0, 38.0), Complex::new(-2.0, -38.0)] {
            let (lambda, v) = nearest_to(a.as_ref(), estimate).expect("converged");
            assert!(
                (lambda - Complex::new(-3.0, 40.0)).norm() < 1e-10,
                "{lambda}"
            );
            let (u, w) = (v.right, v.left);
            let mut wu = Complex::new(0.0, 0.0);
            for i in 0..n {
                let (mut au, mut wa) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
                for j in 0..n {
                    au += u[(j, 0)] * a[(i, j)];
                    wa += w[(j, 0)] * a[(j, i)];
                }
                assert!((au - lambda * u[(i, 0)]).norm() < 1e-10);
                assert!((wa - lambda * w[(i, 0)]).norm() < 1e-10);
                wu += w[(i, 0)] * u[(i, 0)];
            }
            assert!((wu - Complex::new(1.0, 0.0)).norm() < 1e-12, "wᵀu = {wu}");
        }
    }
}
