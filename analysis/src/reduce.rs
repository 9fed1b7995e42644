//! The linearised DAE at an operating point reduced to an ODE: a state space with exactly the
//! DAE's finite eigenvalues.
//!
//! Linearised, the model is E ẋ + A x = B u with E = F̃_y', A = F̃_y and B = −∂F̃/∂u. Its
//! unknowns and rows split by E: the *differential* ones (d: a column of E that is not zero; D:
//! a row of E that is not zero) and the *algebraic* ones (z, Z). An index-2 DAE in
//! Gear–Gupta–Leimkuhler form has two kinds of algebraic row:
//!
//! - rows Z₁ that hold algebraic unknowns z₁ (a bearing's control signal u − y_c = 0): solved
//!   for them, z₁ = S (B_{Z₁} u − A_{Z₁d} x_d) with S = A_{Z₁z₁}⁻¹, and substituted
//!   (index one);
//! - rows Z₂ that hold none, the constraints C x_d = 0 (Φ_q δq = 0 and its velocity form), while
//!   the remaining algebraic unknowns z₂ (the multipliers μ and η) enter the differential rows
//!   through G = A_{Dz₂} only (index two).
//!
//! With V a basis of null(C) (x_d = V ξ satisfies the constraints, and their derivatives) and
//! W a basis of null(Gᵀ) (Wᵀ removes the multipliers), the differential rows projected by Wᵀ
//! are the state space
//!
//! ```text
//! (WᵀE V) ξ̇ + Wᵀ Ā V ξ = Wᵀ B̄ u,    Ā = A_{Dd} − A_{Dz₁} S A_{Z₁d},   B̄ = B_D − A_{Dz₁} S B_{Z₁},
//! ```
//!
//! exact when WᵀEV is regular (the condition of index two: C E⁻¹ G regular), so that
//! A_r = −(WᵀEV)⁻¹ WᵀĀV and B_r = (WᵀEV)⁻¹ WᵀB̄. Every solution of it is one of the DAE, and it
//! has no other eigenvalues: the DAE's infinite eigenvalues (its multipliers and constraints,
//! defective and so unstable under round-off in a pencil's eigenvalue problem) are gone by
//! construction, not filtered by a bound. The multipliers follow from the rows Wᵀ left out:
//! Uᵀ G z₂ = −Uᵀ(E V ξ̇ + Ā V ξ − B̄ u) with U a basis of range(G).
//!
//! V and W are built block by block: the constraints fall into groups that share no unknown
//! (each body's unit quaternion, each joint with its bodies), and each group's null space is
//! that of its few rows over its few columns (an SVD each); an unknown that no constraint
//! touches is its own basis vector. Each state ξⱼ belongs to the unknowns of one block (what
//! [`mod@crate::modes`] attributes a mode's participation by).
//!
//! Everything but A_r and P stays sparse: E, A, V and W by columns, their products EV, ĀV, WᵀEV
//! and WᵀĀV column by column through a dense accumulator, so that each costs its entries, not
//! n² or n³. WᵀEV and GᵀG are block diagonal up to an order of their rows and columns (a
//! body's mass with its quaternion's constraint, a joint's bodies together): each block (a
//! connected part of the bipartite graph of their rows and columns) gets a dense LU with full
//! pivoting, and regularity is judged by its pivots (the smallest against the largest of all
//! blocks, 1e-14), where an SVD of the whole matrix cost O(k³). The reduction is thus linear in
//! the model's size but for A_r, P (k × k and n × k, dense) and the rows of the multipliers.

use faer::Mat;
use faer::linalg::solvers::{DenseSolveCore, FullPivLu, Solve};
use mbd_runtime::contract::description::{BearingId, BodyId};
use mbd_runtime::{CscPattern, Model};

use crate::Error;
use crate::operating::OperatingPoint;

