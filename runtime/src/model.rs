//! The [`Model`] trait: the contract between a DAE (compiled, interpreted or written by hand)
//! and the integrator, with the sparsity pattern type [`CscPattern`] and the model-side errors.

use std::fmt;

/// A fully implicit DAE system `F(t, y, y') = 0` of `n` equations in `n` unknowns.
///
/// # The mathematics
///
/// * `y ∈ ℝⁿ` are the unknowns, `y' = dy/dt` their time derivatives, and
///   `F: ℝ × ℝⁿ × ℝⁿ → ℝⁿ` is the residual ([`Model::residual`]). A solution is a function
///   `y(t)` with `F(t, y(t), y'(t)) = 0` for all `t`.
/// * The integrator (BDF, see [`crate::Integrator`]) replaces `y'` by a backward
///   differentiation formula `y'ₙ ≈ yp_pred + c_j (yₙ − y_pred)`, where
///   `c_j = (1 + 1/2 + … + 1/k) / hₙ > 0` is the leading coefficient of the order-`k` method. Newton's method on `G(yₙ) = F(tₙ, yₙ, y'ₙ(yₙ))` then
///   needs the iteration matrix
///
///   ```text
///   J = ∂G/∂yₙ = ∂F/∂y + c_j ∂F/∂y'
///   ```
///
///   which [`Model::jacobian`] writes into the values of the fixed sparse pattern
///   [`Model::pattern`]: `values[k] = J[row_idx[k], col]` for every `k` in column `col`'s range
///   `col_ptr[col]..col_ptr[col + 1]`. The pattern must contain every entry that can ever be
///   non-zero (it may contain explicit zeros); the matrix must be non-singular near the
///   solution (for index-2 systems in Gear–Gupta–Leimkuhler form this holds for `c_j > 0`).
/// * Unknowns flagged `false` by [`Model::differential`] are algebraic (Lagrange multipliers,
///   GGL multipliers): they are left out of the local error test, as IDA's `suppressalg`
///   option does, because their BDF error estimate is not meaningful for index-2 systems.
///   The flag does not change the equations.
/// * [`Model::initial`] returns values with `F(t₀, y₀, y'₀) ≈ 0` at round-off: the runtime
///   checks this (see [`crate::IntegrateError::InconsistentInitialValues`]) but does not
///   repair it.
/// * Outputs are functions `out = g(t, y, y')` evaluated at requested output times.
///
/// Implementations must not allocate, panic or block in `residual`, `jacobian` and
/// `outputs`: those are called inside the step loop. Bad numbers are reported by returning
/// them: a NaN or infinity written into `r` is caught by the integrator and reported as
/// [`crate::IntegrateError::NonFiniteResidual`].
pub trait Model {
    /// The number of unknowns `n` (and of equations).
    fn n_unknowns(&self) -> usize;
    /// `F(t, y, y')` into `r` (all slices have length [`Model::n_unknowns`]).
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]);
    /// Fixed CSC pattern of `∂F/∂y + c_j ∂F/∂y'` (n × n).
    fn pattern(&self) -> &CscPattern;
    /// `values[k] = (∂F/∂y + cj ∂F/∂y')` at pattern entry `k` (length
    /// [`CscPattern::nnz`]).
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]);
    /// `∂F/∂y` into `jy` and `∂F/∂y'` into `jp` (values in the pattern) from one evaluation,
    /// for an integrator that needs them apart (Radau IIA refactorises `∂F/∂y + c ∂F/∂y'`
    /// for new step sizes). Returns `false`, leaving both alone, for a model that gives only
    /// their combination (the default): the caller then separates them from two
    /// [`Model::jacobian`]s.
    fn jacobian_parts(
        &self,
        _t: f64,
        _y: &[f64],
        _yp: &[f64],
        _jy: &mut [f64],
        _jp: &mut [f64],
    ) -> bool {
        false
    }
    /// `false` for algebraic unknowns excluded from the error test (multipliers).
    fn differential(&self) -> &[bool];
    /// Groups of unknowns that are the components of one vector whose size, not each
    /// component's, sets the relative tolerance: the error weight of a member is
    /// `1/(rtol ‖y_G‖ + atolᵢ)`. A rotating body's quaternion and its rate are such groups:
    /// weighed component by component, a component's tolerance would collapse to `atol` each
    /// time it crosses zero (twice per revolution), though the rotation is as well known then
    /// as at any other time. Default: none.
    fn norm_groups(&self) -> Vec<std::ops::Range<usize>> {
        Vec::new()
    }
    /// The kinematic rows and the velocity each one defines: pairs `(row, unknown)` such
    /// that row `row` of `F` is `q̇ − w − Φ_qᵀη = 0` for the velocity `w` = `unknown`: the
    /// iteration matrix's block on the pairs, `E[rows, velocities]`, is `−I` exactly, with no
    /// `∂F/∂y'` there (or, in rotated unknowns, a few pairs coupled in a small block close to
    /// it), non-singular whatever the state and `c_j`; [`crate::CoRotating`] relies on the
    /// `−I` to keep its turned blocks diagonal. The sparse LUs eliminate these velocities before they factorise
    /// ([`crate::SparseLu::condensed`], [`crate::Options::condense_kinematics`]): an exact
    /// change of the linear algebra that shrinks a mechanical system's factors several-fold.
    /// The block may couple at most [`crate::MAX_PIVOT_BLOCK`] pairs. Default: none.
    fn kinematic_pairs(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    /// The frames whose motion the model prescribes (a moving base), ground first, by name.
    /// Default: none.
    fn frame_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The motion of the frames of [`Model::frame_names`] at `t`, 21 values each: the pose
    /// q = [r, λ] (origin and unit quaternion, world frame), q̇ and q̈. `motion` has 21 values
    /// per frame. Called in the step loop, so as [`Model::residual`]: no allocation, no panic.
    fn frame_motion(&self, _t: f64, _motion: &mut [f64]) {}
    /// Consistent initial values `(y₀, y'₀)` at `t0`.
    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError>;
    /// The number of outputs.
    fn n_outputs(&self) -> usize;
    /// The outputs `g(t, y, y')` into `out` (length [`Model::n_outputs`]).
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]);
    /// Names of the unknowns, in order (compiled models have static names; the interpreter
    /// builds them at run time).
    fn unknown_names(&self) -> Vec<String>;
    /// Names of the outputs, in order.
    fn output_names(&self) -> Vec<String>;
    /// Names of the run-time parameters.
    fn param_names(&self) -> Vec<String>;
    /// Sets a run-time parameter. Errors for an unknown name or a non-finite value.
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError>;
}

