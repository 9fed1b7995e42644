//! Linear solvers for the Newton iteration matrix `J = ∂F/∂y + c_j ∂F/∂y'`: one [`LinearSolver`]
//! trait, a dense LU ([`DenseLu`]) and a sparse LU ([`SparseLu`]: faer's, or the module
//! `refactoring`'s, which keeps its pivots) with the symbolic analysis done once per pattern and a
//! numeric refactorisation per Jacobian update. [`SolverChoice::Auto`] picks sparse above
//! [`SPARSE_THRESHOLD`] unknowns. The sparse LUs can first eliminate the velocities by the
//! kinematic rows ([`SparseLu::condensed`], the module `condensed`), which shrinks a mechanical
//! system's factors several-fold.

mod condensed;
mod refactoring;

pub use condensed::MAX_PIVOT_BLOCK;
pub use refactoring::PIVOT_THRESHOLD;

use std::fmt;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Sub, SubAssign};

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::lu::{
    LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, Par, c64};

use crate::CscPattern;
use condensed::CondensedLu;
use refactoring::RefactoringLu;

/// The arithmetic the sparse LUs and the condensation need, for real and complex matrices.
pub(crate) trait Scalar:
    ComplexField
    + Copy
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    const ZERO: Self;
    const ONE: Self;
    /// A magnitude for pivoting (|re| + |im| for complex numbers, as LAPACK's `cabs1`).
    fn magnitude(self) -> f64;
}

impl Scalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn magnitude(self) -> f64 {
        self.abs()
    }
}

impl Scalar for c64 {
    const ZERO: Self = c64::new(0.0, 0.0);
    const ONE: Self = c64::new(1.0, 0.0);
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// With [`SolverChoice::Auto`], systems with more unknowns than this use [`SparseLu`] (unless
/// the pattern is nearly dense, see [`SPARSE_MAX_DENSITY`]). Measured on the mass–spring
/// chain bench (`runtime/README.md`): the sparse LU is faster from about 20 unknowns on.
pub const SPARSE_THRESHOLD: usize = 32;

/// With [`SolverChoice::Auto`], patterns with more than this fraction of stored entries use
/// the dense solver whatever their size.
pub const SPARSE_MAX_DENSITY: f64 = 0.25;

/// Which linear solver the integrator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverChoice {
    /// Sparse above [`SPARSE_THRESHOLD`] unknowns with density at most
    /// [`SPARSE_MAX_DENSITY`], dense otherwise.
    #[default]
    Auto,
    /// Always [`DenseLu`].
    Dense,
    /// Always [`SparseLu`].
    Sparse,
}

impl SolverChoice {
    /// Resolves [`SolverChoice::Auto`] for this pattern: `Dense` or `Sparse`.
    pub fn resolve(self, pattern: &CscPattern) -> SolverChoice {
        match self {
            SolverChoice::Auto => {
                if pattern.n_cols() > SPARSE_THRESHOLD && pattern.density() <= SPARSE_MAX_DENSITY {
                    SolverChoice::Sparse
                } else {
                    SolverChoice::Dense
                }
            }
            other => other,
        }
    }

    /// Builds the solver for this pattern; a sparse one condensed by these kinematic pairs
    /// ([`SparseLu::condensed`]; none: the whole matrix).
    pub fn build(
        self,
        pattern: &CscPattern,
        pairs: &[(usize, usize)],
    ) -> Result<Box<dyn LinearSolver>, LinearError> {
        Ok(match self.resolve(pattern) {
            SolverChoice::Sparse => Box::new(SparseLu::condensed(
                pattern,
                pairs,
                SparseLuKind::default(),
            )?),
            _ => Box::new(DenseLu::new(pattern)),
        })
    }
}

/// A failure of a linear solver.
#[derive(Debug, Clone, PartialEq)]
pub enum LinearError {
    /// The matrix is singular (a zero pivot, or a non-finite solution).
    Singular,
    /// The pattern is structurally singular or not square.
    Structure(String),
}

impl fmt::Display for LinearError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinearError::Singular => write!(f, "matrix is singular"),
            LinearError::Structure(s) => write!(f, "bad matrix structure: {s}"),
        }
    }
}