/// An input of the linear model.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// A force on a body at its centre of mass along a unit vector of the global frame, N.
    Force {
        /// The body (a declared body or a shaft's node).
        body: BodyId,
        /// The direction, global frame.
        direction: [f64; 3],
        /// Its name in tables (`force(motor).y`).
        name: String,
    },
    /// A signal added to a bearing's control signal (the amplifier's input), in that signal's
    /// unit: the injection point of ISO 14839-3's sensitivity function.
    Control {
        /// The bearing.
        bearing: BearingId,
        /// Its name in tables (`control(amb_front_y)`).
        name: String,
    },
    /// A load given as a column of B in the DAE's rows (−∂F̃/∂u): what an analysis derives
    /// from the model itself, such as an unbalance's.
    Load {
        /// One value per row of the DAE.
        vector: Vec<f64>,
        /// Its name in tables.
        name: String,
    },
}

impl Input {
    /// Its name.
    pub fn name(&self) -> &str {
        match self {
            Input::Force { name, .. } | Input::Control { name, .. } | Input::Load { name, .. } => {
                name
            }
        }
    }
}

/// A sparse matrix by columns: each column's entries (row, value), rows ascending.
#[derive(Clone, Debug, Default)]
pub(crate) struct Columns {
    rows: usize,
    cols: Vec<Vec<(usize, f64)>>,
}

impl Columns {
    /// The entries of a pattern whose values are not zero.
    fn from_pattern(p: &CscPattern, values: impl Fn(usize) -> f64) -> Columns {
        let cols = (0..p.n_cols())
            .map(|col| {
                let mut entries: Vec<(usize, f64)> = p
                    .col_range(col)
                    .map(|k| (p.row_idx()[k], values(k)))
                    .filter(|&(_, x)| x != 0.0)
                    .collect();
                entries.sort_by_key(|&(i, _)| i);
                entries
            })
            .collect();
        Columns {
            rows: p.n_rows(),
            cols,
        }
    }

    /// The entries of a dense matrix that are not zero.
    fn from_dense(m: &Mat<f64>) -> Columns {
        let cols = (0..m.ncols())
            .map(|j| {
                (0..m.nrows())
                    .map(|i| (i, m[(i, j)]))
                    .filter(|&(_, x)| x != 0.0)
                    .collect()
            })
            .collect();
        Columns {
            rows: m.nrows(),
            cols,
        }
    }

    fn ncols(&self) -> usize {
        self.cols.len()
    }

    /// The columns `which`, in that order, each with only its entries in the rows `keep`.
    fn restricted(&self, which: &[usize], keep: &[bool]) -> Vec<Vec<(usize, f64)>> {
        which
            .iter()
            .map(|&c| {
                self.cols[c]
                    .iter()
                    .copied()
                    .filter(|&(i, _)| keep[i])
                    .collect()
            })
            .collect()
    }

    /// The column `j`'s entries.
    pub(crate) fn col(&self, j: usize) -> &[(usize, f64)] {
        &self.cols[j]
    }

    /// The transpose: the rows' entries (column, value), columns ascending.
    fn transpose(&self) -> Columns {
        let mut cols = vec![Vec::new(); self.rows];
        for (j, col) in self.cols.iter().enumerate() {
            for &(i, x) in col {
                cols[i].push((j, x));
            }
        }
        Columns {
            rows: self.ncols(),
            cols,
        }
    }

    /// `rows` of self × other (rows outside `rows` dropped), column by column.
    fn mul_rows(&self, other: &Columns, rows: Option<&[bool]>) -> Columns {
        let mut acc = Accumulator::new(self.rows);
        let cols = other
            .cols
            .iter()
            .map(|col| {
                for &(j, y) in col {
                    for &(i, x) in &self.cols[j] {
                        if rows.is_none_or(|r| r[i]) {
                            acc.add(i, x * y);
                        }
                    }
                }
                acc.take()
            })
            .collect();
        Columns {
            rows: self.rows,
            cols,
        }
    }
}

/// A dense work vector that remembers which entries it touched, so that a sparse column is
/// gathered in the time of its entries.
struct Accumulator {
    values: Vec<f64>,
    touched: Vec<bool>,
    list: Vec<usize>,
}

