//! A chain of nodes with 6 coordinates each whose neighbours are coupled by full 6×6
//! stiffness and damping blocks, like the beam elements of a lumped rotor: it gives the
//! sparse LU dense blocks (the supernodal path of faer) instead of a thin band.
//!
//! Unknowns `[q_i (6), w_i (6)]` per node: `q_i' − w_i = 0`,
//! `w_i' + Σ_j K_ij (q_j + c w_j) − f_i(t) = 0`, with `K = L ⊗ K₀` (`L` the chain's
//! Laplacian, fixed at node 0, free at the last node), `K₀[a][b] = k ρ^|a−b|` (positive
//! definite for |ρ| < 1) and `f = sin(20 t)` on the first coordinate of the last node.

use mbd_runtime::{CscPattern, Model, ModelError, ParamError};

/// The block chain.
pub struct BlockChain {
    /// Number of nodes.
    pub n_node: usize,
    k0: [[f64; 6]; 6],
    c: f64,
    pattern: CscPattern,
    differential: Vec<bool>,
}

impl BlockChain {
    /// `n_node` nodes, k = 1e4, ρ = 0.5, c = 1e-3.
    pub fn new(n_node: usize) -> Self {
        let mut k0 = [[0.0; 6]; 6];
        for (a, row) in k0.iter_mut().enumerate() {
            for (b, v) in row.iter_mut().enumerate() {
                *v = 1e4 * 0.5f64.powi((a as i32 - b as i32).abs());
            }
        }
        let n = 12 * n_node;
        let mut entries = Vec::new();
        for i in 0..n_node {
            for a in 0..6 {
                let (q, w) = (12 * i + a, 12 * i + 6 + a);
                entries.push((q, q));
                entries.push((q, w));
                for j in i.saturating_sub(1)..(i + 2).min(n_node) {
                    for b in 0..6 {
                        entries.push((w, 12 * j + b));
                        entries.push((w, 12 * j + 6 + b));
                    }
                }
            }
        }
        Self {
            n_node,
            k0,
            c: 1e-3,
            pattern: CscPattern::from_entries(n, entries).expect("valid pattern"),
            differential: vec![true; n],
        }
    }

    /// Laplacian weight of node pair (i, j).
    fn l(&self, i: usize, j: usize) -> f64 {
        if i == j {
            if i + 1 == self.n_node { 1.0 } else { 2.0 }
        } else {
            -1.0
        }
    }

    fn entry(&self, row: usize, col: usize, cj: f64) -> f64 {
        let (i, ra) = (row / 12, row % 12);
        let (j, cb) = (col / 12, col % 12);
        if ra < 6 {
            // q_i' − w_i
            if col == row { cj } else { -1.0 }
        } else {
            let (a, b) = (ra - 6, cb % 6);
            let k = self.l(i, j) * self.k0[a][b];
            if cb < 6 {
                k
            } else if col == row {
                cj + self.c * k
            } else {
                self.c * k
            }
        }
    }
}

impl Model for BlockChain {
    fn n_unknowns(&self) -> usize {
        12 * self.n_node
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        for i in 0..self.n_node {
            for a in 0..6 {
                let (q, w) = (12 * i + a, 12 * i + 6 + a);
                r[q] = yp[q] - y[w];
                let mut f = yp[w];
                for j in i.saturating_sub(1)..(i + 2).min(self.n_node) {
                    let l = self.l(i, j);
                    for b in 0..6 {
                        let k = l * self.k0[a][b];
                        f += k * (y[12 * j + b] + self.c * y[12 * j + 6 + b]);
                    }
                }
                if i + 1 == self.n_node && a == 0 {
                    f -= (20.0 * t).sin();
                }
                r[w] = f;
            }
        }
    }

    fn pattern(&self) -> &CscPattern {
        &self.pattern
    }

    fn jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], cj: f64, values: &mut [f64]) {
        for col in 0..self.pattern.n_cols() {
            for k in self.pattern.col_range(col) {
                values[k] = self.entry(self.pattern.row_idx()[k], col, cj);
            }
        }
    }

    fn differential(&self) -> &[bool] {
        &self.differential
    }

    /// Each `q_i' − w_i = 0` row defines its `w_i`.
    fn kinematic_pairs(&self) -> Vec<(usize, usize)> {
        (0..self.n_node)
            .flat_map(|i| (12 * i..12 * i + 6).map(|q| (q, q + 6)))
            .collect()
    }

    fn initial(&self, _t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let n = self.n_unknowns();
        Ok((vec![0.0; n], vec![0.0; n]))
    }

    fn n_outputs(&self) -> usize {
        1
    }

    fn outputs(&self, _t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
        out[0] = y[12 * (self.n_node - 1)];
    }

    fn unknown_names(&self) -> Vec<String> {
        (0..self.n_unknowns()).map(|i| format!("u{i}")).collect()
    }

    fn output_names(&self) -> Vec<String> {
        vec!["q_end".into()]
    }

    fn param_names(&self) -> Vec<String> {
        vec![]
    }

    fn set_param(&mut self, name: &str, _value: f64) -> Result<(), ParamError> {
        Err(ParamError::Unknown {
            name: name.into(),
            known: vec![],
        })
    }
}