/// A boxed model is a model, so the CLI can run compiled and interpreted models through one
/// `Integrator<Box<dyn Model>>`.
impl<M: Model + ?Sized> Model for Box<M> {
    fn n_unknowns(&self) -> usize {
        (**self).n_unknowns()
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        (**self).residual(t, y, yp, r)
    }
    fn pattern(&self) -> &CscPattern {
        (**self).pattern()
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        (**self).jacobian(t, y, yp, cj, values)
    }
    fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        jy: &mut [f64],
        jp: &mut [f64],
    ) -> bool {
        (**self).jacobian_parts(t, y, yp, jy, jp)
    }
    fn differential(&self) -> &[bool] {
        (**self).differential()
    }
    fn norm_groups(&self) -> Vec<std::ops::Range<usize>> {
        (**self).norm_groups()
    }
    fn kinematic_pairs(&self) -> Vec<(usize, usize)> {
        (**self).kinematic_pairs()
    }
    fn frame_names(&self) -> Vec<String> {
        (**self).frame_names()
    }
    fn frame_motion(&self, t: f64, motion: &mut [f64]) {
        (**self).frame_motion(t, motion)
    }
    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        (**self).initial(t0)
    }
    fn n_outputs(&self) -> usize {
        (**self).n_outputs()
    }
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        (**self).outputs(t, y, yp, out)
    }
    fn unknown_names(&self) -> Vec<String> {
        (**self).unknown_names()
    }
    fn output_names(&self) -> Vec<String> {
        (**self).output_names()
    }
    fn param_names(&self) -> Vec<String> {
        (**self).param_names()
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        (**self).set_param(name, value)
    }
}