impl Accumulator {
    fn new(n: usize) -> Self {
        Accumulator {
            values: vec![0.0; n],
            touched: vec![false; n],
            list: Vec::new(),
        }
    }

    fn add(&mut self, i: usize, x: f64) {
        if !self.touched[i] {
            self.touched[i] = true;
            self.list.push(i);
        }
        self.values[i] += x;
    }

    /// The entries gathered, rows ascending, and the vector cleared.
    fn take(&mut self) -> Vec<(usize, f64)> {
        self.list.sort_unstable();
        let out = self
            .list
            .iter()
            .map(|&i| (i, std::mem::take(&mut self.values[i])))
            .collect();
        for &i in &self.list {
            self.touched[i] = false;
        }
        self.list.clear();
        out
    }
}

/// The LU factors of a sparse square matrix that is block diagonal up to an order of its rows
/// and columns (module docs): per block, its rows, its columns and a dense LU with full
/// pivoting of their entries.
struct BlockLu {
    blocks: Vec<(Vec<usize>, Vec<usize>, FullPivLu<f64>)>,
}

impl BlockLu {
    /// The factors of `m` (k × k), or `None` when it is singular: a block with more rows than
    /// columns or the other way, or a pivot at most 1e-14 of the largest of all blocks (or
    /// not finite).
    fn new(m: &Columns) -> Option<BlockLu> {
        let k = m.ncols();
        if m.rows != k {
            return None;
        }
        // Union–find over rows 0..k and columns k..2k, joined by the entries.
        let mut parent: Vec<usize> = (0..2 * k).collect();
        for (j, col) in m.cols.iter().enumerate() {
            for &(i, _) in col {
                let (a, b) = (root(&mut parent, i), root(&mut parent, k + j));
                parent[a.max(b)] = a.min(b);
            }
        }
        let mut index = vec![usize::MAX; 2 * k];
        let mut parts: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
        for node in 0..2 * k {
            let r = root(&mut parent, node);
            if index[r] == usize::MAX {
                index[r] = parts.len();
                parts.push((Vec::new(), Vec::new()));
            }
            let part = &mut parts[index[r]];
            if node < k {
                part.0.push(node);
            } else {
                part.1.push(node - k);
            }
        }
        let mut position = vec![usize::MAX; k];
        let mut blocks = Vec::with_capacity(parts.len());
        let (mut largest, mut smallest) = (0.0f64, f64::INFINITY);
        for (rows, cols) in parts {
            if rows.len() != cols.len() {
                return None;
            }
            for (r, &i) in rows.iter().enumerate() {
                position[i] = r;
            }
            let mut dense = Mat::<f64>::zeros(rows.len(), cols.len());
            for (c, &j) in cols.iter().enumerate() {
                for &(i, x) in &m.cols[j] {
                    dense[(position[i], c)] = x;
                }
            }
            let lu = dense.full_piv_lu();
            for p in lu.U().diagonal().column_vector().iter() {
                if !p.is_finite() {
                    return None;
                }
                largest = largest.max(p.abs());
                smallest = smallest.min(p.abs());
            }
            blocks.push((rows, cols, lu));
        }
        if k > 0 && smallest <= 1e-14 * largest {
            return None;
        }
        Some(BlockLu { blocks })
    }

    /// x with m x = y for the columns of `y`, whose rows are m's rows (dense, k × c).
    fn solve(&self, y: &Mat<f64>) -> Mat<f64> {
        let mut x = Mat::<f64>::zeros(y.nrows(), y.ncols());
        for (rows, cols, lu) in &self.blocks {
            let rhs = Mat::<f64>::from_fn(rows.len(), y.ncols(), |r, c| y[(rows[r], c)]);
            let part = lu.solve(&rhs);
            for (ci, &j) in cols.iter().enumerate() {
                for c in 0..y.ncols() {
                    x[(j, c)] = part[(ci, c)];
                }
            }
        }
        x
    }