impl std::error::Error for LinearError {}

/// A direct solver for `J x = b` with `J` given by its values in a fixed [`CscPattern`].
///
/// `factor` is called when the integrator updates the Jacobian; `solve` for every Newton
/// iteration. Neither may allocate once the solver is built (the integrator's step loop is
/// allocation-free).
pub trait LinearSolver: Send {
    /// Factorises the matrix whose values (in the pattern given at construction) are
    /// `values`.
    fn factor(&mut self, values: &[f64]) -> Result<(), LinearError>;
    /// Overwrites `rhs` with `J⁻¹ rhs`, using the last factorisation.
    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearError>;
    /// A short name for reports (`"dense"`, `"sparse"`).
    fn name(&self) -> &'static str;
}

/// Dense LU with partial pivoting (P J = L U, L unit lower triangular), in place in a
/// column-major matrix, so refactorising does not allocate.
#[derive(Debug, Clone)]
pub struct DenseLu {
    pattern: CscPattern,
    /// The factors: U on and above the diagonal, L's multipliers below it, column-major.
    lu: Vec<f64>,
    /// Row `i` was swapped with row `piv[i]` at step `i`.
    piv: Vec<usize>,
    factored: bool,
}

impl DenseLu {
    /// A dense solver for matrices with this pattern.
    pub fn new(pattern: &CscPattern) -> Self {
        let n = pattern.n_cols();
        Self {
            pattern: pattern.clone(),
            lu: vec![0.0; n * n],
            piv: vec![0; n],
            factored: false,
        }
    }
}

impl LinearSolver for DenseLu {
    fn factor(&mut self, values: &[f64]) -> Result<(), LinearError> {
        let n = self.pattern.n_cols();
        self.factored = false;
        if values.len() != self.pattern.nnz() {
            return Err(LinearError::Structure(format!(
                "{} values for a pattern of {} entries",
                values.len(),
                self.pattern.nnz()
            )));
        }
        let a = &mut self.lu;
        a.fill(0.0);
        for j in 0..n {
            for k in self.pattern.col_range(j) {
                a[j * n + self.pattern.row_idx()[k]] = values[k];
            }
        }
        for i in 0..n {
            // The pivot: the first largest entry of column i on or below the diagonal.
            let mut p = i;
            for r in i + 1..n {
                if a[i * n + r].abs() > a[i * n + p].abs() {
                    p = r;
                }
            }
            let diag = a[i * n + p];
            if diag == 0.0 || !diag.is_finite() {
                return Err(LinearError::Singular);
            }
            self.piv[i] = p;
            if p != i {
                for j in 0..n {
                    a.swap(j * n + i, j * n + p);
                }
            }
            let inverse = 1.0 / diag;
            for r in i + 1..n {
                a[i * n + r] *= inverse;
            }
            for j in i + 1..n {
                let u = a[j * n + i];
                if u != 0.0 {
                    let (left, right) = a.split_at_mut(j * n);
                    let multipliers = &left[i * n + i + 1..i * n + n];
                    for (x, l) in right[i + 1..n].iter_mut().zip(multipliers) {
                        *x -= l * u;
                    }
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        if !self.factored {
            return Err(LinearError::Singular);
        }
        let n = rhs.len();
        check_length(rhs, self.piv.len())?;
        let a = &self.lu;
        for i in 0..n {
            rhs.swap(i, self.piv[i]);
        }
        // L z = P b, column by column.
        for j in 0..n {
            let z = rhs[j];
            if z != 0.0 {
                for r in j + 1..n {
                    rhs[r] -= a[j * n + r] * z;
                }
            }
        }
        // U x = z, from the last column.
        for j in (0..n).rev() {
            rhs[j] /= a[j * n + j];
            let x = rhs[j];
            for r in 0..j {
                rhs[r] -= a[j * n + r] * x;
            }
        }
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err(LinearError::Singular);
        }
        Ok(())
    }

    fn name(&self) -> &'static str {
        "dense"
    }
}

/// Which sparse LU [`SparseLu`] and [`ComplexSparseLu`] use: faer's variants, or
/// [`SparseLuKind::Refactoring`].
///
/// faer's simplicial variant refactorises without allocating (faer 0.24's supernodal numeric LU
/// builds fresh vectors on every factorisation), so it is the default: it keeps the
/// integrator's step loop allocation-free (`tests/no_alloc.rs`). So does the refactoring LU,
/// which pivots afresh into the storage of its last factors, allocating only where new factors
/// outgrow it (the pump's study loop, `cli/tests/no_alloc.rs`). The supernodal variant is
/// faster when the factors have large dense blocks; its allocations happen only in
/// factorisations (BDF's Jacobian updates; with Radau IIA, every change of the step size too).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SparseLuKind {
    /// faer decides from the flop count of the symbolic analysis.
    Auto,
    /// Column-by-column (left-looking) LU, allocation-free refactorisation (the default).
    #[default]
    Simplicial,
    /// Supernodal LU with dense kernels; allocates inside each numeric factorisation.
    Supernodal,
    /// Refactorises on the pivot order and patterns of its last pivoting factorisation
    /// (faer's simplicial) while those pivots pass threshold partial pivoting's test
    /// ([`PIVOT_THRESHOLD`]), and pivots afresh when one does not, in the storage of its last
    /// factors (allocation-free once that has held factors as large). Its solves run by
    /// compressed rows.
    Refactoring,
}

