//! A chain of N masses joined by springs and dampers, fixed to a wall at one end and driven
//! by a sinusoidal force at the other: a stand-in for a lumped rotor. Shared by the tests and
//! the benches (`#[path]`-included).
//!
//! Unknowns interleaved `[x₀, v₀, x₁, v₁, …]` so the Jacobian is banded:
//! `xᵢ' − vᵢ = 0`,
//! `m vᵢ' + k(xᵢ − xᵢ₋₁) + c(vᵢ − vᵢ₋₁) − k(xᵢ₊₁ − xᵢ) − c(vᵢ₊₁ − vᵢ) − fᵢ(t) = 0`
//! with `x₋₁ = v₋₁ = 0` (the wall), no neighbour beyond the last mass, and
//! `f_{N−1} = F sin(ω t)`.

use mbd_runtime::{CscPattern, Model, ModelError, ParamError};

/// The chain model.
pub struct Chain {
    /// Number of masses.
    pub n_mass: usize,
    /// Mass of each body, kg.
    pub m: f64,
    /// Spring stiffness, N/m.
    pub k: f64,
    /// Damper coefficient, N s/m.
    pub c: f64,
    /// Force amplitude, N.
    pub force: f64,
    /// Force frequency, rad/s.
    pub omega: f64,
    pattern: CscPattern,
    differential: Vec<bool>,
}

impl Chain {
    /// A chain of `n_mass` masses with the default properties.
    pub fn new(n_mass: usize) -> Self {
        let n = 2 * n_mass;
        let mut entries = Vec::new();
        for i in 0..n_mass {
            let (x, v) = (2 * i, 2 * i + 1);
            entries.push((x, x));
            entries.push((x, v));
            for j in i.saturating_sub(1)..(i + 2).min(n_mass) {
                entries.push((v, 2 * j));
                entries.push((v, 2 * j + 1));
            }
        }
        Self {
            n_mass,
            m: 1.0,
            k: 1.0e4,
            c: 1.0,
            force: 1.0,
            omega: 20.0,
            pattern: CscPattern::from_entries(n, entries).expect("valid chain pattern"),
            differential: vec![true; n],
        }
    }

    /// Coefficient of unknown `col` in equation `row` of `∂F/∂y + cj ∂F/∂y'`.
    fn entry(&self, row: usize, col: usize, cj: f64) -> f64 {
        let i = row / 2;
        let last = self.n_mass - 1;
        if row.is_multiple_of(2) {
            // x_i' - v_i
            if col == row { cj } else { -1.0 }
        } else {
            let j = col / 2;
            let neighbours = if i == last { 1.0 } else { 2.0 };
            let (kk, cc) = if j == i {
                (neighbours * self.k, neighbours * self.c)
            } else {
                (-self.k, -self.c)
            };
            if col.is_multiple_of(2) {
                kk
            } else if j == i {
                self.m * cj + cc
            } else {
                cc
            }
        }
    }
}

impl Model for Chain {
    fn n_unknowns(&self) -> usize {
        2 * self.n_mass
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let nm = self.n_mass;
        for i in 0..nm {
            let (x, v) = (y[2 * i], y[2 * i + 1]);
            let (xl, vl) = if i == 0 {
                (0.0, 0.0)
            } else {
                (y[2 * i - 2], y[2 * i - 1])
            };
            let mut f = self.k * (x - xl) + self.c * (v - vl);
            if i + 1 < nm {
                f -= self.k * (y[2 * i + 2] - x) + self.c * (y[2 * i + 3] - v);
            } else {
                f -= self.force * (self.omega * t).sin();
            }
            r[2 * i] = yp[2 * i] - v;
            r[2 * i + 1] = self.m * yp[2 * i + 1] + f;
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

    fn initial(&self, _t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        // At rest with no force at t = 0: y' = 0 solves F = 0.
        let n = self.n_unknowns();
        Ok((vec![0.0; n], vec![0.0; n]))
    }

    fn n_outputs(&self) -> usize {
        1
    }

    fn outputs(&self, _t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
        out[0] = y[2 * self.n_mass - 2];
    }

    fn unknown_names(&self) -> Vec<String> {
        (0..self.n_mass)
            .flat_map(|i| [format!("x{i}"), format!("v{i}")])
            .collect()
    }

    fn output_names(&self) -> Vec<String> {
        vec!["x_end".into()]
    }

    fn param_names(&self) -> Vec<String> {
        vec!["m".into(), "k".into(), "c".into()]
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NonFinite {
                name: name.into(),
                value,
            });
        }
        match name {
            "m" => self.m = value,
            "k" => self.k = value,
            "c" => self.c = value,
            _ => {
                return Err(ParamError::Unknown {
                    name: name.into(),
                    known: self.param_names(),
                });
            }
        }
        Ok(())
    }
}