    /// x with m x = y for one column y.
    fn solve_vec(&self, y: &[f64]) -> Vec<f64> {
        let column = Mat::<f64>::from_fn(y.len(), 1, |i, _| y[i]);
        let x = self.solve(&column);
        (0..y.len()).map(|i| x[(i, 0)]).collect()
    }
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The linear model at an operating point as an ODE (module docs).
pub struct Reduction {
    /// The state matrix A_r (k × k).
    pub a: Mat<f64>,
    /// The DAE's unknowns from the states: x = P ξ (n × k), multipliers and control signals
    /// included.
    pub p: Mat<f64>,
    /// V: the differential unknowns from the states, x_d = V ξ (unit columns, sparse).
    v: Columns,
    /// What the model's algebraic unknowns and the projection need, to map an input.
    algebraic: Algebraic,
    /// The number of unknowns n.
    n: usize,
}

/// The algebraic parts of the reduction (module docs), for inputs.
struct Algebraic {
    /// z₁'s columns and Z₁'s rows.
    z1: Vec<usize>,
    z1_rows: Vec<usize>,
    /// S = A_{Z₁z₁}⁻¹.
    s: Mat<f64>,
    /// A's columns z₁ over the differential rows D.
    a_dz1: Vec<Vec<(usize, f64)>>,
    /// z₂'s columns.
    z2: Vec<usize>,
    /// G = A_{Dz₂} by rows: each row's entries (index into z₂, value).
    g_rows: Columns,
    /// GᵀG, for the multipliers' least squares (module docs).
    gtg: BlockLu,
    /// WᵀEV, whose inverse maps a projected load into the states.
    e_tilde: BlockLu,
    /// W by rows: each unknown's entries (state, value).
    w_rows: Columns,
    /// E V (n × k).
    ev: Columns,
    /// The algebraic unknowns (z₁ and z₂), by unknown.
    algebraic: Vec<bool>,
    /// The differential rows D.
    d_rows: Vec<bool>,
    /// Rows Z₂ (the constraints), which an input must not drive.
    z2_rows: Vec<usize>,
    /// Per unknown: whether it is differential (has a rate).
    d_rows_of_unknowns: Vec<bool>,
}

/// An input mapped into the states: ξ̇ = A_r ξ + b u, and the unknowns x = P ξ + q u.
#[derive(Clone, Debug)]
pub struct MappedInput {
    /// The column of B_r (k).
    pub b: Vec<f64>,
    /// The unknowns' direct part (n): control signals and multipliers that follow u at once.
    pub q: Vec<f64>,
}

impl Reduction {
    /// The reduction of the linearised model at `op` (module docs), from its Jacobians in the
    /// model's sparse pattern.
    pub fn new<M: Model>(op: &OperatingPoint<M>) -> Result<Self, Error> {
        let (pattern, fy, fp) = op.jacobian_values();
        let a = Columns::from_pattern(pattern, |k| fy[k]);
        let e = Columns::from_pattern(pattern, |k| fp[k]);
        Self::sparse(a, e)
    }

    /// The reduction of E ẋ + A x = B u given dense (module docs).
    pub fn of(a: &Mat<f64>, e: &Mat<f64>) -> Result<Self, Error> {
        Self::sparse(Columns::from_dense(a), Columns::from_dense(e))
    }