/// Sparse LU (faer): COLAMD ordering and symbolic analysis once at construction, numeric
/// factorisation with partial pivoting on every [`LinearSolver::factor`], reusing its storage
/// (simplicial variant; see [`SparseLuKind`]). [`SparseLu::condensed`] factorises the matrix
/// condensed by its kinematic rows instead.
#[derive(Debug)]
pub struct SparseLu {
    lu: Lu<f64>,
}

impl SparseLu {
    /// A sparse solver for matrices with this (square) pattern: runs the symbolic analysis
    /// (simplicial variant, see [`SparseLuKind`]).
    pub fn new(pattern: &CscPattern) -> Result<Self, LinearError> {
        Self::with_kind(pattern, SparseLuKind::default())
    }

    /// Like [`SparseLu::new`], choosing the variant.
    pub fn with_kind(pattern: &CscPattern, kind: SparseLuKind) -> Result<Self, LinearError> {
        Self::condensed(pattern, &[], kind)
    }

    /// Like [`SparseLu::with_kind`], eliminating first the unknown of each pair
    /// `(row, unknown)` by its row ([`crate::Model::kinematic_pairs`]): the LU is of the
    /// Schur complement on the other unknowns, and the solution that of the whole matrix.
    /// The pairs' entries must form a block-diagonal submatrix with blocks of at most
    /// [`MAX_PIVOT_BLOCK`] (an error otherwise); no pairs is [`SparseLu::with_kind`].
    pub fn condensed(
        pattern: &CscPattern,
        pairs: &[(usize, usize)],
        kind: SparseLuKind,
    ) -> Result<Self, LinearError> {
        Ok(Self {
            lu: Lu::new(pattern, pairs, kind)?,
        })
    }
}

impl LinearSolver for SparseLu {
    fn factor(&mut self, values: &[f64]) -> Result<(), LinearError> {
        self.lu.factor(values)
    }

    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        self.lu.solve(rhs)?;
        // faer accepts a zero pivot and divides by it; a singular matrix shows up here.
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err(LinearError::Singular);
        }
        Ok(())
    }

    fn name(&self) -> &'static str {
        match self.lu {
            Lu::Whole(_) => "sparse",
            Lu::Condensed(_) => "sparse, condensed",
        }
    }
}

/// Sparse LU of a complex matrix `A + iB` whose real and imaginary parts share one
/// [`CscPattern`] (faer, complex arithmetic): the second iteration matrix of the Radau IIA
/// integrator, `∂F/∂y + ((α − iβ)/h) ∂F/∂y'`. Same ordering, variants and condensation as
/// [`SparseLu`]; refactorising reuses its storage (simplicial variant).
#[derive(Debug)]
pub struct ComplexSparseLu {
    lu: Lu<c64>,
    values: Vec<c64>,
    rhs: Vec<c64>,
}

