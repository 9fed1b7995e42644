//! Linearisation of a model about a state: the eigenvalues of its DAE pencil, for modal
//! frequencies and closed-loop poles.
//!
//! Small motions δy = v e^{λt} about a solution of F(t, y, y') = 0 satisfy
//! (F_y + λ F_y') v = 0. With a shift σ that is no eigenvalue, (F_y + σ F_y')⁻¹ F_y' v =
//! v/(σ − λ), so the eigenvalues μ of T = (F_y + σ F_y')⁻¹ F_y' give λ = σ − 1/μ. The
//! pencil's infinite eigenvalues (the multipliers and constraints of an index-2 DAE, and the
//! bearings' control signals, of index 1) are the μ = 0 of T. The index-2 ones are defective
//! (Jordan blocks of size up to three), so round-off of size ε moves their μ by about ε^(1/3)
//! and they show up as spurious finite eigenvalues of modulus ~1e5 to 1e10 times the model's
//! scale; hence the caller's bound on |λ|, below which the eigenvalues are reliable.
//!
//! A spinning body's quaternion turns with it, so in the model's own unknowns a spinning
//! rotor's state is no equilibrium and F_y turns with the spin angle: its pencil at one
//! instant is not the rotor's linearisation. [`eigenvalues`] therefore linearises a model
//! whose description has bodies spinning at y in co-rotating unknowns
//! ([`crate::CoRotating::described_at`]), in which an axisymmetric rotor's equations do not
//! depend on the spin angle: the pencil there,
//! (F_y T + F_y' Ṫ) + λ F_y' T (the change of unknowns y = T ỹ), has the rotor's whirl
//! frequencies, seen from the world. (For a rotor that is not axisymmetric the co-rotating
//! equations still depend on the angle, and the eigenvalues are those of the instant.)
//!
//! [`eigenvalues`] computes the whole spectrum of T, dense: its cost grows with the cube of the
//! number of unknowns (a 200-element shaft, 3 226 unknowns: about 30 s and 630 MB). [`nearest`]
//! computes only the eigenvalues nearest the shift, from a sparse LU of F_y + σ F_y' and faer's
//! Krylov–Schur iteration for the largest |μ| of T (shift and invert), in time and memory
//! linear in the model's size for a fixed number of eigenvalues.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::{Solve, SolveCore};
use faer::matrix_free::LinOp;
use faer::matrix_free::eigen::{PartialEigenParams, partial_eigen, partial_eigen_scratch};
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, MatRef, Par};

pub use faer::c64 as Complex;

use crate::{Model, ModelError};

/// The eigenvalues λ with |λ| ≤ `bound` of the pencil F_y + λ F_y' of `m` at (t, y, y')
/// (module docs), sorted by imaginary part, then real part; in co-rotating unknowns when
/// bodies of the model's description spin at y. Dense: for models of up to a few thousand
/// unknowns.
pub fn eigenvalues<M: Model + ?Sized>(
    m: &M,
    t: f64,
    y: &[f64],
    yp: &[f64],
    shift: f64,
    bound: f64,
) -> Result<Vec<Complex>, ModelError> {
    linearised(m, t, y, yp, |m, t, y, yp| {
        pencil_eigenvalues(m, t, y, yp, shift, bound)
    })
}

/// The eigenvalues of a pencil nearest a shift ([`nearest`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Nearest {
    /// The eigenvalues found, nearest the shift first (a complex pair together).
    pub eigenvalues: Vec<Complex>,
    /// Every eigenvalue λ with |λ − shift| < `radius` is among them: the distance of the
    /// farthest one found; infinite when they are every finite eigenvalue.
    pub radius: f64,
    /// How far round-off moves a double eigenvalue at zero (a free rotation's angle and
    /// rate): √ε times the fastest frequency of the bodies' rows, estimated per kinematic pair
    /// as √(max |F_y| / max |F_y'|) over the velocity's dynamic row (a stiffness over a mass).
    /// The entries of F_y carry relative round-off ε, which moves a Jordan block's zero
    /// eigenvalues by about √ε times its scale: eigenvalues smaller than this are zero as far
    /// as the computation can tell. A 2000-element shaft's free spin comes out as ±0.014 i
    /// rad/s, below its 0.2 (200 elements: ±6e-4 i, below 0.02). Zero for a model without
    /// kinematic pairs.
    pub zero: f64,
}

/// About `count` eigenvalues λ of the pencil F_y + λ F_y' of `m` at (t, y, y') nearest
/// `shift` (in co-rotating unknowns when bodies of the model's description spin at y, as
/// [`eigenvalues`]): the largest |μ| of T = (F_y + σ F_y')⁻¹ F_y' by faer's Krylov–Schur
/// iteration ([`partial_eigen`]) on a sparse LU of F_y + σ F_y', each to a residual of
/// 1e-12 of T's largest |μ|. Sparse: for any size, where [`eigenvalues`] is dense. The
/// pencil's infinite eigenvalues (μ = 0) are the farthest and never found.
pub fn nearest<M: Model + ?Sized>(
    m: &M,
    t: f64,
    y: &[f64],
    yp: &[f64],
    shift: f64,
    count: usize,
) -> Result<Nearest, ModelError> {
    linearised(m, t, y, yp, |m, t, y, yp| {
        pencil_nearest(m, t, y, yp, shift, count)
    })
}

