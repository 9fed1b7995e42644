//! A sparse LU that keeps its pivot order: behind [`super::SparseLuKind::Refactoring`].
//!
//! # The mathematics
//!
//! A pivoting factorisation (faer's simplicial, left-looking LU with partial pivoting, after
//! its COLAMD column order `Q`) gives `P A Q = L U` and, with the row order `P`, the
//! structural patterns of `L` and `U`: every entry that elimination in that order can fill,
//! whatever the values. While the integrator's iteration matrices keep their pattern and
//! change their values a little, the same orders stay good pivots, and a refactorisation
//! needs no search: column `j` of `P A Q` is
//!
//! ```text
//! x = (P A Q)[:, j];   for k ∈ U[:, j] ascending:  U[k, j] = x[k],  x −= L[:, k] U[k, j];
//! U[j, j] = x[j],      L[:, j] = x[below j] / U[j, j],
//! ```
//!
//! on the kept patterns (the ascending order is a topological one: column `k`'s update
//! reaches only rows below `k`). The kept pivot is accepted when
//! `|U[j, j]| ≥ PIVOT_THRESHOLD · max |x[below j]|`, threshold partial pivoting's test (with
//! UMFPACK's default threshold), so a refactorisation is as stable as a fresh threshold
//! pivoting one; otherwise the matrix is factorised afresh with pivoting, and its orders kept.
//!
//! The solves run by rows (`L` and `U` copied to compressed rows after each
//! factorisation): each unknown is a short dot product over the ones before it, which keeps
//! its sum in registers instead of storing into the right-hand side once per entry.

use std::fmt;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::lu::simplicial::{
    SimplicialLu, factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};

use super::{LinearError, Scalar, check_length, scratch, symbolic_lu};
use crate::CscPattern;

/// A kept pivot must be at least this fraction of the largest entry it eliminates
/// (UMFPACK's default pivot tolerance).
pub const PIVOT_THRESHOLD: f64 = 0.1;

/// Compressed rows of a triangular factor without its diagonal, filled from the compressed
/// columns the factorisation writes: row `i`'s entries are `ptr[i]..ptr[i + 1]`, at columns
/// `col`, taken from the column-wise values at `from`.
#[derive(Debug, Default)]
struct Rows<T> {
    ptr: Vec<usize>,
    col: Vec<usize>,
    from: Vec<usize>,
    val: Vec<T>,
}

impl<T: Scalar> Rows<T> {
    /// Refills these as the rows of the `n × n` factor whose column `j` has its entries at
    /// rows `row[col_ptr[j]..col_ptr[j + 1]]`, in the vectors' storage (no allocation once
    /// they have held a factor as large).
    fn fill(&mut self, n: usize, col_ptr: &[usize], row: &[usize]) {
        let ptr = &mut self.ptr;
        ptr.clear();
        ptr.resize(n + 1, 0);
        for &i in row {
            ptr[i + 1] += 1;
        }
        for i in 0..n {
            ptr[i + 1] += ptr[i];
        }
        // ptr[i] is row i's next free slot while the entries go in, which leaves it at row
        // i + 1's start; one shift puts each start back.
        self.col.clear();
        self.col.resize(row.len(), 0);
        self.from.clear();
        self.from.resize(row.len(), 0);
        for j in 0..n {
            for k in col_ptr[j]..col_ptr[j + 1] {
                let at = &mut ptr[row[k]];
                self.col[*at] = j;
                self.from[*at] = k;
                *at += 1;
            }
        }
        ptr.copy_within(..n, 1);
        ptr[0] = 0;
        self.val.clear();
        self.val.resize(row.len(), T::ZERO);
    }

    fn gather(&mut self, values: &[T]) {
        for (v, &k) in self.val.iter_mut().zip(&self.from) {
            *v = values[k];
        }
    }

    /// `Σ val · x[col]` over row `i`, in two sums (a row has about twenty entries; one sum
    /// would wait on each addition before the next).
    #[inline(always)]
    fn dot(&self, i: usize, x: &[T]) -> T {
        let range = self.ptr[i]..self.ptr[i + 1];
        let (col, val) = (&self.col[range.clone()], &self.val[range]);
        let mut acc = [T::ZERO; 2];
        let mut pairs = col.chunks_exact(2).zip(val.chunks_exact(2));
        for (c, v) in &mut pairs {
            acc[0] += v[0] * x[c[0]];
            acc[1] += v[1] * x[c[1]];
        }
        if col.len() % 2 == 1 {
            acc[0] += val[col.len() - 1] * x[col[col.len() - 1]];
        }
        acc[0] + acc[1]
    }
}