    fn sparse(a: Columns, e: Columns) -> Result<Self, Error> {
        let n = a.rows;
        let (mut d_col, mut d_row) = (vec![false; n], vec![false; n]);
        for (j, col) in e.cols.iter().enumerate() {
            for &(i, _) in col {
                d_col[j] = true;
                d_row[i] = true;
            }
        }
        let a_rows = a.transpose();
        // Z₁: algebraic rows with algebraic unknowns; z₁ the unknowns they hold.
        let is_z1_row: Vec<bool> = (0..n)
            .map(|i| !d_row[i] && a_rows.cols[i].iter().any(|&(j, _)| !d_col[j]))
            .collect();
        let is_z1: Vec<bool> = (0..n)
            .map(|j| !d_col[j] && a.cols[j].iter().any(|&(i, _)| is_z1_row[i]))
            .collect();
        let z1_rows: Vec<usize> = (0..n).filter(|&i| is_z1_row[i]).collect();
        let z1: Vec<usize> = (0..n).filter(|&j| is_z1[j]).collect();
        let z2: Vec<usize> = (0..n).filter(|&j| !d_col[j] && !is_z1[j]).collect();
        let z2_rows: Vec<usize> = (0..n).filter(|&i| !d_row[i] && !is_z1_row[i]).collect();
        if z1.len() != z1_rows.len() {
            return Err(Error::new(format!(
                "the linearised model has {} algebraic equations in {} algebraic unknowns besides its constraints: it is not a DAE of index two in Gear–Gupta–Leimkuhler form",
                z1_rows.len(),
                z1.len()
            )));
        }
        let mut z1_row_at = vec![usize::MAX; n];
        for (r, &i) in z1_rows.iter().enumerate() {
            z1_row_at[i] = r;
        }
        let s = {
            let mut block = Mat::<f64>::zeros(z1.len(), z1.len());
            for (c, &j) in z1.iter().enumerate() {
                for &(i, x) in &a.cols[j] {
                    if is_z1_row[i] {
                        block[(z1_row_at[i], c)] = x;
                    }
                }
            }
            let inverse = block.full_piv_lu().inverse();
            if inverse
                .col_iter()
                .flat_map(|c| c.iter())
                .any(|x| !x.is_finite())
            {
                return Err(Error::new(
                    "the linearised model's algebraic equations (bearings' control signals) are singular",
                ));
            }
            inverse
        };
        // V: null(C) over the differential unknowns, C = A_{Z₂d}.
        let constraints = a_rows.restricted(&z2_rows, &d_col);
        let v = blocks_null(n, &constraints, &d_col, false)?;
        // W: null(Gᵀ) over the differential rows, G = A_{Dz₂}: the same with rows and columns
        // exchanged.
        let g = a.restricted(&z2, &d_row);
        let w = blocks_null(n, &g, &d_row, true)?;
        if v.ncols() != w.ncols() {
            return Err(Error::new(format!(
                "the linearised model has {} constraints but {} multipliers that act on its motion: it is not a DAE of index two in Gear–Gupta–Leimkuhler form",
                n - v.ncols() - z1.len() - z2.len(),
                n - w.ncols() - z1.len() - z2.len()
            )));
        }
        let k = v.ncols();
        let ev = e.mul_rows(&v, None);
        // Ā V = A_{Dd} V − A_{Dz₁} S (A_{Z₁d} V).
        let a_dz1 = a.restricted(&z1, &d_row);
        let s_t = if z1.is_empty() {
            Mat::<f64>::zeros(0, k)
        } else {
            let mut t = Mat::<f64>::zeros(z1.len(), k);
            for (c, col) in v.cols.iter().enumerate() {
                for &(j, y) in col {
                    for &(i, x) in &a.cols[j] {
                        if is_z1_row[i] {
                            t[(z1_row_at[i], c)] += x * y;
                        }
                    }
                }
            }
            &s * &t
        };
        let av = {
            let mut av = a.mul_rows(&v, Some(&d_row));
            if !z1.is_empty() {
                let mut acc = Accumulator::new(n);
                for (c, col) in av.cols.iter_mut().enumerate() {
                    for &(i, x) in col.iter() {
                        acc.add(i, x);
                    }
                    for (r, column) in a_dz1.iter().enumerate() {
                        let coefficient = s_t[(r, c)];
                        if coefficient != 0.0 {
                            for &(i, x) in column {
                                acc.add(i, -x * coefficient);
                            }
                        }
                    }
                    *col = acc.take();
                }
            }
            av
        };
        // Wᵀ X for a sparse X, through W's rows.
        let w_rows = w.transpose();
        let project = |x: &Columns| -> Columns {
            let mut acc = Accumulator::new(k);
            let cols = x
                .cols
                .iter()
                .map(|col| {
                    for &(i, y) in col {
                        for &(r, w) in &w_rows.cols[i] {
                            acc.add(r, w * y);
                        }
                    }
                    acc.take()
                })
                .collect();
            Columns { rows: k, cols }
        };
        let e_tilde = BlockLu::new(&project(&ev)).ok_or_else(|| {
            Error::new(
                "the linearised model's reduced mass matrix is singular: a motion with neither mass nor stiffness (a massless degree of freedom), or constraints whose multipliers do not act on it (not index two)",
            )
        })?;
        let a_r = {
            let wav = project(&av);
            let mut dense = Mat::<f64>::zeros(k, k);
            for (c, col) in wav.cols.iter().enumerate() {
                for &(r, x) in col {
                    dense[(r, c)] = x;
                }
            }
            let mut a_r = e_tilde.solve(&dense);
            for c in 0..k {
                for r in 0..k {
                    a_r[(r, c)] = -a_r[(r, c)];
                }
            }
            a_r
        };
        // The multipliers by least squares on G z₂ = −(E V ξ̇ + Ā V ξ): z₂ = −(GᵀG)⁻¹Gᵀ(...),
        // G of full column rank.
        let g_rows = Columns {
            rows: n,
            cols: {
                let mut rows = vec![Vec::new(); n];
                for (c, col) in g.iter().enumerate() {
                    for &(i, x) in col {
                        rows[i].push((c, x));
                    }
                }
                rows
            },
        };
        let gtg = {
            let mut acc = Accumulator::new(z2.len());
            let cols = g
                .iter()
                .map(|col| {
                    for &(i, x) in col {
                        for &(b, y) in &g_rows.cols[i] {
                            acc.add(b, x * y);
                        }
                    }
                    acc.take()
                })
                .collect();
            BlockLu::new(&Columns {
                rows: z2.len(),
                cols,
            })
            .ok_or_else(|| dependent(true))?
        };
        // P: x_d = V ξ, z₁ = −S A_{Z₁d} V ξ, z₂ from the rows E V A_r + Ā V.
        let mut p = Mat::<f64>::zeros(n, k);
        for (c, col) in v.cols.iter().enumerate() {
            for &(i, x) in col {
                p[(i, c)] = x;
            }
        }
        for (r, &j) in z1.iter().enumerate() {
            for c in 0..k {
                p[(j, c)] = -s_t[(r, c)];
            }
        }
        if !z2.is_empty() {
            // Gᵀ(E V A_r + Ā V), z₂ × k: Gᵀ E V is sparse, so its product with A_r costs its
            // entries times k.
            let gt = |x: &[(usize, f64)], out: &mut Accumulator| {
                for &(i, y) in x {
                    for &(b, g) in &g_rows.cols[i] {
                        out.add(b, g * y);
                    }
                }
            };
            let mut acc = Accumulator::new(z2.len());
            let mut rows = Mat::<f64>::zeros(z2.len(), k);
            for (c, col) in ev.cols.iter().enumerate() {
                gt(col, &mut acc);
                for (b, x) in acc.take() {
                    for j in 0..k {
                        rows[(b, j)] += x * a_r[(c, j)];
                    }
                }
            }
            for (c, col) in av.cols.iter().enumerate() {
                gt(col, &mut acc);
                for (b, x) in acc.take() {
                    rows[(b, c)] += x;
                }
            }
            let z2_of = gtg.solve(&rows);
            for (b, &j) in z2.iter().enumerate() {
                for c in 0..k {
                    p[(j, c)] = -z2_of[(b, c)];
                }
            }
        }
        let mut algebraic = vec![false; n];
        for &j in z1.iter().chain(&z2) {
            algebraic[j] = true;
        }
        Ok(Reduction {
            a: a_r,
            p,
            v,
            algebraic: Algebraic {
                z1,
                z1_rows,
                s,
                a_dz1,
                z2,
                g_rows,
                gtg,
                e_tilde,
                w_rows,
                ev,
                algebraic,
                d_rows: d_row,
                z2_rows,
                d_rows_of_unknowns: d_col,
            },
            n,
        })
    }

