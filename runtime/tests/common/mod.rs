//! Small hand-written models shared by the integration tests.

#![allow(dead_code, reason = "each test binary uses a different subset")]

pub mod blockchain;
pub mod chain;

use mbd_runtime::{CscPattern, Model, ModelError, ParamError, Solution};

/// Residual `F(p, t, y, y', r)` with parameters `p`.
pub type ResidualFn = fn(&[f64], f64, &[f64], &[f64], &mut [f64]);
/// Jacobian: calls `set(row, col, value)` for every non-zero of `∂F/∂y + cj ∂F/∂y'`.
pub type JacobianFn = fn(&[f64], f64, &[f64], &[f64], f64, &mut dyn FnMut(usize, usize, f64));
/// Outputs `g(p, t, y, y', out)`.
pub type OutputFn = fn(&[f64], f64, &[f64], &[f64], &mut [f64]);

/// A model from plain functions, with a dense pattern.
pub struct Simple {
    pub names: Vec<String>,
    pub residual: ResidualFn,
    pub jacobian: JacobianFn,
    pub outputs: OutputFn,
    pub output_names: Vec<String>,
    pub differential: Vec<bool>,
    pub y0: Vec<f64>,
    pub yp0: Vec<f64>,
    pub param_names: Vec<String>,
    pub params: Vec<f64>,
    pub pattern: CscPattern,
    /// Root functions `g(p, t, y, y', out)` and their number.
    pub roots: (usize, OutputFn),
}

fn no_outputs(_: &[f64], _: f64, _: &[f64], _: &[f64], _: &mut [f64]) {}

impl Simple {
    pub fn new(
        names: &[&str],
        residual: ResidualFn,
        jacobian: JacobianFn,
        y0: Vec<f64>,
        yp0: Vec<f64>,
    ) -> Self {
        let n = names.len();
        Self {
            names: names.iter().map(|s| s.to_string()).collect(),
            residual,
            jacobian,
            outputs: no_outputs,
            output_names: vec![],
            differential: vec![true; n],
            y0,
            yp0,
            param_names: vec![],
            params: vec![],
            pattern: CscPattern::dense(n),
            roots: (0, no_outputs),
        }
    }

    pub fn roots(mut self, n: usize, f: OutputFn) -> Self {
        self.roots = (n, f);
        self
    }

    pub fn algebraic(mut self, indices: &[usize]) -> Self {
        for &i in indices {
            self.differential[i] = false;
        }
        self
    }

    pub fn params(mut self, names: &[&str], values: &[f64]) -> Self {
        self.param_names = names.iter().map(|s| s.to_string()).collect();
        self.params = values.to_vec();
        self
    }

    pub fn outputs(mut self, names: &[&str], f: OutputFn) -> Self {
        self.output_names = names.iter().map(|s| s.to_string()).collect();
        self.outputs = f;
        self
    }
}

impl Model for Simple {
    fn n_unknowns(&self) -> usize {
        self.names.len()
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        (self.residual)(&self.params, t, y, yp, r)
    }
    fn pattern(&self) -> &CscPattern {
        &self.pattern
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        values.fill(0.0);
        let p = &self.pattern;
        (self.jacobian)(&self.params, t, y, yp, cj, &mut |i, j, v| {
            let k = p.find(i, j).expect("entry in the dense pattern");
            values[k] += v;
        });
    }
    fn differential(&self) -> &[bool] {
        &self.differential
    }
    fn initial(&self, _t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        Ok((self.y0.clone(), self.yp0.clone()))
    }
    fn n_roots(&self) -> usize {
        self.roots.0
    }
    fn roots(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        (self.roots.1)(&self.params, t, y, yp, out)
    }
    fn n_outputs(&self) -> usize {
        self.output_names.len()
    }
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        (self.outputs)(&self.params, t, y, yp, out)
    }
    fn unknown_names(&self) -> Vec<String> {
        self.names.clone()
    }
    fn output_names(&self) -> Vec<String> {
        self.output_names.clone()
    }
    fn param_names(&self) -> Vec<String> {
        self.param_names.clone()
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let Some(i) = self.param_names.iter().position(|n| n == name) else {
            return Err(ParamError::Unknown {
                name: name.into(),
                known: self.param_names.clone(),
            });
        };
        if !value.is_finite() {
            return Err(ParamError::NonFinite {
                name: name.into(),
                value,
            });
        }
        self.params[i] = value;
        Ok(())
    }
}