/// The kept orders and patterns, in pivot positions: `P A Q = L U`.
#[derive(Debug, Default)]
struct Structure<T> {
    /// For each entry of `A`, its row's position.
    entry_position: Vec<usize>,
    /// `L` below and `U` above the diagonal, by columns (`U`'s rows ascending).
    l_ptr: Vec<usize>,
    l_row: Vec<usize>,
    l_val: Vec<T>,
    u_ptr: Vec<usize>,
    u_row: Vec<usize>,
    u_val: Vec<T>,
    /// `1 / U[j, j]`.
    inv_diag: Vec<T>,
    l_rows: Rows<T>,
    u_rows: Rows<T>,
}

/// A refactorisation on the kept orders stopped: a kept pivot failed the threshold test (or
/// was zero, or not a number).
struct PivotRefused;

/// Sparse LU that refactorises on the pivot order and patterns of its last pivoting
/// factorisation (see the module documentation).
pub(crate) struct RefactoringLu<T> {
    n: usize,
    symbolic_matrix: SymbolicSparseColMat<usize>,
    /// Position → column of `A` (`Q`, COLAMD's) and its inverse.
    col_perm: Vec<usize>,
    col_perm_inv: Vec<usize>,
    simplicial: SimplicialLu<usize, T>,
    /// Position → row of `A` (`P`, the last pivoting's) and its inverse, row → position.
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    pivot_mem: MemBuffer,
    kept: Option<Structure<T>>,
    /// Dense work column, zero between columns.
    work: Vec<T>,
    /// Pivoting factorisations so far.
    pub(crate) pivotings: usize,
    /// Refactorisations on kept orders so far.
    pub(crate) refactorisations: usize,
    /// Whether the last `factor` succeeded (`solve` refuses otherwise).
    pub(crate) factored: bool,
}

impl<T> fmt::Debug for RefactoringLu<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (l, u) = self
            .kept
            .as_ref()
            .map_or((0, 0), |s| (s.l_row.len(), s.u_row.len()));
        f.debug_struct("RefactoringLu")
            .field("n", &self.n)
            .field("nnz", &self.symbolic_matrix.row_idx().len())
            .field("l_nnz", &l)
            .field("u_nnz", &u)
            .field("pivotings", &self.pivotings)
            .field("refactorisations", &self.refactorisations)
            .finish_non_exhaustive()
    }
}

impl<T: Scalar> RefactoringLu<T> {
    /// The column order (COLAMD) for matrices with this square pattern.
    pub(crate) fn new(pattern: &CscPattern) -> Result<Self, LinearError> {
        let n = pattern.n_cols();
        let (symbolic_matrix, symbolic) =
            symbolic_lu(pattern, SupernodalThreshold::FORCE_SIMPLICIAL)?;
        let (fwd, inv) = symbolic.col_perm().arrays();
        let pivot_req = factorize_simplicial_numeric_lu_scratch::<usize, T>(n, n);
        Ok(Self {
            n,
            col_perm: fwd.to_vec(),
            col_perm_inv: inv.to_vec(),
            symbolic_matrix,
            simplicial: SimplicialLu::new(),
            row_perm: vec![0; n],
            row_perm_inv: vec![0; n],
            pivot_mem: scratch(pivot_req)?,
            kept: None,
            work: vec![T::ZERO; n],
            pivotings: 0,
            refactorisations: 0,
            factored: false,
        })
    }

    /// Factorises the matrix with these values: on the kept orders if their pivots pass,
    /// afresh with pivoting otherwise.
    pub(crate) fn factor(&mut self, values: &[T]) -> Result<(), LinearError> {
        self.factored = false;
        let nnz = self.symbolic_matrix.row_idx().len();
        if values.len() != nnz {
            return Err(LinearError::Structure(format!(
                "{} values for a pattern of {nnz} entries",
                values.len()
            )));
        }
        if let Some(kept) = &mut self.kept
            && refactor(
                kept,
                &self.col_perm,
                &self.symbolic_matrix,
                values,
                &mut self.work,
            )
            .is_ok()
        {
            self.refactorisations += 1;
            self.factored = true;
            return Ok(());
        }
        // The new orders' values come from a refactorisation rather than from faer's factors:
        // one code path writes the factors, and pivoting afresh is the exception.
        self.pivot(values)?;
        let kept = self.kept.as_mut().expect("pivot keeps a structure");
        refactor(
            kept,
            &self.col_perm,
            &self.symbolic_matrix,
            values,
            &mut self.work,
        )
        .map_err(|PivotRefused| LinearError::Singular)?;
        self.pivotings += 1;
        self.factored = true;
        Ok(())
    }

