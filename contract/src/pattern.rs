//! The sparsity pattern of the iteration matrix, in compressed sparse column form.

use std::fmt;

use crate::List;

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
    col_ptr: List<usize>,
    row_idx: List<usize>,
}

impl CscPattern {
    /// A pattern from its CSC arrays, validated.
    pub fn new(
        n_rows: usize,
        n_cols: usize,
        col_ptr: impl Into<List<usize>>,
        row_idx: impl Into<List<usize>>,
    ) -> Result<Self, PatternError> {
        let pattern = Self {
            n_rows,
            n_cols,
            col_ptr: col_ptr.into(),
            row_idx: row_idx.into(),
        };
        pattern.validate()?;
        Ok(pattern)
    }

    /// A pattern from static arrays, for generated code's static [`crate::Layout`]s; not
    /// validated here: [`crate::Layout::validate`] does that before a model uses it.
    pub const fn from_static(
        n_rows: usize,
        n_cols: usize,
        col_ptr: &'static [usize],
        row_idx: &'static [usize],
    ) -> Self {
        Self {
            n_rows,
            n_cols,
            col_ptr: List::Borrowed(col_ptr),
            row_idx: List::Borrowed(row_idx),
        }
    }

    /// Checks the invariants of the type's docs.
    pub fn validate(&self) -> Result<(), PatternError> {
        let (n_rows, n_cols) = (self.n_rows, self.n_cols);
        let (col_ptr, row_idx) = (&self.col_ptr[..], &self.row_idx[..]);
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
        Ok(())
    }

    /// The full pattern of a dense `n × n` matrix.
    pub fn dense(n: usize) -> Self {
        let col_ptr: Vec<usize> = (0..=n).map(|j| j * n).collect();
        let row_idx: Vec<usize> = (0..n).flat_map(|_| 0..n).collect();
        Self {
            n_rows: n,
            n_cols: n,
            col_ptr: col_ptr.into(),
            row_idx: row_idx.into(),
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