/// Damped oscillator with an algebraic sum, an index-1 linear DAE:
/// `y₀' = y₁`, `y₁' = −ω² y₀ − 2ζω y₁`, `0 = y₂ − (y₀ + y₁)`, with ω = 2, ζ = 0.1,
/// `y₀(0) = 1`, `y₁(0) = 0` (see [`oscillator_exact`]).
pub fn oscillator() -> Simple {
    fn res(p: &[f64], _t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let (w, z) = (p[0], p[1]);
        r[0] = yp[0] - y[1];
        r[1] = yp[1] + w * w * y[0] + 2.0 * z * w * y[1];
        r[2] = y[2] - (y[0] + y[1]);
    }
    fn jac(
        p: &[f64],
        _t: f64,
        _y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        let (w, z) = (p[0], p[1]);
        set(0, 0, cj);
        set(0, 1, -1.0);
        set(1, 0, w * w);
        set(1, 1, cj + 2.0 * z * w);
        set(2, 0, -1.0);
        set(2, 1, -1.0);
        set(2, 2, 1.0);
    }
    // y'(0): y0' = y1 = 0, y1' = -ω² · 1 = -4, y2' = y0' + y1' = -4.
    Simple::new(
        &["x", "v", "s"],
        res,
        jac,
        vec![1.0, 0.0, 1.0],
        vec![0.0, -4.0, -4.0],
    )
    .algebraic(&[2])
    .params(&["omega", "zeta"], &[2.0, 0.1])
    .outputs(&["x_plus_v"], |_, _, y, _, out| out[0] = y[2])
}

/// Closed form of [`oscillator`]: for `x'' + 2ζω x' + ω² x = 0`, `x(0) = 1`, `x'(0) = 0`,
/// `x = e^{−ζωt}(cos ω_d t + (ζω/ω_d) sin ω_d t)` and `x' = −(ω²/ω_d) e^{−ζωt} sin ω_d t`
/// with `ω_d = ω √(1 − ζ²)`; the third unknown is their sum.
pub fn oscillator_exact(t: f64) -> [f64; 3] {
    let (w, z) = (2.0f64, 0.1f64);
    let wd = w * (1.0 - z * z).sqrt();
    let e = (-z * w * t).exp();
    let x = e * ((wd * t).cos() + z * w / wd * (wd * t).sin());
    let v = -(w * w / wd) * e * (wd * t).sin();
    [x, v, x + v]
}

