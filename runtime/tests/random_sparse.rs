//! Property test: on random sparse linear DAEs `D y' + K y = 0` (unsymmetric pattern,
//! diagonally dominant K, D = diag(1 or 0) so some unknowns are algebraic) the dense and the
//! sparse LU give the same solution: the sparse path (COLAMD ordering, pivoting, CSC
//! scatter) introduces nothing but round-off.

use mbd_runtime::{
    CscPattern, Integrator, Model, ModelError, Options, ParamError, Solution, SolverChoice,
};
use proptest::prelude::*;

struct Linear {
    n: usize,
    /// Dense K, row-major (small n).
    k: Vec<f64>,
    /// Algebraic rows: `K y = 0` rows without y' (index 1 thanks to diagonal dominance).
    algebraic: Vec<bool>,
    differential: Vec<bool>,
    pattern: CscPattern,
    y0: Vec<f64>,
}

impl Linear {
    fn new(n: usize, entries: &[(usize, usize, f64)], algebraic: Vec<bool>) -> Self {
        let mut k = vec![0.0; n * n];
        for &(i, j, v) in entries {
            if i != j {
                k[i * n + j] = v;
            }
        }
        // Diagonal dominance: K_ii = 1 + Σ_j |K_ij|.
        for i in 0..n {
            let s: f64 = (0..n).filter(|&j| j != i).map(|j| k[i * n + j].abs()).sum();
            k[i * n + i] = 1.0 + s;
        }
        let nz = (0..n).flat_map(|i| (0..n).map(move |j| (i, j)));
        let pattern =
            CscPattern::from_entries(n, nz.filter(|&(i, j)| k[i * n + j] != 0.0 || i == j))
                .unwrap();
        let differential = algebraic.iter().map(|a| !a).collect();
        let mut this = Self {
            n,
            k,
            algebraic,
            differential,
            pattern,
            y0: vec![0.0; n],
        };
        // Consistent start: differential y0 = 1 + i/n; algebraic ones solve their rows.
        this.y0 = this.consistent();
        this
    }

    /// y with differential entries 1 + i/n and algebraic entries from their rows (Gauss–Seidel,
    /// convergent by diagonal dominance).
    fn consistent(&self) -> Vec<f64> {
        let n = self.n;
        let mut y: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 / n as f64).collect();
        for _ in 0..200 {
            for i in (0..n).filter(|&i| self.algebraic[i]) {
                let s: f64 = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| self.k[i * n + j] * y[j])
                    .sum();
                y[i] = -s / self.k[i * n + i];
            }
        }
        y
    }

    fn ky(&self, y: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..self.n).map(|j| self.k[i * self.n + j] * y[j]).sum();
        }
    }
}

impl Model for Linear {
    fn n_unknowns(&self) -> usize {
        self.n
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        self.ky(y, r);
        for i in 0..self.n {
            if !self.algebraic[i] {
                r[i] += yp[i];
            }
        }
    }
    fn pattern(&self) -> &CscPattern {
        &self.pattern
    }
    fn jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], cj: f64, values: &mut [f64]) {
        for j in 0..self.n {
            for k in self.pattern.col_range(j) {
                let i = self.pattern.row_idx()[k];
                let d = if i == j && !self.algebraic[i] {
                    cj
                } else {
                    0.0
                };
                values[k] = self.k[i * self.n + j] + d;
            }
        }
    }
    fn differential(&self) -> &[bool] {
        &self.differential
    }
    fn initial(&self, _t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let mut yp = vec![0.0; self.n];
        self.ky(&self.y0, &mut yp);
        for (i, v) in yp.iter_mut().enumerate() {
            *v = if self.algebraic[i] { 0.0 } else { -*v };
        }
        // Algebraic y': not needed by the residual; 0 is as good as any.
        Ok((self.y0.clone(), yp))
    }
    fn n_outputs(&self) -> usize {
        0
    }
    fn outputs(&self, _t: f64, _y: &[f64], _yp: &[f64], _out: &mut [f64]) {}
    fn unknown_names(&self) -> Vec<String> {
        (0..self.n).map(|i| format!("y{i}")).collect()
    }
    fn output_names(&self) -> Vec<String> {
        vec![]
    }
    fn param_names(&self) -> Vec<String> {
        vec![]
    }
    fn set_param(&mut self, name: &str, _: f64) -> Result<(), ParamError> {
        Err(ParamError::Unknown {
            name: name.into(),
            known: vec![],
        })
    }
}

fn solve(model: Linear, solver: SolverChoice) -> (Solution, mbd_runtime::Statistics) {
    let options = Options {
        solver,
        ..Options::with_tolerances(1e-8, 1e-10)
    };
    let mut sol = Solution::new();
    let mut integrator = Integrator::new(model, 0.0, options).unwrap();
    integrator.run(&[0.25, 0.5, 1.0], &mut sol, None).unwrap();
    (sol, integrator.stats())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn dense_and_sparse_agree_on_random_sparse_systems(
        n in 2usize..25,
        raw in prop::collection::vec((0usize..25, 0usize..25, -1.0f64..1.0), 0..60),
        alg in prop::collection::vec(any::<bool>(), 25),
    ) {
        let entries: Vec<_> = raw.into_iter().filter(|&(i, j, _)| i < n && j < n).collect();
        let mut algebraic: Vec<bool> = alg[..n].to_vec();
        algebraic[0] = false; // at least one differential unknown
        let (dense, ds) = solve(Linear::new(n, &entries, algebraic.clone()), SolverChoice::Dense);
        let (sparse, ss) = solve(Linear::new(n, &entries, algebraic), SolverChoice::Sparse);
        // The two LUs agree to round-off (1e-16 on these matrices), but round-off can tip a
        // discrete decision (one more Newton iteration, accepting or rejecting a step), and
        // a modified-Newton iterate differs from the next by up to the Newton tolerance
        // (0.33 in the weighted norm). So the runs agree to the tolerance, not to round-off:
        // within 100 rtol.
        for (a, b) in dense.y.iter().flatten().zip(sparse.y.iter().flatten()) {
            prop_assert!((a - b).abs() <= 1e-6 * (1.0 + a.abs()), "{a} vs {b}: {ds:?} {ss:?}");
        }
    }
}