    /// The number of states k.
    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// The number of unknowns n.
    pub fn unknowns(&self) -> usize {
        self.n
    }

    /// State `j`'s share of each unknown: the squares of its column of V (a unit vector), as
    /// (unknown, share) for the unknowns it moves.
    pub fn basis(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.v.col(j).iter().map(|&(i, x)| (i, x * x))
    }

    /// Whether unknown `i` is algebraic (a multiplier or a control signal).
    pub fn algebraic(&self, i: usize) -> bool {
        self.algebraic.algebraic[i]
    }

    /// A full-space load `b` (a column of B in E ẋ + A x = B u: −∂F̃/∂u) mapped into the
    /// states. An error if it drives a constraint (an input that prescribes motion).
    pub fn map_input(&self, b: &[f64]) -> Result<MappedInput, Error> {
        let alg = &self.algebraic;
        if alg.z2_rows.iter().any(|&i| b[i] != 0.0) {
            return Err(Error::new(
                "an input drives a constraint equation (a prescribed motion), which a state space of forces cannot hold",
            ));
        }
        // B̄ = B_D − A_{Dz₁} S B_{Z₁}.
        let b_z1: Vec<f64> = alg.z1_rows.iter().map(|&i| b[i]).collect();
        let s_bz1: Vec<f64> = (0..alg.z1.len())
            .map(|r| (0..alg.z1.len()).map(|c| alg.s[(r, c)] * b_z1[c]).sum())
            .collect();
        let mut b_bar: Vec<f64> = (0..self.n)
            .map(|i| if alg.d_rows[i] { b[i] } else { 0.0 })
            .collect();
        for (column, s) in alg.a_dz1.iter().zip(&s_bz1) {
            for &(i, x) in column {
                b_bar[i] -= x * s;
            }
        }
        let k = self.states();
        let mut projected = vec![0.0; k];
        for (i, x) in b_bar.iter().enumerate() {
            for &(r, w) in &alg.w_rows.cols[i] {
                projected[r] += w * x;
            }
        }
        let b_r = alg.e_tilde.solve_vec(&projected);
        let mut q = vec![0.0; self.n];
        for (c, &j) in alg.z1.iter().enumerate() {
            q[j] = s_bz1[c];
        }
        if !alg.z2.is_empty() {
            // z₂'s part: −(GᵀG)⁻¹Gᵀ(E V ξ̇ − B̄ u) with ξ̇ = b u.
            let mut rows: Vec<f64> = b_bar.iter().map(|x| -x).collect();
            for (c, col) in alg.ev.cols.iter().enumerate() {
                for &(i, x) in col {
                    rows[i] += x * b_r[c];
                }
            }
            let mut gt = vec![0.0; alg.z2.len()];
            for (i, x) in rows.iter().enumerate() {
                for &(b, g) in &alg.g_rows.cols[i] {
                    gt[b] += g * x;
                }
            }
            let z2 = alg.gtg.solve_vec(&gt);
            for (c, &j) in alg.z2.iter().enumerate() {
                q[j] = -z2[c];
            }
        }
        Ok(MappedInput { b: b_r, q })
    }