    /// A pivoting factorisation (faer's simplicial LU), whose orders and patterns are kept.
    fn pivot(&mut self, values: &[T]) -> Result<(), LinearError> {
        // The last structure's vectors hold the new one, so that pivoting afresh allocates
        // only where the new factors outgrow them. (Dropped if faer fails: the row order it
        // leaves fits no structure.)
        let mut kept = self.kept.take().unwrap_or_default();
        let n = self.n;
        let a = SparseColMatRef::new(self.symbolic_matrix.as_ref(), values);
        let col_perm = PermRef::new_checked(&self.col_perm, &self.col_perm_inv, n);
        factorize_simplicial_numeric_lu(
            &mut self.row_perm,
            &mut self.row_perm_inv,
            &mut self.simplicial,
            a,
            col_perm,
            MemStack::new(&mut self.pivot_mem),
        )
        .map_err(|_| LinearError::Singular)?;
        // faer's factors are in pivot positions: L's columns start with their unit diagonal,
        // U's end with their diagonal.
        let (l, u) = (
            self.simplicial.l_factor_unsorted(),
            self.simplicial.u_factor_unsorted(),
        );
        let s = &mut kept;
        for v in [&mut s.l_ptr, &mut s.l_row, &mut s.u_ptr, &mut s.u_row] {
            v.clear();
        }
        s.l_ptr.push(0);
        s.u_ptr.push(0);
        for j in 0..n {
            s.l_row.extend(l.row_idx_of_col(j).filter(|&i| i != j));
            s.l_ptr.push(s.l_row.len());
            let start = s.u_row.len();
            s.u_row.extend(u.row_idx_of_col(j).filter(|&i| i != j));
            s.u_row[start..].sort_unstable();
            s.u_ptr.push(s.u_row.len());
        }
        s.entry_position.clear();
        s.entry_position.extend(
            self.symbolic_matrix
                .row_idx()
                .iter()
                .map(|&row| self.row_perm_inv[row]),
        );
        s.l_rows.fill(n, &s.l_ptr, &s.l_row);
        s.u_rows.fill(n, &s.u_ptr, &s.u_row);
        for (values, len) in [(&mut s.l_val, s.l_row.len()), (&mut s.u_val, s.u_row.len())] {
            values.clear();
            values.resize(len, T::ZERO);
        }
        s.inv_diag.clear();
        s.inv_diag.resize(n, T::ZERO);
        self.kept = Some(kept);
        Ok(())
    }

    /// Overwrites `rhs` with `A⁻¹ rhs`, using the last factorisation.
    pub(crate) fn solve(&mut self, rhs: &mut [T]) -> Result<(), LinearError> {
        let Some(kept) = self.kept.as_ref().filter(|_| self.factored) else {
            return Err(LinearError::Singular);
        };
        check_length(rhs, self.n)?;
        let w = &mut self.work[..];
        for (&b, &position) in rhs.iter().zip(&self.row_perm_inv) {
            w[position] = b;
        }
        for i in 0..self.n {
            let s = kept.l_rows.dot(i, w);
            w[i] -= s;
        }
        for i in (0..self.n).rev() {
            let s = kept.u_rows.dot(i, w);
            w[i] = (w[i] - s) * kept.inv_diag[i];
        }
        for (w, &col) in w.iter_mut().zip(&self.col_perm) {
            rhs[col] = *w;
            *w = T::ZERO;
        }
        Ok(())
    }
}