impl ComplexSparseLu {
    /// A complex sparse solver for matrices with this (square) pattern.
    pub fn with_kind(pattern: &CscPattern, kind: SparseLuKind) -> Result<Self, LinearError> {
        Self::condensed(pattern, &[], kind)
    }

    /// Like [`ComplexSparseLu::with_kind`], condensed by the pairs as
    /// [`SparseLu::condensed`].
    pub fn condensed(
        pattern: &CscPattern,
        pairs: &[(usize, usize)],
        kind: SparseLuKind,
    ) -> Result<Self, LinearError> {
        Ok(Self {
            lu: Lu::new(pattern, pairs, kind)?,
            values: vec![c64::new(0.0, 0.0); pattern.nnz()],
            rhs: vec![c64::new(0.0, 0.0); pattern.n_cols()],
        })
    }

    /// Factorises `A + iB`, given the values of `A` and of `B` in the pattern.
    pub fn factor(&mut self, re: &[f64], im: &[f64]) -> Result<(), LinearError> {
        // A refused matrix leaves no factorisation behind for `solve` to use.
        self.lu.forget();
        let nnz = self.values.len();
        if re.len() != nnz || im.len() != nnz {
            return Err(LinearError::Structure(format!(
                "{} and {} values for a pattern of {nnz} entries",
                re.len(),
                im.len()
            )));
        }
        for ((v, &a), &b) in self.values.iter_mut().zip(re).zip(im) {
            *v = c64::new(a, b);
        }
        self.lu.factor(&self.values)
    }

    /// Overwrites `x + iy` with `(A + iB)⁻¹ (x + iy)`, using the last factorisation; on an
    /// error `x` and `y` are left as they were.
    pub fn solve(&mut self, x: &mut [f64], y: &mut [f64]) -> Result<(), LinearError> {
        let n = self.rhs.len();
        if x.len() != n || y.len() != n {
            return Err(LinearError::Structure(format!(
                "right-hand sides of lengths {} and {} for {n} unknowns",
                x.len(),
                y.len(),
            )));
        }
        for ((r, &a), &b) in self.rhs.iter_mut().zip(x.iter()).zip(y.iter()) {
            *r = c64::new(a, b);
        }
        self.lu.solve(&mut self.rhs)?;
        if self
            .rhs
            .iter()
            .any(|r| !(r.re.is_finite() && r.im.is_finite()))
        {
            return Err(LinearError::Singular);
        }
        for ((r, a), b) in self.rhs.iter().zip(x.iter_mut()).zip(y.iter_mut()) {
            *a = r.re;
            *b = r.im;
        }
        Ok(())
    }
}

/// The LU behind [`SparseLu`] and [`ComplexSparseLu`]: of the whole matrix, or of its
/// condensation by kinematic rows.
#[derive(Debug)]
enum Lu<T> {
    Whole(Factor<T>),
    Condensed(Box<CondensedLu<T>>),
}

impl<T: Scalar> Lu<T> {
    fn new(
        pattern: &CscPattern,
        pairs: &[(usize, usize)],
        kind: SparseLuKind,
    ) -> Result<Self, LinearError> {
        Ok(if pairs.is_empty() {
            Lu::Whole(Factor::new(pattern, kind)?)
        } else {
            Lu::Condensed(Box::new(CondensedLu::new(pattern, pairs, kind)?))
        })
    }

    fn factor(&mut self, values: &[T]) -> Result<(), LinearError> {
        match self {
            Lu::Whole(lu) => lu.factor(values),
            Lu::Condensed(lu) => lu.factor(values),
        }
    }

    fn solve(&mut self, rhs: &mut [T]) -> Result<(), LinearError> {
        match self {
            Lu::Whole(lu) => lu.solve(rhs),
            Lu::Condensed(lu) => lu.solve(rhs),
        }
    }

    /// Drops the last factorisation: `solve` is refused until the next `factor`.
    fn forget(&mut self) {
        match self {
            Lu::Whole(lu) => lu.forget(),
            Lu::Condensed(lu) => lu.forget(),
        }
    }
}