/// An error a model reports from [`Model::initial`] (for instance: the constraint projection
/// did not converge).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError {
    /// What went wrong, in words meant for the user.
    pub message: String,
}

impl ModelError {
    /// A model error with this message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "model error: {}", self.message)
    }
}

impl std::error::Error for ModelError {}

/// An error from [`Model::set_param`].
#[derive(Debug, Clone, PartialEq)]
pub enum ParamError {
    /// No parameter of this name.
    Unknown {
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: Vec<String>,
    },
    /// The value is NaN or infinite.
    NonFinite {
        /// The parameter.
        name: String,
        /// The rejected value.
        value: f64,
    },
    /// The value makes the model invalid (a transfer function's leading coefficient becomes
    /// zero, a derived quantity is not finite); the model keeps its previous value.
    Invalid {
        /// The parameter.
        name: String,
        /// The rejected value.
        value: f64,
        /// What it breaks.
        reason: String,
    },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Unknown { name, known } => {
                write!(f, "unknown parameter `{name}`")?;
                if known.is_empty() {
                    write!(f, " (the model has no parameters)")
                } else {
                    write!(f, " (known: {})", known.join(", "))
                }
            }
            ParamError::NonFinite { name, value } => {
                write!(f, "parameter `{name}` must be finite, got {value}")
            }
            ParamError::Invalid {
                name,
                value,
                reason,
            } => write!(f, "parameter `{name}` = {value} is not allowed: {reason}"),
        }
    }
}

impl std::error::Error for ParamError {}

/// An invalid [`CscPattern`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PatternError {
    /// `col_ptr` does not have `n_cols + 1` entries.
    ColPtrLength {
        /// Expected length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// `col_ptr` does not start at 0, decreases, or does not end at `row_idx.len()`.
    ColPtrNotMonotone {
        /// The column where the problem is.
        col: usize,
    },
    /// A row index is `>= n_rows`.
    RowOutOfRange {
        /// The column.
        col: usize,
        /// The offending row.
        row: usize,
    },
    /// Row indices within a column are not strictly increasing (unsorted or duplicated).
    RowsNotSorted {
        /// The column.
        col: usize,
    },
}

impl fmt::Display for PatternError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PatternError::ColPtrLength { expected, found } => {
                write!(f, "col_ptr has {found} entries, expected {expected}")
            }
            PatternError::ColPtrNotMonotone { col } => write!(
                f,
                "col_ptr must start at 0, never decrease and end at nnz (column {col})"
            ),
            PatternError::RowOutOfRange { col, row } => {
                write!(f, "row index {row} out of range in column {col}")
            }
            PatternError::RowsNotSorted { col } => {
                write!(f, "row indices of column {col} are not strictly increasing")
            }
        }
    }
}

impl std::error::Error for PatternError {}

