//! [`FiniteDifference`]: gives any model a finite-difference Jacobian, for models written by
//! hand and as a reference for symbolic Jacobians.

use std::cell::RefCell;

use crate::{CscPattern, Description, Model, ModelError, ParamError};

/// A repeatable pseudo-random sequence in [-1, 1) (a 64-bit linear congruential generator,
/// Knuth's MMIX constants): the non-trivial test states at which [`check_jacobian`] and the
/// compiled-against-interpreted tests compare, the same on every machine.
#[derive(Clone, Debug)]
pub struct Lcg(pub u64);

impl Lcg {
    /// The next value.
    #[allow(
        clippy::should_implement_trait,
        reason = "an infinite f64 stream, not an Iterator"
    )]
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Wraps a model and replaces its Jacobian by forward differences of its residual.
///
/// Column `j` of `J = ∂F/∂y + c_j ∂F/∂y'` is one directional difference:
/// `J e_j ≈ (F(t, y + δⱼ e_j, y' + c_j δⱼ e_j) − F(t, y, y')) / δⱼ` with
/// `δⱼ = √ε · max(|yⱼ|, |y'ⱼ|/c_j, sⱼ)` (`sⱼ` a typical magnitude of `yⱼ`, default 1).
/// Columns that share no row of the pattern are perturbed together (greedy column
/// grouping, Curtis–Powell–Reid), so a banded Jacobian costs `bandwidth + 1` residuals.
/// With [`FiniteDifference::dense`] the pattern is full and every column costs a residual.
///
/// Every other [`Model`] method is forwarded to the wrapped model.
#[derive(Debug)]
pub struct FiniteDifference<M> {
    inner: M,
    pattern: CscPattern,
    groups: Vec<Vec<usize>>,
    scale: Vec<f64>,
    work: RefCell<Work>,
}

#[derive(Debug)]
struct Work {
    r0: Vec<f64>,
    r1: Vec<f64>,
    y: Vec<f64>,
    yp: Vec<f64>,
    inc: Vec<f64>,
}

impl<M: Model> FiniteDifference<M> {
    /// Finite differences over the wrapped model's own pattern.
    pub fn new(inner: M) -> Self {
        let pattern = inner.pattern().clone();
        Self::with_pattern(inner, pattern)
    }

    /// Finite differences over a full `n × n` pattern.
    pub fn dense(inner: M) -> Self {
        let n = inner.n_unknowns();
        Self::with_pattern(inner, CscPattern::dense(n))
    }

    /// Finite differences over a given pattern (it must contain every non-zero of `J`).
    pub fn with_pattern(inner: M, pattern: CscPattern) -> Self {
        let n = inner.n_unknowns();
        let groups = group_columns(&pattern);
        Self {
            inner,
            pattern,
            groups,
            scale: vec![1.0; n],
            work: RefCell::new(Work {
                r0: vec![0.0; n],
                r1: vec![0.0; n],
                y: vec![0.0; n],
                yp: vec![0.0; n],
                inc: vec![0.0; n],
            }),
        }
    }

    /// Typical magnitudes `sⱼ` of the unknowns (floors of the perturbation size).
    pub fn with_scale(mut self, scale: Vec<f64>) -> Self {
        assert_eq!(
            scale.len(),
            self.inner.n_unknowns(),
            "one scale per unknown"
        );
        self.scale = scale;
        self
    }

    /// The number of residual evaluations per Jacobian (column groups).
    pub fn n_groups(&self) -> usize {
        self.groups.len()
    }

    /// The wrapped model.
    pub fn inner(&self) -> &M {
        &self.inner
    }

    /// Gives the wrapped model back.
    pub fn into_inner(self) -> M {
        self.inner
    }
}

/// Greedy grouping of structurally orthogonal columns.
fn group_columns(p: &CscPattern) -> Vec<Vec<usize>> {
    let n_rows = p.n_rows();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut used: Vec<Vec<bool>> = Vec::new();
    for j in 0..p.n_cols() {
        let rows = &p.row_idx()[p.col_range(j)];
        let slot = used.iter().position(|u| rows.iter().all(|&r| !u[r]));
        let g = match slot {
            Some(g) => g,
            None => {
                groups.push(Vec::new());
                used.push(vec![false; n_rows]);
                groups.len() - 1
            }
        };
        groups[g].push(j);
        for &r in rows {
            used[g][r] = true;
        }
    }
    groups
}

impl<M: Model> Model for FiniteDifference<M> {
    fn n_unknowns(&self) -> usize {
        self.inner.n_unknowns()
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        self.inner.residual(t, y, yp, r)
    }