/// The sparse LU of a whole matrix, or of a condensed one, by [`SparseLuKind`].
enum Factor<T> {
    Faer(Box<FaerLu<T>>),
    Refactoring(Box<RefactoringLu<T>>),
}

impl<T> fmt::Debug for Factor<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Factor::Faer(lu) => lu.fmt(f),
            Factor::Refactoring(lu) => lu.fmt(f),
        }
    }
}

impl<T: Scalar> Factor<T> {
    fn new(pattern: &CscPattern, kind: SparseLuKind) -> Result<Self, LinearError> {
        if pattern.n_rows() != pattern.n_cols() {
            return Err(LinearError::Structure(format!(
                "pattern is {}×{}, not square",
                pattern.n_rows(),
                pattern.n_cols()
            )));
        }
        let faer = |threshold| Ok(Factor::Faer(Box::new(FaerLu::new(pattern, threshold)?)));
        match kind {
            SparseLuKind::Auto => faer(SupernodalThreshold::AUTO),
            SparseLuKind::Simplicial => faer(SupernodalThreshold::FORCE_SIMPLICIAL),
            SparseLuKind::Supernodal => faer(SupernodalThreshold::FORCE_SUPERNODAL),
            SparseLuKind::Refactoring => {
                Ok(Factor::Refactoring(Box::new(RefactoringLu::new(pattern)?)))
            }
        }
    }

    fn factor(&mut self, values: &[T]) -> Result<(), LinearError> {
        match self {
            Factor::Faer(lu) => lu.factor(values),
            Factor::Refactoring(lu) => lu.factor(values),
        }
    }

    fn solve(&mut self, rhs: &mut [T]) -> Result<(), LinearError> {
        match self {
            Factor::Faer(lu) => lu.solve(rhs),
            Factor::Refactoring(lu) => lu.solve(rhs),
        }
    }

    /// Drops the last factorisation: `solve` is refused until the next `factor`.
    fn forget(&mut self) {
        match self {
            Factor::Faer(lu) => lu.factored = false,
            Factor::Refactoring(lu) => lu.factored = false,
        }
    }
}

/// faer's sparse LU of a real or complex matrix, behind [`SparseLu`] and [`ComplexSparseLu`]:
/// COLAMD ordering and symbolic analysis once, numeric factorisation with partial pivoting
/// every time.
struct FaerLu<T> {
    n: usize,
    symbolic_matrix: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, T>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    factored: bool,
}

impl<T> fmt::Debug for FaerLu<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FaerLu")
            .field("n", &self.n)
            .field("nnz", &self.symbolic_matrix.row_idx().len())
            .finish_non_exhaustive()
    }
}

impl<T: ComplexField> FaerLu<T> {
    /// For a square pattern ([`Factor::new`] checks).
    fn new(pattern: &CscPattern, threshold: SupernodalThreshold) -> Result<Self, LinearError> {
        let n = pattern.n_cols();
        let (symbolic_matrix, symbolic) = symbolic_lu(pattern, threshold)?;
        let factor_req = symbolic.factorize_numeric_lu_scratch::<T>(Par::Seq, Default::default());
        let solve_req = symbolic.solve_in_place_scratch::<T>(1, Par::Seq);
        Ok(Self {
            n,
            symbolic_matrix,
            symbolic,
            numeric: NumericLu::new(),
            factor_mem: scratch(factor_req)?,
            solve_mem: scratch(solve_req)?,
            factored: false,
        })
    }

    fn factor(&mut self, values: &[T]) -> Result<(), LinearError> {
        self.factored = false;
        if values.len() != self.symbolic_matrix.row_idx().len() {
            return Err(LinearError::Structure(format!(
                "{} values for a pattern of {} entries",
                values.len(),
                self.symbolic_matrix.row_idx().len()
            )));
        }
        if self.n > 0 {
            let a = SparseColMatRef::new(self.symbolic_matrix.as_ref(), values);
            let stack = MemStack::new(&mut self.factor_mem);
            self.symbolic
                .factorize_numeric_lu(&mut self.numeric, a, Par::Seq, stack, Default::default())
                .map_err(|_| LinearError::Singular)?;
        }
        self.factored = true;
        Ok(())
    }