/// `f` of the model as it is linearised at (t, y, y'): in co-rotating unknowns when bodies of
/// its description spin at y (the module docs), as it is otherwise.
fn linearised<M: Model + ?Sized, R>(
    m: &M,
    t: f64,
    y: &[f64],
    yp: &[f64],
    f: impl FnOnce(&dyn Model, f64, &[f64], &[f64]) -> Result<R, ModelError>,
) -> Result<R, ModelError> {
    let spins = m.description().is_some_and(|d| {
        d.bodies.iter().any(|b| {
            let (l, w) = (b.unknowns.orientation(), b.unknowns.rates());
            crate::Spin::from_initial(y, l.start, w.start).is_some()
        })
    });
    if spins {
        let co_rotating = crate::CoRotating::described_at(m, None, y)?;
        let (mut yt, mut ypt) = (y.to_vec(), yp.to_vec());
        co_rotating.inner_to_own(t, &mut yt, &mut ypt);
        return f(&co_rotating, t, &yt, &ypt);
    }
    f(&m, t, y, yp)
}

/// T = (F_y + σ E)⁻¹ E with E = F_y', applied through a sparse LU.
#[derive(Debug)]
struct ShiftInvert {
    n: usize,
    lu: Lu<usize, f64>,
    pattern: SymbolicSparseColMat<usize>,
    e: Vec<f64>,
}

impl ShiftInvert {
    /// `out = T x` for one column.
    fn apply_col(&self, out: &mut [f64], x: &[f64]) {
        out.fill(0.0);
        let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for (j, &xj) in x.iter().enumerate() {
            for k in col_ptr[j]..col_ptr[j + 1] {
                out[row_idx[k]] += self.e[k] * xj;
            }
        }
        self.lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(out, self.n, 1),
        );
    }
}

impl LinOp<f64> for ShiftInvert {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _: &mut MemStack) {
        let (mut x, mut y) = (vec![0.0; self.n], vec![0.0; self.n]);
        for c in 0..rhs.ncols() {
            for (i, v) in x.iter_mut().enumerate() {
                *v = rhs[(i, c)];
            }
            self.apply_col(&mut y, &x);
            for (i, v) in y.iter().enumerate() {
                out[(i, c)] = *v;
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s)
    }
}

/// [`nearest`] of the model as it is.
fn pencil_nearest(
    m: &dyn Model,
    t: f64,
    y: &[f64],
    yp: &[f64],
    shift: f64,
    count: usize,
) -> Result<Nearest, ModelError> {
    let n = m.n_unknowns();
    let p = m.pattern();
    let (mut fy, mut e) = (vec![0.0; p.nnz()], vec![0.0; p.nnz()]);
    m.jacobian(t, y, yp, 0.0, &mut fy);
    m.jacobian(t, y, yp, 1.0, &mut e);
    // As the dense pencil: E = (F_y + F_y') − F_y, then F_y + σ E.
    for (e, fy) in e.iter_mut().zip(&fy) {
        *e -= fy;
    }
    let shifted: Vec<f64> = fy.iter().zip(&e).map(|(a, b)| a + b * shift).collect();
    let zero = zero_resolution(m, &fy, &e);
    let singular = || {
        ModelError::new(format!(
            "the linearised model is singular at the shift {shift} (choose another)"
        ))
    };
    let pattern =
        SymbolicSparseColMat::new_checked(n, n, p.col_ptr().to_vec(), None, p.row_idx().to_vec());
    let lu = SparseColMatRef::new(pattern.as_ref(), &shifted)
        .sp_lu()
        .map_err(|_| singular())?;
    let op = ShiftInvert { n, lu, pattern, e };
    // A start in T's range, three times over: without the components of the infinite
    // eigenvalues' chains (Jordan blocks of up to three), which the iteration would otherwise
    // spend its first vectors on.
    let mut rng = crate::Lcg(0x5eed);
    let mut v: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    let mut w = vec![0.0; n];
    let mut scale = 0.0;
    for _ in 0..3 {
        let before = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        op.apply_col(&mut w, &v);
        let after = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(after.is_finite() && before > 0.0) {
            return Err(singular());
        }
        scale = after / before;
        std::mem::swap(&mut v, &mut w);
    }
    let k = count.clamp(1, n.max(1));
    if n == 0 || scale == 0.0 {
        return Ok(Nearest {
            eigenvalues: Vec::new(),
            radius: f64::INFINITY,
            zero,
        });
    }
    let params = PartialEigenParams {
        max_restarts: 300,
        ..PartialEigenParams::default()
    };
    let mut vectors = Mat::<Complex>::zeros(n, k);
    let mut mu = vec![Complex::new(0.0, 0.0); k];
    let mut memory = MemBuffer::new(partial_eigen_scratch(&op, k, Par::Seq, params));
    let info = partial_eigen(
        vectors.as_mut(),
        &mut mu,
        &op,
        faer::ColRef::from_slice(&v),
        1e-12 * scale,
        Par::Seq,
        MemStack::new(&mut memory),
        params,
    );
    let mut mu: Vec<Complex> = mu[..info.n_converged_eigen.min(k)]
        .iter()
        .copied()
        .filter(|z| z.norm() > 0.0)
        .collect();
    mu.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    let radius = if mu.len() == n {
        f64::INFINITY
    } else {
        mu.last().map_or(0.0, |z| 1.0 / z.norm())
    };
    Ok(Nearest {
        eigenvalues: mu
            .iter()
            .map(|z| Complex::new(shift, 0.0) - z.inv())
            .collect(),
        radius,
        zero,
    })
}