    fn pattern(&self) -> &CscPattern {
        &self.pattern
    }

    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        let mut work = self.work.borrow_mut();
        let Work {
            r0,
            r1,
            y: yw,
            yp: ypw,
            inc,
        } = &mut *work;
        self.inner.residual(t, y, yp, r0);
        yw.copy_from_slice(y);
        ypw.copy_from_slice(yp);
        let srur = f64::EPSILON.sqrt();
        for group in &self.groups {
            for &j in group {
                let mut d = y[j].abs().max(self.scale[j]);
                if cj > 0.0 {
                    d = d.max(yp[j].abs() / cj);
                }
                let d = srur * d;
                // Make the increment exactly representable in y + d.
                let d = (y[j] + d) - y[j];
                inc[j] = d;
                yw[j] = y[j] + d;
                ypw[j] = yp[j] + cj * d;
            }
            self.inner.residual(t, yw, ypw, r1);
            for &j in group {
                for k in self.pattern.col_range(j) {
                    let i = self.pattern.row_idx()[k];
                    values[k] = (r1[i] - r0[i]) / inc[j];
                }
                yw[j] = y[j];
                ypw[j] = yp[j];
            }
        }
    }

    fn differential(&self) -> &[bool] {
        self.inner.differential()
    }

    fn norm_groups(&self) -> Vec<std::ops::Range<usize>> {
        self.inner.norm_groups()
    }

    fn kinematic_pairs(&self) -> Vec<(usize, usize)> {
        self.inner.kinematic_pairs()
    }

    fn frame_names(&self) -> Vec<String> {
        self.inner.frame_names()
    }

    fn frame_motion(&self, t: f64, motion: &mut [f64]) {
        self.inner.frame_motion(t, motion)
    }

    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        self.inner.initial(t0)
    }

    fn n_roots(&self) -> usize {
        self.inner.n_roots()
    }

    fn roots(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.inner.roots(t, y, yp, out)
    }

    fn root_names(&self) -> Vec<String> {
        self.inner.root_names()
    }

    fn n_outputs(&self) -> usize {
        self.inner.n_outputs()
    }

    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.inner.outputs(t, y, yp, out)
    }

    fn unknown_names(&self) -> Vec<String> {
        self.inner.unknown_names()
    }

    fn output_names(&self) -> Vec<String> {
        self.inner.output_names()
    }

    fn param_names(&self) -> Vec<String> {
        self.inner.param_names()
    }

    /// The wrapped model's: the unknowns are the same.
    fn description(&self) -> Option<&Description> {
        self.inner.description()
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        self.inner.set_param(name, value)
    }

    fn set_params(&mut self, values: &[(&str, f64)]) -> Result<(), ParamError> {
        self.inner.set_params(values)
    }

    fn switch_unbalances(&mut self, on: bool) -> bool {
        self.inner.switch_unbalances(on)
    }

    fn culprit(&self, t: f64, y: &[f64], yp: &[f64]) -> Option<String> {
        self.inner.culprit(t, y, yp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tridiagonal_pattern_needs_three_groups() {
        let n = 10;
        let entries = (0..n).flat_map(|i| {
            let mut v = vec![(i, i)];
            if i > 0 {
                v.push((i - 1, i));
                v.push((i, i - 1));
            }
            v
        });
        let p = CscPattern::from_entries(n, entries).unwrap();
        let groups = group_columns(&p);
        assert_eq!(groups.len(), 3);
        assert_eq!(group_columns(&CscPattern::dense(4)).len(), 4);
    }
}

/// The ratio of [`check_jacobian`]'s second step to its first.
const LARGE_STEP: f64 = 30.0;

/// How a model's Jacobian compares with central differences of its residual
/// ([`check_jacobian`]).
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianCheck {
    /// The largest (|J_ij − D_ij| − r_ij)⁺ / s_j over all entries, with D_ij from the step the
    /// entry is judged by (see [`check_jacobian`]), s_j the largest |D_ij| or |J_ij| of column
    /// j at the first step (so each column is compared at its own scale), and
    /// r_ij = 3 max(10 ε max|F_i(y ± h_j e_j)|, 2 ρ_i) / h_j the differences' own round-off
    /// (large where a residual row is large or noisy and the step small), ρ_i the change of
    /// F_i measured between (y, y') and points an ulp away.
    pub error: f64,
    /// Where it occurs (row, column).
    pub at: (usize, usize),
    /// Entries the differences find (|D_ij| > `tiny` s_j) that the pattern lacks.
    pub missing: Vec<(usize, usize, f64)>,
}

/// Compares `m`'s Jacobian `J = ∂F/∂y + c_j ∂F/∂y'` at (t, y, y') with central differences
/// along each unknown and its rate together,
/// `D_h e_j = (F(y + h e_j, y' + c_j h e_j) − F(y − h e_j, y' − c_j h e_j)) / (2h)`,
/// extrapolated (Richardson) to D = (4 D_{h/2} − D_h)/3, whose error is O(h⁴): the steps
/// `h_j`, chosen by the caller for the unknowns' scales, can then be large enough to keep the
/// differences' round-off small where the residual is nearly singular (a magnetic bearing's
/// gap).
///
/// Each column is differenced twice, with steps `h_j` and 30 `h_j`. An entry is judged by the
/// large step where the two agree within their round-off bounds (its truncation is then
/// below them, and its round-off is 30 times smaller), by the small step where they do not
/// (a residual strongly nonlinear at the large step's scale: a bearing's gap). The large step
/// is what makes small columns of noisy rows checkable: a quaternion column of a stiffly
/// connected body, along which the elastic forces barely change, against rows that sum
/// forces of 1e4 N with a round-off of 1e-8 N. A test reference, not for integration: it
/// costs 8n + 5 residuals.
pub fn check_jacobian<M: Model + ?Sized>(
    m: &M,
    t: f64,
    y: &[f64],
    yp: &[f64],
    cj: f64,
    h: &[f64],
    tiny: f64,
) -> JacobianCheck {
    let n = m.n_unknowns();
    let pattern = m.pattern();
    let mut values = vec![0.0; pattern.nnz()];
    m.jacobian(t, y, yp, cj, &mut values);
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    // The residual's own round-off per row, measured: F at a few points an ulp from (y, y'),
    // as far as y ± h e_j rounds. A row that sums large terms (a stiff element's k times a
    // difference of positions) is far noisier than ε |F_i| says.
    let mut base = vec![0.0; n];
    m.residual(t, y, yp, &mut base);
    let mut jitter = vec![0.0_f64; n];
    // Factor 1 − ε, 1 or 1 + ε for entry i in sample k, scattered by a multiplicative hash.
    let ulps = |i: usize, k: u64| {
        let bits = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (k * 7 + 3);
        1.0 + f64::EPSILON * ((bits % 3) as f64 - 1.0)
    };
    for sample in 0..4u64 {
        let y1: Vec<f64> = (0..n).map(|i| y[i] * ulps(i, sample)).collect();
        let p1: Vec<f64> = (0..n).map(|i| yp[i] * ulps(i + n, sample)).collect();
        m.residual(t, &y1, &p1, &mut rp);
        for (j, (a, b)) in jitter.iter_mut().zip(rp.iter().zip(&base)) {
            *j = j.max((a - b).abs());
        }
    }
    let mut check = JacobianCheck {
        error: 0.0,
        at: (0, 0),
        missing: Vec::new(),
    };
    let mut difference = |col: usize, h: f64, size: &mut [f64]| -> Vec<f64> {
        let (mut y1, mut y2, mut p1, mut p2) = (y.to_vec(), y.to_vec(), yp.to_vec(), yp.to_vec());
        y1[col] += h;
        y2[col] -= h;
        p1[col] += cj * h;
        p2[col] -= cj * h;
        m.residual(t, &y1, &p1, &mut rp);
        m.residual(t, &y2, &p2, &mut rm);
        for (s, (a, b)) in size.iter_mut().zip(rp.iter().zip(&rm)) {
            *s = s.max(a.abs() + b.abs());
        }
        (0..n).map(|i| (rp[i] - rm[i]) / (2.0 * h)).collect()
    };
    let mut size = vec![0.0; n];
    for (col, &step) in h.iter().enumerate().take(n) {
        let mut j = vec![0.0; n];
        for k in pattern.col_range(col) {
            j[pattern.row_idx()[k]] = values[k];
        }
        // Two extrapolations, with steps h_j and LARGE_STEP h_j, and their noise bounds.
        let mut d = [vec![0.0; n], vec![0.0; n]];
        let mut noise = [vec![0.0; n], vec![0.0; n]];
        for (k, step) in [step, LARGE_STEP * step].into_iter().enumerate() {
            size.fill(0.0);
            let coarse = difference(col, step, &mut size);
            let fine = difference(col, 0.5 * step, &mut size);
            for row in 0..n {
                d[k][row] = (4.0 * fine[row] - coarse[row]) / 3.0;
                // The extrapolation's round-off: (4/3)/(h/2) + (1/3)/h = 3/h times the
                // residual's, taken as the larger of 10 ε |F| and twice the measured jitter.
                noise[k][row] =
                    (10.0 * f64::EPSILON * size[row]).max(2.0 * jitter[row]) * 3.0 / step;
            }
        }
        let scale = d[0]
            .iter()
            .chain(&j)
            .fold(f64::MIN_POSITIVE, |a, x| a.max(x.abs()));
        for row in 0..n {
            if pattern.find(row, col).is_none() && d[0][row].abs() > tiny * scale + noise[0][row] {
                check.missing.push((row, col, d[0][row]));
            }
            // The large step where it agrees with the small one within their noise (its
            // truncation is then below that), the small one where it does not.
            let k = usize::from((d[0][row] - d[1][row]).abs() <= noise[0][row] + noise[1][row]);
            let e = ((j[row] - d[k][row]).abs() - noise[k][row]).max(0.0) / scale;
            if e > check.error {
                check.error = e;
                check.at = (row, col);
            }
        }
    }
    check
}