    fn solve(&mut self, rhs: &mut [T]) -> Result<(), LinearError> {
        if !self.factored {
            return Err(LinearError::Singular);
        }
        check_length(rhs, self.n)?;
        if self.n == 0 {
            return Ok(());
        }
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let stack = MemStack::new(&mut self.solve_mem);
        let b = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        lu.solve_in_place_with_conj(Conj::No, b, Par::Seq, stack);
        Ok(())
    }
}

/// faer's copy of a square pattern and its symbolic LU (COLAMD order; simplicial or
/// supernodal by `threshold`).
fn symbolic_lu(
    pattern: &CscPattern,
    threshold: SupernodalThreshold,
) -> Result<(SymbolicSparseColMat<usize>, SymbolicLu<usize>), LinearError> {
    let n = pattern.n_cols();
    let symbolic_matrix = SymbolicSparseColMat::new_checked(
        n,
        n,
        pattern.col_ptr().to_vec(),
        None,
        pattern.row_idx().to_vec(),
    );
    let params = LuSymbolicParams {
        supernodal_flop_ratio_threshold: threshold,
        ..LuSymbolicParams::default()
    };
    let symbolic = factorize_symbolic_lu(symbolic_matrix.as_ref(), params)
        .map_err(|e| LinearError::Structure(format!("{e:?}")))?;
    Ok((symbolic_matrix, symbolic))
}

/// A right-hand side for `n` unknowns, or the error that says it is not.
fn check_length<T>(rhs: &[T], n: usize) -> Result<(), LinearError> {
    if rhs.len() == n {
        return Ok(());
    }
    Err(LinearError::Structure(format!(
        "a right-hand side of length {} for {n} unknowns",
        rhs.len()
    )))
}