/// Refactorises `P A Q = L U` on the kept orders and patterns, `Q` given as `col_perm` (the
/// module documentation's left-looking column); `work` is zero before and after.
fn refactor<T: Scalar>(
    kept: &mut Structure<T>,
    col_perm: &[usize],
    pattern: &SymbolicSparseColMat<usize>,
    values: &[T],
    work: &mut [T],
) -> Result<(), PivotRefused> {
    let col_ptr = pattern.col_ptr();
    for (j, &col) in col_perm.iter().enumerate() {
        for k in col_ptr[col]..col_ptr[col + 1] {
            work[kept.entry_position[k]] = values[k];
        }
        for idx in kept.u_ptr[j]..kept.u_ptr[j + 1] {
            let k = kept.u_row[idx];
            let ukj = work[k];
            work[k] = T::ZERO;
            kept.u_val[idx] = ukj;
            for m in kept.l_ptr[k]..kept.l_ptr[k + 1] {
                work[kept.l_row[m]] -= kept.l_val[m] * ukj;
            }
        }
        let pivot = work[j];
        work[j] = T::ZERO;
        let below = kept.l_ptr[j]..kept.l_ptr[j + 1];
        // The largest entry below, NaN if any is (`f64::max` would skip it).
        let largest = kept.l_row[below.clone()]
            .iter()
            .map(|&i| work[i].magnitude())
            .fold(0.0, |a: f64, m| if m > a || m.is_nan() { m } else { a });
        let size = pivot.magnitude();
        // Not `size < threshold · largest`: a NaN must fail too.
        if !(size >= PIVOT_THRESHOLD * largest && size > 0.0 && size.is_finite()) {
            work.fill(T::ZERO);
            return Err(PivotRefused);
        }
        let inverse = T::ONE / pivot;
        kept.inv_diag[j] = inverse;
        for m in below {
            let i = kept.l_row[m];
            kept.l_val[m] = work[i] * inverse;
            work[i] = T::ZERO;
        }
    }
    kept.l_rows.gather(&kept.l_val);
    kept.u_rows.gather(&kept.u_val);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests::matvec;
    use super::*;
    use proptest::prelude::*;

    /// The backward error `‖b − A x‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞)` of solving `A x = b` with `lu`
    /// factorised at `values` (round-off for a stable factorisation, whatever the
    /// condition of `A`).
    fn backward_error(lu: &mut RefactoringLu<f64>, p: &CscPattern, values: &[f64]) -> f64 {
        let inf = |v: &[f64]| v.iter().fold(0.0, |a: f64, x| a.max(x.abs()));
        let b: Vec<f64> = (0..p.n_cols())
            .map(|i| 1.0 + (i as f64 * 0.7).sin())
            .collect();
        let mut x = b.clone();
        lu.solve(&mut x).unwrap();
        let ax = matvec(p, values, &x);
        let r: Vec<f64> = ax.iter().zip(&b).map(|(a, b)| a - b).collect();
        let abs: Vec<f64> = values.iter().map(|v| v.abs()).collect();
        let a_norm = inf(&matvec(p, &abs, &vec![1.0; p.n_cols()]));
        inf(&r) / (a_norm * inf(&x) + inf(&b))
    }

    /// A kept pivot that falls below the threshold is replaced by a fresh pivoting, and one
    /// that stays above it is kept.
    #[test]
    fn a_kept_pivot_is_kept_only_while_it_passes_the_threshold() {
        // Column-major [[a, 0.5], [b, 1]]: the first factorisation pivots on row 0 (a = 1 >
        // b = 0.1). (COLAMD keeps a dense 2 × 2's column order, which the comments assume;
        // the counts would catch it if it did not.)
        let p = CscPattern::dense(2);
        let mut lu = RefactoringLu::<f64>::new(&p).unwrap();
        lu.factor(&[1.0, 0.1, 0.5, 1.0]).unwrap();
        assert_eq!((lu.pivotings, lu.refactorisations), (1, 0));
        // a = 0.2, b = 1: row 0 would be 0.2 of the largest, above the threshold 0.1: kept.
        let kept = [0.2, 1.0, 0.5, 1.0];
        lu.factor(&kept).unwrap();
        assert_eq!((lu.pivotings, lu.refactorisations), (1, 1));
        assert!(backward_error(&mut lu, &p, &kept) < 1e-15);
        // a = 0.05: below the threshold; pivots afresh on row 1.
        let swapped = [0.05, 1.0, 0.5, 1.0];
        lu.factor(&swapped).unwrap();
        assert_eq!((lu.pivotings, lu.refactorisations), (2, 1));
        assert!(backward_error(&mut lu, &p, &swapped) < 1e-15);
        // a = 0 on the kept row 1's order: its pivot b = 1 is kept.
        lu.factor(&[0.0, 1.0, 0.5, 1.0]).unwrap();
        assert_eq!((lu.pivotings, lu.refactorisations), (2, 2));
        // b = 0 exactly (the kept pivot would divide by zero): pivots afresh, on row 0.
        lu.factor(&[1.0, 0.0, 0.5, 1.0]).unwrap();
        assert_eq!((lu.pivotings, lu.refactorisations), (3, 2));
    }

    /// Values that make the matrix singular, or a pivot not a number, are refused, with no
    /// factorisation left behind.
    #[test]
    fn singular_values_and_a_nan_pivot_are_refused() {
        let p = CscPattern::dense(2);
        let mut lu = RefactoringLu::<f64>::new(&p).unwrap();
        lu.factor(&[1.0, 0.1, 0.5, 1.0]).unwrap();
        assert_eq!(lu.factor(&[1.0, 2.0, 0.5, 1.0]), Err(LinearError::Singular));
        assert_eq!(lu.solve(&mut [1.0, 1.0]), Err(LinearError::Singular));
        assert_eq!(
            lu.factor(&[f64::NAN, 0.1, 0.5, 1.0]),
            Err(LinearError::Singular)
        );
        lu.factor(&[1.0, 0.1, 0.5, 1.0]).unwrap();
        assert!(backward_error(&mut lu, &p, &[1.0, 0.1, 0.5, 1.0]) < 1e-15);
    }

    /// A sparse pattern: the diagonal, the entries `(σ₁(j), j)` and `(σ₂(j), j)` of the two
    /// shifts `σₖ(j) = (j + k) mod n`, and `extra` entries `(row, col)`, all `< n`.
    fn pattern(n: usize, extra: &[(usize, usize)]) -> CscPattern {
        let entries = (0..n)
            .flat_map(|j| [(j, j), ((j + 1) % n, j), ((j + 2) % n, j)])
            .chain(extra.iter().copied());
        CscPattern::from_entries(n, entries).unwrap()
    }

    proptest! {
        /// Random sparse matrices dominated by the shift σ₁ (200 against at most 39 entries
        /// of at most 4 in each column, so that partial pivoting picks σ₁'s rows and
        /// elimination in that order keeps every pivot the largest of its column), moved by
        /// `drift`, then dominated by σ₂: the first factorisation pivots, the moved matrix is
        /// refactorised on its orders, the σ₂ one fails the kept pivot (at most 4/200 of the
        /// entry below it) and pivots afresh, and the moved σ₂ one is refactorised again.
        /// Each solves with a backward error of round-off.
        #[test]
        fn refactorisations_keep_good_pivots_and_replace_bad_ones(
            n in 3usize..40,
            extra in prop::collection::vec((0usize..40, 0usize..40), 0..160),
            seed in 0u64..1000,
            drift in prop::sample::select(vec![0.01, 0.3, 3.0]),
        ) {
            let extra: Vec<_> = extra.into_iter().map(|(i, j)| (i % n, j % n)).collect();
            let p = pattern(n, &extra);
            let value = |k: usize, round: usize| {
                let x = ((k as u64 * 2654435761 + seed * 97 + round as u64 * 31) % 1000) as f64;
                x / 500.0 - 1.0
            };
            let matrix = |shift: usize, round: usize| -> Vec<f64> {
                let mut v = vec![0.0; p.nnz()];
                for j in 0..n {
                    for k in p.col_range(j) {
                        let moved = 1.0 + drift * value(k, round) * (round % 2) as f64;
                        v[k] = if p.row_idx()[k] == (j + shift) % n {
                            200.0
                        } else {
                            value(k, 0) * moved
                        };
                    }
                }
                v
            };
            let mut lu = RefactoringLu::<f64>::new(&p).unwrap();
            let expected = [(1, 0), (1, 1), (2, 1), (2, 2)];
            for (round, (shift, counts)) in [1, 1, 2, 2].into_iter().zip(expected).enumerate() {
                let values = matrix(shift, round);
                lu.factor(&values).unwrap();
                prop_assert_eq!((lu.pivotings, lu.refactorisations), counts, "round {}", round);
                let error = backward_error(&mut lu, &p, &values);
                prop_assert!(error < 1e-13, "round {round}: error {error:e}, {lu:?}");
            }
        }
    }
}