    /// The rates of the unknowns from the states' rates: ẋ_d = V ξ̇ (the algebraic unknowns'
    /// rates are left at zero: no equation of a model reads them).
    pub fn rates(&self, xi_dot: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        for (c, col) in self.v.cols.iter().enumerate() {
            for &(i, x) in col {
                out[i] += x * xi_dot[c];
            }
        }
        out
    }

    /// The unknowns' rates in each state's direction of motion, ẋ_d = V A_r eⱼ (n × k, column
    /// j for state j; zero on the algebraic unknowns): [`Reduction::rates`] of every column of
    /// A_r at once.
    pub fn state_rates(&self) -> Mat<f64> {
        let k = self.states();
        let pd = Mat::<f64>::from_fn(self.n, k, |i, j| {
            if self.algebraic.d_rows_of_unknowns[i] {
                self.p[(i, j)]
            } else {
                0.0
            }
        });
        &pd * &self.a
    }
}

/// A basis of the null space of a sparse set of `rows` (each its entries (column, value),
/// columns ascending, among the `active` columns), block by block (module docs), as n × k
/// columns, unit vectors zero outside `active`. `rows` must be independent: an error
/// otherwise. With `transposed`, the "rows" are G's columns and the "columns" its rows, which
/// gives null(Gᵀ) the same way.
fn blocks_null(
    n: usize,
    rows: &[Vec<(usize, f64)>],
    active: &[bool],
    transposed: bool,
) -> Result<Columns, Error> {
    // Union–find over the active columns joined by the rows that share them.
    let mut parent: Vec<usize> = (0..n).collect();
    for entries in rows {
        for w in entries.windows(2) {
            let (a, b) = (root(&mut parent, w[0].0), root(&mut parent, w[1].0));
            parent[a.max(b)] = a.min(b);
        }
    }
    // Blocks: each root's columns and rows, in the order of their first row.
    let mut block_of = vec![usize::MAX; n];
    let mut blocks: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    for (r, entries) in rows.iter().enumerate() {
        let Some(&(first, _)) = entries.first() else {
            return Err(Error::new(if transposed {
                "a multiplier of the linearised model acts on no equation of motion"
            } else {
                "a constraint of the linearised model constrains nothing (all its derivatives are zero)"
            }));
        };
        let root = root(&mut parent, first);
        if block_of[root] == usize::MAX {
            block_of[root] = blocks.len();
            blocks.push((Vec::new(), Vec::new()));
        }
        blocks[block_of[root]].1.push(r);
    }
    for j in (0..n).filter(|&j| active[j]) {
        let root = root(&mut parent, j);
        if block_of[root] != usize::MAX {
            blocks[block_of[root]].0.push(j);
        }
    }
    // The basis: columns in order of the unknown they start at.
    let mut columns: Vec<(usize, Vec<(usize, f64)>)> = Vec::new();
    for j in (0..n).filter(|&j| active[j]) {
        if block_of[root(&mut parent, j)] == usize::MAX {
            columns.push((j, vec![(j, 1.0)]));
        }
    }
    let mut position = vec![usize::MAX; n];
    for (cols, block_rows) in &blocks {
        if block_rows.len() > cols.len() {
            return Err(dependent(transposed));
        }
        for (c, &j) in cols.iter().enumerate() {
            position[j] = c;
        }
        let mut m = Mat::<f64>::zeros(block_rows.len(), cols.len());
        for (r, &row) in block_rows.iter().enumerate() {
            for &(j, x) in &rows[row] {
                m[(r, position[j])] = x;
            }
        }
        let svd = m
            .svd()
            .map_err(|_| Error::new("an SVD of a constraint block did not converge"))?;
        let sv: Vec<f64> = svd.S().column_vector().iter().copied().collect();
        let big = sv.first().copied().unwrap_or(0.0);
        if sv.iter().any(|&s| s.is_nan() || s <= 1e-12 * big) {
            return Err(dependent(transposed));
        }
        let vt = svd.V();
        for c in block_rows.len()..cols.len() {
            let entries: Vec<(usize, f64)> = cols
                .iter()
                .enumerate()
                .map(|(i, &j)| (j, vt[(i, c)]))
                .filter(|(_, x)| *x != 0.0)
                .collect();
            columns.push((cols[0], entries));
        }
    }
    columns.sort_by_key(|(first, _)| *first);
    Ok(Columns {
        rows: n,
        cols: columns.into_iter().map(|(_, entries)| entries).collect(),
    })
}

fn dependent(transposed: bool) -> Error {
    Error::new(if transposed {
        "the linearised model's multipliers are dependent (the same force applied twice): its constraints are redundant here"
    } else {
        "the linearised model's constraints are dependent at the operating point (redundant joints, or a mechanism at a singular position)"
    })
}