fn scratch(req: faer::dyn_stack::StackReq) -> Result<MemBuffer, LinearError> {
    MemBuffer::try_new(req).map_err(|e| LinearError::Structure(format!("{e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tridiag(n: usize) -> (CscPattern, Vec<f64>) {
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i));
            if i > 0 {
                entries.push((i - 1, i));
                entries.push((i, i - 1));
            }
        }
        let p = CscPattern::from_entries(n, entries).unwrap();
        let mut v = vec![0.0; p.nnz()];
        for j in 0..n {
            for k in p.col_range(j) {
                let i = p.row_idx()[k];
                // A small diagonal with large off-diagonals forces pivoting.
                v[k] = if i == j {
                    0.1 + j as f64 * 1e-3
                } else {
                    1.0 + 0.1 * i as f64
                };
            }
        }
        (p, v)
    }

    /// `A x` for the values `v` of `A` in the pattern `p` (also the condensed LU's tests').
    pub(super) fn matvec(p: &CscPattern, v: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; p.n_rows()];
        for (j, xj) in x.iter().enumerate() {
            for k in p.col_range(j) {
                y[p.row_idx()[k]] += v[k] * xj;
            }
        }
        y
    }

    #[test]
    fn dense_and_sparse_solve_the_same_system() {
        let (p, v) = tridiag(50);
        let x: Vec<f64> = (0..50).map(|i| (i as f64 * 0.3).sin()).collect();
        let b = matvec(&p, &v, &x);
        for mut s in [
            Box::new(DenseLu::new(&p)) as Box<dyn LinearSolver>,
            Box::new(SparseLu::new(&p).unwrap()),
            Box::new(SparseLu::with_kind(&p, SparseLuKind::Simplicial).unwrap()),
            Box::new(SparseLu::with_kind(&p, SparseLuKind::Supernodal).unwrap()),
            Box::new(SparseLu::with_kind(&p, SparseLuKind::Refactoring).unwrap()),
        ] {
            s.factor(&v).unwrap();
            let mut r = b.clone();
            s.solve(&mut r).unwrap();
            for (a, e) in r.iter().zip(&x) {
                assert!((a - e).abs() < 1e-12, "{}: {a} vs {e}", s.name());
            }
        }
    }

    #[test]
    fn singular_matrices_are_reported() {
        // [[1, 1], [1, 1]] is singular: elimination leaves an exact zero pivot.
        let p = CscPattern::dense(2);
        let v = [1.0, 1.0, 1.0, 1.0];
        let mut d = DenseLu::new(&p);
        assert_eq!(d.factor(&v), Err(LinearError::Singular));
        for kind in [SparseLuKind::Simplicial, SparseLuKind::Refactoring] {
            let mut s = SparseLu::with_kind(&p, kind).unwrap();
            let mut r = [1.0, 2.0];
            let res = s.factor(&v).and_then(|_| s.solve(&mut r));
            assert_eq!(res, Err(LinearError::Singular), "{kind:?}");
        }
    }

    /// Wrong lengths are errors, and a refused matrix leaves no factorisation to solve with.
    #[test]
    fn wrong_lengths_are_errors_not_panics() {
        let (p, v) = tridiag(5);
        let structure = |r: Result<(), LinearError>| matches!(r, Err(LinearError::Structure(_)));
        for mut s in [
            Box::new(DenseLu::new(&p)) as Box<dyn LinearSolver>,
            Box::new(SparseLu::new(&p).unwrap()),
            Box::new(SparseLu::with_kind(&p, SparseLuKind::Refactoring).unwrap()),
        ] {
            s.factor(&v).unwrap();
            assert!(structure(s.solve(&mut [1.0; 4])), "{}", s.name());
            assert!(structure(s.factor(&v[1..])), "{}", s.name());
            assert_eq!(s.solve(&mut [1.0; 5]), Err(LinearError::Singular));
        }
        let mut c = ComplexSparseLu::with_kind(&p, SparseLuKind::Supernodal).unwrap();
        c.factor(&v, &v).unwrap();
        assert!(structure(c.solve(&mut [1.0; 5], &mut [1.0; 6])));
        assert!(structure(c.factor(&v, &v[1..])));
        assert_eq!(
            c.solve(&mut [1.0; 5], &mut [1.0; 5]),
            Err(LinearError::Singular)
        );
    }

    #[test]
    fn auto_choice_uses_size_and_density() {
        assert_eq!(
            SolverChoice::Auto.resolve(&tridiag(10).0),
            SolverChoice::Dense
        );
        assert_eq!(
            SolverChoice::Auto.resolve(&tridiag(100).0),
            SolverChoice::Sparse
        );
        assert_eq!(
            SolverChoice::Auto.resolve(&CscPattern::dense(100)),
            SolverChoice::Dense
        );
    }

    #[test]
    fn complex_sparse_lu_solves_a_complex_system() {
        // (A + iB) z = b with A the pivoting tridiagonal matrix and B = 0.3 A + 0.5 I's
        // pattern entries; checked by multiplying back in complex arithmetic.
        let (p, a) = tridiag(40);
        let b: Vec<f64> = (0..p.nnz())
            .map(|k| 0.3 * a[k] + 0.05 * (k % 7) as f64)
            .collect();
        for kind in [SparseLuKind::Simplicial, SparseLuKind::Refactoring] {
            let mut lu = ComplexSparseLu::with_kind(&p, kind).unwrap();
            lu.factor(&a, &b).unwrap();
            let xr: Vec<f64> = (0..40).map(|i| (i as f64 * 0.3).sin()).collect();
            let xi: Vec<f64> = (0..40).map(|i| (i as f64 * 0.7).cos()).collect();
            // rhs = (A + iB)(xr + i xi) = (A xr − B xi) + i (A xi + B xr)
            let (axr, bxi) = (matvec(&p, &a, &xr), matvec(&p, &b, &xi));
            let (axi, bxr) = (matvec(&p, &a, &xi), matvec(&p, &b, &xr));
            let mut re: Vec<f64> = axr.iter().zip(&bxi).map(|(u, v)| u - v).collect();
            let mut im: Vec<f64> = axi.iter().zip(&bxr).map(|(u, v)| u + v).collect();
            lu.solve(&mut re, &mut im).unwrap();
            for i in 0..40 {
                assert!(
                    (re[i] - xr[i]).abs() < 1e-12 && (im[i] - xi[i]).abs() < 1e-12,
                    "{kind:?}"
                );
            }
        }
    }
}