/// The sparsity pattern of a matrix in compressed sparse column (CSC) form.
///
/// Column `j` holds the entries `k in col_ptr[j]..col_ptr[j + 1]`, at rows `row_idx[k]`.
/// Invariants (checked by [`CscPattern::new`]): `col_ptr` has `n_cols + 1` entries, starts at
/// 0, never decreases and ends at `row_idx.len()`; rows within a column are strictly
/// increasing (sorted, no duplicates) and `< n_rows`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CscPattern {
    n_rows: usize,
    n_cols: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl CscPattern {
    /// A pattern from its CSC arrays, validated.
    pub fn new(
        n_rows: usize,
        n_cols: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
    ) -> Result<Self, PatternError> {
        if col_ptr.len() != n_cols + 1 {
            return Err(PatternError::ColPtrLength {
                expected: n_cols + 1,
                found: col_ptr.len(),
            });
        }
        if col_ptr[0] != 0 {
            return Err(PatternError::ColPtrNotMonotone { col: 0 });
        }
        for j in 0..n_cols {
            let (a, b) = (col_ptr[j], col_ptr[j + 1]);
            if b < a || b > row_idx.len() {
                return Err(PatternError::ColPtrNotMonotone { col: j });
            }
            let rows = &row_idx[a..b];
            for (i, &r) in rows.iter().enumerate() {
                if r >= n_rows {
                    return Err(PatternError::RowOutOfRange { col: j, row: r });
                }
                if i > 0 && rows[i - 1] >= r {
                    return Err(PatternError::RowsNotSorted { col: j });
                }
            }
        }
        if col_ptr[n_cols] != row_idx.len() {
            return Err(PatternError::ColPtrNotMonotone { col: n_cols });
        }
        Ok(Self {
            n_rows,
            n_cols,
            col_ptr,
            row_idx,
        })
    }

    /// The full pattern of a dense `n × n` matrix.
    pub fn dense(n: usize) -> Self {
        let col_ptr = (0..=n).map(|j| j * n).collect();
        let row_idx = (0..n).flat_map(|_| 0..n).collect();
        Self {
            n_rows: n,
            n_cols: n,
            col_ptr,
            row_idx,
        }
    }

    /// An `n × n` pattern from `(row, col)` entries in any order; duplicates are merged.
    pub fn from_entries(
        n: usize,
        entries: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<Self, PatternError> {
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (r, c) in entries {
            if c >= n {
                return Err(PatternError::ColPtrLength {
                    expected: n + 1,
                    found: c + 2,
                });
            }
            if r >= n {
                return Err(PatternError::RowOutOfRange { col: c, row: r });
            }
            cols[c].push(r);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for mut rows in cols {
            rows.sort_unstable();
            rows.dedup();
            row_idx.extend(rows);
            col_ptr.push(row_idx.len());
        }
        Self::new(n, n, col_ptr, row_idx)
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The column pointers (`n_cols + 1` entries).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// The row index of every entry.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// The entry range of column `col`.
    pub fn col_range(&self, col: usize) -> std::ops::Range<usize> {
        self.col_ptr[col]..self.col_ptr[col + 1]
    }

    /// The position `k` of entry `(row, col)`, if it is in the pattern (binary search).
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        if col >= self.n_cols {
            return None;
        }
        let range = self.col_range(col);
        let start = range.start;
        self.row_idx[range]
            .binary_search(&row)
            .ok()
            .map(|i| start + i)
    }

    /// The fraction of the `n_rows × n_cols` entries that are stored.
    pub fn density(&self) -> f64 {
        let total = (self.n_rows * self.n_cols).max(1);
        self.nnz() as f64 / total as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validates_patterns() {
        assert!(CscPattern::new(2, 2, vec![0, 1, 2], vec![0, 1]).is_ok());
        assert_eq!(
            CscPattern::new(2, 2, vec![0, 1], vec![0]),
            Err(PatternError::ColPtrLength {
                expected: 3,
                found: 2
            })
        );
        assert_eq!(
            CscPattern::new(2, 2, vec![0, 2, 2], vec![1, 0]),
            Err(PatternError::RowsNotSorted { col: 0 })
        );
        assert_eq!(
            CscPattern::new(2, 2, vec![0, 2, 2], vec![0, 0]),
            Err(PatternError::RowsNotSorted { col: 0 })
        );
        assert_eq!(
            CscPattern::new(2, 2, vec![0, 1, 2], vec![0, 2]),
            Err(PatternError::RowOutOfRange { col: 1, row: 2 })
        );
        assert_eq!(
            CscPattern::new(2, 2, vec![0, 1, 3], vec![0, 1]),
            Err(PatternError::ColPtrNotMonotone { col: 1 })
        );
        assert_eq!(
            CscPattern::new(2, 2, vec![1, 1, 2], vec![0, 1]),
            Err(PatternError::ColPtrNotMonotone { col: 0 })
        );
    }

    #[test]
    fn from_entries_sorts_and_merges() {
        let p = CscPattern::from_entries(3, [(2, 0), (0, 0), (2, 0), (1, 2)]).unwrap();
        assert_eq!(p.col_ptr(), &[0, 2, 2, 3]);
        assert_eq!(p.row_idx(), &[0, 2, 1]);
        assert_eq!(p.find(2, 0), Some(1));
        assert_eq!(p.find(1, 0), None);
        assert_eq!(p.find(1, 2), Some(2));
        let d = CscPattern::dense(3);
        assert_eq!(d.nnz(), 9);
        assert_eq!(d.find(2, 1), Some(5));
    }
}