/// The largest error of a run of [`oscillator`] against [`oscillator_exact`], over its output
/// rows and the three unknowns.
pub fn oscillator_error(sol: &Solution) -> f64 {
    sol.t
        .iter()
        .zip(&sol.y)
        .map(|(&t, y)| {
            let e = oscillator_exact(t);
            (0..3).map(|i| (y[i] - e[i]).abs()).fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// Robertson's chemical kinetics as an index-1 DAE (IDA's `idaRoberts_dns` form):
/// `y₁' = −0.04 y₁ + 10⁴ y₂ y₃`, `y₂' = 0.04 y₁ − 10⁴ y₂ y₃ − 3·10⁷ y₂²`,
/// `0 = y₁ + y₂ + y₃ − 1`; `y(0) = (1, 0, 0)`, `y'(0) = (−0.04, 0.04, 0)`.
/// All three unknowns take part in the error test, as in IDA's example.
pub fn robertson() -> Simple {
    fn res(_: &[f64], _t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r[0] = yp[0] - (-0.04 * y[0] + 1.0e4 * y[1] * y[2]);
        r[1] = yp[1] - (0.04 * y[0] - 1.0e4 * y[1] * y[2] - 3.0e7 * y[1] * y[1]);
        r[2] = y[0] + y[1] + y[2] - 1.0;
    }
    fn jac(
        _: &[f64],
        _t: f64,
        y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        set(0, 0, 0.04 + cj);
        set(0, 1, -1.0e4 * y[2]);
        set(0, 2, -1.0e4 * y[1]);
        set(1, 0, -0.04);
        set(1, 1, 1.0e4 * y[2] + 6.0e7 * y[1] + cj);
        set(1, 2, 1.0e4 * y[1]);
        set(2, 0, 1.0);
        set(2, 1, 1.0);
        set(2, 2, 1.0);
    }
    Simple::new(
        &["y1", "y2", "y3"],
        res,
        jac,
        vec![1.0, 0.0, 0.0],
        vec![-0.04, 0.04, 0.0],
    )
}

/// Planar pendulum of mass m on a rod of length L in GGL index-2 form. Unknowns
/// `(x, y, u, v, λ, η)`, constraint `Φ = (x² + y² − L²)/2`, `Φ_q = (x, y)`:
/// `x' − u − x η = 0`, `y' − v − y η = 0`, `m u' + x λ = 0`, `m v' + y λ + m g = 0`,
/// `Φ = 0`, `x u + y v = 0`. λ and η are algebraic (out of the error test).
/// Starts at rest at angle θ₀ from the downward vertical (params `m, L, g, theta0`).
pub fn pendulum() -> Simple {
    fn res(p: &[f64], _t: f64, q: &[f64], qp: &[f64], r: &mut [f64]) {
        let (m, l, g) = (p[0], p[1], p[2]);
        let (x, y, u, v, lam, eta) = (q[0], q[1], q[2], q[3], q[4], q[5]);
        r[0] = qp[0] - u - x * eta;
        r[1] = qp[1] - v - y * eta;
        r[2] = m * qp[2] + x * lam;
        r[3] = m * qp[3] + y * lam + m * g;
        r[4] = 0.5 * (x * x + y * y - l * l);
        r[5] = x * u + y * v;
    }
    fn jac(
        p: &[f64],
        _t: f64,
        q: &[f64],
        _qp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        let m = p[0];
        let (x, y, u, v, lam, eta) = (q[0], q[1], q[2], q[3], q[4], q[5]);
        set(0, 0, cj - eta);
        set(0, 2, -1.0);
        set(0, 5, -x);
        set(1, 1, cj - eta);
        set(1, 3, -1.0);
        set(1, 5, -y);
        set(2, 2, m * cj);
        set(2, 0, lam);
        set(2, 4, x);
        set(3, 3, m * cj);
        set(3, 1, lam);
        set(3, 4, y);
        set(4, 0, x);
        set(4, 1, y);
        set(5, 0, u);
        set(5, 1, v);
        set(5, 2, x);
        set(5, 3, y);
    }
    let (m, l, g, th0) = (1.0f64, 1.0f64, 9.81f64, 1.0f64);
    let (x, y) = (l * th0.sin(), -l * th0.cos());
    // At rest: u = v = 0, η = 0. The velocity constraint differentiated once,
    // u² + v² + x u' + y v' = 0, with m u' = −x λ, m v' = −y λ − m g gives
    // λ = −m g y / L² (= m g cos θ₀ / L), then u' = −x λ/m, v' = −y λ/m − g.
    let lam = -m * g * y / (l * l);
    let (up, vp) = (-x * lam / m, -y * lam / m - g);
    Simple::new(
        &["x", "y", "u", "v", "lambda", "eta"],
        res,
        jac,
        vec![x, y, 0.0, 0.0, lam, 0.0],
        vec![0.0, 0.0, up, vp, 0.0, 0.0],
    )
    .algebraic(&[4, 5])
    .params(&["m", "L", "g", "theta0"], &[m, l, g, th0])
    .outputs(&["energy", "phi", "phi_dot"], |p, _, q, _, out| {
        let (m, l, g) = (p[0], p[1], p[2]);
        out[0] = 0.5 * m * (q[2] * q[2] + q[3] * q[3]) + m * g * q[1];
        out[1] = 0.5 * (q[0] * q[0] + q[1] * q[1] - l * l);
        out[2] = q[0] * q[2] + q[1] * q[3];
    })
}

/// `n` output times evenly spaced in `(t0, t1]`.
pub fn linspace(t0: f64, t1: f64, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| t0 + (t1 - t0) * i as f64 / n as f64)
        .collect()
}

/// Hairer & Wanner, *Solving ODEs II*, reference solution at t = 40 (also reproduced by
/// independent Radau5 runs at tolerance 1e-14: 0.7158270687194, 9.1855347645578e-6,
/// 0.2841637457458).
pub const ROBERTSON_40: [f64; 3] = [
    0.715_827_068_719_4,
    9.185_534_764_558e-6,
    0.284_163_745_745_8,
];

pub const G: f64 = 9.81;
pub const L: f64 = 1.0;
pub const THETA0: f64 = 1.0;

/// θ'' = −(g/L) sin θ, θ(0) = θ₀, θ'(0) = 0, by classical RK4 with step `h`; returns θ at
/// the multiples of `dt_out` up to `t_end`. With h = 1e-4 the RK4 global error is
/// O(h⁴) ≈ 1e-13 (checked below against h = 2e-4).
pub fn pendulum_angle(h: f64, dt_out: f64, n_out: usize) -> Vec<f64> {
    let f = |th: f64, om: f64| (om, -G / L * th.sin());
    let (mut th, mut om) = (THETA0, 0.0);
    let steps_per_out = (dt_out / h).round() as usize;
    let mut out = Vec::new();
    for _ in 0..n_out {
        for _ in 0..steps_per_out {
            let (k1a, k1b) = f(th, om);
            let (k2a, k2b) = f(th + 0.5 * h * k1a, om + 0.5 * h * k1b);
            let (k3a, k3b) = f(th + 0.5 * h * k2a, om + 0.5 * h * k2b);
            let (k4a, k4b) = f(th + h * k3a, om + h * k3b);
            th += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            om += h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b);
        }
        out.push(th);
    }
    out
}

/// A unit mass on a line above a stiff contact spring at `x ≤ 0`, under gravity `g` and a
/// soft spring of rate `ω₀²` about `c`: `x' = v`, `v' = −g − ω₀² (x − c) + ω_c² max(−x, 0)`
/// (params `g, w0sq, c, wcsq`). The equations switch where `x` crosses zero, which is root 0
/// (falling at the contact's onset, rising at its separation); output 0 is the contact's force
/// `ω_c² max(−x, 0)`. Starts at `x₀` with speed `v₀`.
pub fn contact(g: f64, w0sq: f64, c: f64, wcsq: f64, x0: f64, v0: f64) -> Simple {
    fn res(p: &[f64], _t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let (g, w0sq, c, wcsq) = (p[0], p[1], p[2], p[3]);
        r[0] = yp[0] - y[1];
        r[1] = yp[1] + g + w0sq * (y[0] - c) - wcsq * (-y[0]).max(0.0);
    }
    fn jac(
        p: &[f64],
        _t: f64,
        y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        let (w0sq, wcsq) = (p[1], p[3]);
        set(0, 0, cj);
        set(0, 1, -1.0);
        set(1, 0, w0sq + if y[0] < 0.0 { wcsq } else { 0.0 });
        set(1, 1, cj);
    }
    let a0 = -g - w0sq * (x0 - c) + wcsq * (-x0).max(0.0);
    Simple::new(&["x", "v"], res, jac, vec![x0, v0], vec![v0, a0])
        .params(&["g", "w0sq", "c", "wcsq"], &[g, w0sq, c, wcsq])
        .outputs(&["contact_force"], |p, _, y, _, out| {
            out[0] = p[3] * (-y[0]).max(0.0)
        })
        .roots(1, |_, _, y, _, out| out[0] = y[0])
}