/// [`Nearest::zero`] of a model whose Jacobian parts in its pattern are `fy` and `e`.
fn zero_resolution(m: &dyn Model, fy: &[f64], e: &[f64]) -> f64 {
    let p = m.pattern();
    let n = m.n_unknowns();
    let (mut stiffness, mut mass) = (vec![0.0f64; n], vec![0.0f64; n]);
    for col in 0..p.n_cols() {
        for k in p.col_range(col) {
            let row = p.row_idx()[k];
            stiffness[row] = stiffness[row].max(fy[k].abs());
            mass[row] = mass[row].max(e[k].abs());
        }
    }
    let fastest_squared = m
        .kinematic_pairs()
        .iter()
        .filter(|&&(_, w)| w < n && mass[w] > 0.0)
        .map(|&(_, w)| stiffness[w] / mass[w])
        .fold(0.0, f64::max);
    (f64::EPSILON * fastest_squared).sqrt()
}

/// The eigenvalues of the pencil of `m` as it is (no change of unknowns).
fn pencil_eigenvalues(
    m: &dyn Model,
    t: f64,
    y: &[f64],
    yp: &[f64],
    shift: f64,
    bound: f64,
) -> Result<Vec<Complex>, ModelError> {
    let n = m.n_unknowns();
    let dense = |cj: f64| {
        let mut values = vec![0.0; m.pattern().nnz()];
        m.jacobian(t, y, yp, cj, &mut values);
        let mut a = Mat::<f64>::zeros(n, n);
        for col in 0..n {
            for k in m.pattern().col_range(col) {
                a[(m.pattern().row_idx()[k], col)] = values[k];
            }
        }
        a
    };
    let fy = dense(0.0);
    let e = dense(1.0) - &fy;
    let shifted = &fy + &e * faer::Scale(shift);
    let singular = || {
        ModelError::new(format!(
            "the linearised model is singular at the shift {shift} (choose another)"
        ))
    };
    let t_matrix = shifted.partial_piv_lu().solve(&e);
    if t_matrix
        .col_iter()
        .flat_map(|c| c.iter())
        .any(|x| !x.is_finite())
    {
        return Err(singular());
    }
    let mu = unblocked_eigen(t_matrix.as_ref(), None)
        .map_err(|e| ModelError::new(format!("the eigenvalues did not converge: {e:?}")))?;
    let mut lambda: Vec<Complex> = mu
        .iter()
        .filter(|z| z.norm() > 0.0)
        .map(|z| Complex::new(shift, 0.0) - z.inv())
        .filter(|l| l.norm() <= bound)
        .collect();
    lambda.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    Ok(lambda)
}

/// The eigenvalues of a dense real matrix by faer's unblocked QR iteration (LAPACK's `dlahqr`),
/// which has an iteration limit, and with `vectors` its right eigenvectors in faer's real form
/// (a real eigenvalue's column real; a pair a ± ib the columns x, y of x ± iy). Not its
/// multishift QR (`Mat::eigenvalues` from 75 rows on), whose aggressive early deflation was
/// seen to loop without end on rotors' matrices, with their double eigenvalues (two isotropic
/// planes) and defective zeros (free motions; here also the pencil's infinite eigenvalues,
/// zeros of T): see `mbd_analysis::eigen`.
pub fn unblocked_eigen(
    a: MatRef<'_, f64>,
    vectors: Option<faer::MatMut<'_, f64>>,
) -> Result<Vec<Complex>, faer::linalg::evd::EvdError> {
    use faer::linalg::evd;
    let n = a.nrows();
    let mut params: evd::EvdParams = faer::Auto::<f64>::auto();
    params.schur.blocking_threshold = usize::MAX;
    let params = faer::Spec::new(params);
    let (mut re, mut im) = (
        faer::diag::Diag::<f64>::zeros(n),
        faer::diag::Diag::<f64>::zeros(n),
    );
    let wanted = if vectors.is_some() {
        evd::ComputeEigenvectors::Yes
    } else {
        evd::ComputeEigenvectors::No
    };
    let scratch =
        evd::evd_scratch::<f64>(n, evd::ComputeEigenvectors::No, wanted, Par::Seq, params);
    evd::evd_real(
        a,
        re.as_mut(),
        im.as_mut(),
        None,
        vectors,
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
        params,
    )?;
    Ok((0..n).map(|i| Complex::new(re[i], im[i])).collect())
}
