//! Transfer functions on the expression DAG: rational-function algebra in `s`, reduction to a
//! proper normalised N(s)/D(s), the controllable canonical realisation (Eq. 13, 15–18) and the
//! series connection sensor → controller → amplifier.
//!
//! A transfer function is lowered to an unreduced [`Rational`] whose coefficients are DAG
//! expressions (so they may depend on params). Its degrees follow one rule, the checker's: a
//! coefficient that is a compile-time constant zero (`dag.as_const(c) == Some(0.0)`) does not
//! count, a coefficient that depends on a param does, whatever its default — a param can be set
//! to anything at run time. So `As/(1 + Ts*s)` with `const Ts = 0` is a pure gain, while with
//! `param Ts = 0` it keeps its state.
//!
//! No common factors are cancelled: whether two symbolic polynomials share a root cannot be
//! decided at compile time in general, and the number of states must not depend on param values.
//! The number of states is the denominator's degree, as written and multiplied out.
//!
//! # Realisation
//!
//! [`Rational::proper`] divides every coefficient by the leading denominator coefficient a_n (a
//! symbolic division), giving
//!
//! ```text
//!          b_n s^n + … + b_1 s + b_0
//! G(s) = ─────────────────────────────────      (b_n = 0 unless G is biproper)
//!         s^n + a_{n−1} s^{n−1} + … + a_0
//! ```
//!
//! and [`Proper::realise`] the controllable canonical form ẋ = A x + B u, y = C x + D u with the
//! states x = [q, q̇, …, q^(n−1)] of the partial state q, D(s) q = u (Eq. 17):
//!
//! ```text
//!     ┌ 0    1    0   …   0       ┐        ┌ 0 ┐
//!     │ 0    0    1   …   0       │        │ 0 │
//! A = │ ⋮                ⋱       │    B = │ ⋮ │ = e_n
//!     │ 0    0    0   …   1       │        │ 0 │
//!     └ −a_0 −a_1 −a_2 … −a_{n−1} ┘        └ 1 ┘
//!
//! C_k = b_k − b_n a_k  (k = 0 … n−1),       D = b_n.
//! ```
//!
//! Derivation: y = N(s) q = Σ_{k<n} b_k q^(k) + b_n q^(n), and q^(n) = u − Σ_{k<n} a_k q^(k)
//! from D(s) q = u, so y = Σ_{k<n} (b_k − b_n a_k) x_k + b_n u. A zero-order function
//! (n = 0) is a pure gain: no states, D = b_0 / a_0.
//!
//! **Relation to the paper's Eq. 18.** The paper writes the last row of A as
//! [a_0 a_1 … a_n] and C = [b_0 b_1 … b_m 0 … 0], D = 0. With the coefficients of its own Eq. 16
//! that is right only after normalising by a_n and negating (the row is −a_k/a_n), the row has n
//! entries (−a_0/a_n … −a_{n−1}/a_n; the printed a_n is one too many for an n×n matrix), and C
//! and D hold only for a strictly proper G (m < n). The paper's PID is biproper (the Kp term
//! and Kd s/(1 + Td s) reach Kp + Kd/Td as s → ∞), so it needs the feedthrough D = b_n and the
//! corrected C_k = b_k − b_n a_k above.
//!
//! **A leading coefficient that depends on a param** (`1/(1 + T*s)` with `param T`) makes the
//! normalisation a division by that param. This module cannot know run-time values: the caller
//! must check [`Proper::leading`] (every one of [`Realisation::leading`] for a chain) whenever
//! params are set, and report a zero as an error — the function's order would drop, which the
//! fixed state vector cannot follow.

use mbd_dsl::ast::{BinOp, Expr, ExprKind, ItemKind};

use super::LowerError;
use super::expr::{Env, Lowerer, SymVal};
use crate::dag::{Dag, ExprId};
use crate::resolve::Symbol;

type R<T> = Result<T, LowerError>;

fn internal(what: &str) -> LowerError {
    LowerError::Internal(format!(
        "lowering met {what}, which the checker should have rejected"
    ))
}

fn is_zero(dag: &Dag, c: ExprId) -> bool {
    dag.as_const(c) == Some(0.0)
}

/// A polynomial in `s` over DAG coefficients, constant term first.
///
/// Invariant: the last coefficient is not a compile-time zero (the zero polynomial has none), so
/// the degree is the length minus one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Poly(Vec<ExprId>);

impl Poly {
    /// The polynomial with these coefficients (constant term first); trailing compile-time zeros
    /// are dropped.
    pub fn new(dag: &Dag, mut coefs: Vec<ExprId>) -> Poly {
        while coefs.last().is_some_and(|&c| is_zero(dag, c)) {
            coefs.pop();
        }
        Poly(coefs)
    }

    /// The constant polynomial `c`.
    pub fn constant(dag: &Dag, c: ExprId) -> Poly {
        Poly::new(dag, vec![c])
    }

    /// The coefficients, constant term first, up to the degree.
    pub fn coefs(&self) -> &[ExprId] {
        &self.0
    }

    /// The degree; `None` for the zero polynomial. A coefficient that is a compile-time zero
    /// does not count; one that depends on a param does.
    pub fn degree(&self) -> Option<usize> {
        self.0.len().checked_sub(1)
    }

    /// Coefficient `k` (a constant zero above the degree).
    pub fn coef(&self, dag: &mut Dag, k: usize) -> ExprId {
        match self.0.get(k) {
            Some(&c) => c,
            None => dag.constant(0.0),
        }
    }

    /// `p + q`.
    pub fn add(&self, dag: &mut Dag, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        let coefs = (0..n)
            .map(|k| {
                let (a, b) = (self.coef(dag, k), o.coef(dag, k));
                dag.add(a, b)
            })
            .collect();
        Poly::new(dag, coefs)
    }

    /// `−p`.
    pub fn neg(&self, dag: &mut Dag) -> Poly {
        Poly(self.0.iter().map(|&c| dag.neg(c)).collect())
    }

    /// `p · q`.
    pub fn mul(&self, dag: &mut Dag, o: &Poly) -> Poly {
        if self.0.is_empty() || o.0.is_empty() {
            return Poly(Vec::new());
        }
        let zero = dag.constant(0.0);
        let mut out = vec![zero; self.0.len() + o.0.len() - 1];
        for (i, &a) in self.0.iter().enumerate() {
            for (j, &b) in o.0.iter().enumerate() {
                let p = dag.mul(a, b);
                out[i + j] = dag.add(out[i + j], p);
            }
        }
        Poly::new(dag, out)
    }
}

/// A rational function N(s)/D(s) over DAG coefficients, unreduced: as written, multiplied out
/// (the checker's `check::value::Rational` is the same algebra over numbers).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rational {
    /// The numerator N(s).
    pub num: Poly,
    /// The denominator D(s).
    pub den: Poly,
}

impl Rational {
    /// The constant `c`.
    pub fn constant(dag: &mut Dag, c: ExprId) -> Rational {
        let one = dag.constant(1.0);
        Rational {
            num: Poly::constant(dag, c),
            den: Poly::constant(dag, one),
        }
    }

    /// The Laplace variable `s`.
    pub fn s(dag: &mut Dag) -> Rational {
        let (zero, one) = (dag.constant(0.0), dag.constant(1.0));
        Rational {
            num: Poly(vec![zero, one]),
            den: Poly(vec![one]),
        }
    }

    /// The value, when the function is a scalar as written (N a constant, D = 1).
    pub fn as_scalar(&self, dag: &mut Dag) -> Option<ExprId> {
        let one = dag.constant(1.0);
        (self.den.0 == [one] && self.num.0.len() <= 1).then(|| self.num.coef(dag, 0))
    }

    /// `a + b`; over a common denominator only when the two are the same expressions.
    pub fn add(&self, dag: &mut Dag, o: &Rational) -> Rational {
        if self.den == o.den {
            return Rational {
                num: self.num.add(dag, &o.num),
                den: self.den.clone(),
            };
        }
        let l = self.num.mul(dag, &o.den);
        let r = o.num.mul(dag, &self.den);
        Rational {
            num: l.add(dag, &r),
            den: self.den.mul(dag, &o.den),
        }
    }

    /// `a − b`.
    pub fn sub(&self, dag: &mut Dag, o: &Rational) -> Rational {
        let n = o.neg(dag);
        self.add(dag, &n)
    }

    /// `−a`.
    pub fn neg(&self, dag: &mut Dag) -> Rational {
        Rational {
            num: self.num.neg(dag),
            den: self.den.clone(),
        }
    }

    /// `a · b`.
    pub fn mul(&self, dag: &mut Dag, o: &Rational) -> Rational {
        Rational {
            num: self.num.mul(dag, &o.num),
            den: self.den.mul(dag, &o.den),
        }
    }

    /// `a / b`.
    pub fn div(&self, dag: &mut Dag, o: &Rational) -> Rational {
        Rational {
            num: self.num.mul(dag, &o.den),
            den: self.den.mul(dag, &o.num),
        }
    }

    /// `a^n` by repeated multiplication (a negative `n` inverts first).
    pub fn powi(&self, dag: &mut Dag, n: i32) -> Rational {
        let base = if n < 0 {
            Rational {
                num: self.den.clone(),
                den: self.num.clone(),
            }
        } else {
            self.clone()
        };
        let one = dag.constant(1.0);
        let mut acc = Rational::constant(dag, one);
        for _ in 0..n.unsigned_abs() {
            acc = acc.mul(dag, &base);
        }
        acc
    }

    /// The number of states of its realisation: the denominator's degree.
    pub fn order(&self) -> usize {
        self.den.degree().unwrap_or(0)
    }

    /// The proper form normalised by the leading denominator coefficient (module docs).
    /// The checker has rejected zero denominators and improper functions, so meeting one here is
    /// a compiler bug.
    pub fn proper(&self, dag: &mut Dag) -> R<Proper> {
        let n = self
            .den
            .degree()
            .ok_or_else(|| internal("a transfer function with a zero denominator"))?;
        if self.num.degree().is_some_and(|m| m > n) {
            return Err(internal("an improper transfer function"));
        }
        let leading = self.den.0[n];
        let num = (0..=n)
            .map(|k| {
                let b = self.num.coef(dag, k);
                dag.div(b, leading)
            })
            .collect();
        let den = (0..n).map(|k| dag.div(self.den.0[k], leading)).collect();
        Ok(Proper { num, den, leading })
    }

    /// Its controllable canonical realisation: [`Rational::proper`], then [`Proper::realise`].
    pub fn realise(&self, dag: &mut Dag) -> R<Realisation> {
        Ok(self.proper(dag)?.realise(dag))
    }
}

/// A proper transfer function normalised to a monic denominator (module docs):
/// G = (b_n s^n + … + b_0)/(s^n + a_{n−1} s^{n−1} + … + a_0).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Proper {
    /// b_0 … b_n (n + 1 coefficients, b_n a constant zero unless biproper).
    pub num: Vec<ExprId>,
    /// a_0 … a_{n−1} (the monic leading 1 left out).
    pub den: Vec<ExprId>,
    leading: ExprId,
}

impl Proper {
    /// n, the number of states.
    pub fn order(&self) -> usize {
        self.den.len()
    }

    /// The leading denominator coefficient before normalisation (a_n of Eq. 16), which every
    /// coefficient was divided by. A constant one is never zero (the degree rule); one that
    /// depends on params must be checked by the caller whenever params are set.
    pub fn leading(&self) -> ExprId {
        self.leading
    }

    /// The controllable canonical realisation (module docs): A the companion matrix with last
    /// row −a_0 … −a_{n−1}, B = e_n, C_k = b_k − b_n a_k, D = b_n.
    pub fn realise(&self, dag: &mut Dag) -> Realisation {
        let n = self.order();
        let (zero, one) = (dag.constant(0.0), dag.constant(1.0));
        let mut a = vec![vec![zero; n]; n];
        for (i, row) in a.iter_mut().enumerate().take(n.saturating_sub(1)) {
            row[i + 1] = one;
        }
        if let Some(last) = a.last_mut() {
            for (k, entry) in last.iter_mut().enumerate() {
                *entry = dag.neg(self.den[k]);
            }
        }
        let mut b = vec![zero; n];
        if let Some(last) = b.last_mut() {
            *last = one;
        }
        let d = self.num[n];
        let c = (0..n)
            .map(|k| {
                let p = dag.mul(d, self.den[k]);
                dag.sub(self.num[k], p)
            })
            .collect();
        Realisation {
            a,
            b,
            c,
            d,
            leading: vec![self.leading],
        }
    }
}

/// A single-input single-output state-space realisation ẋ = A x + B u, y = C x + D u over DAG
/// expressions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Realisation {
    /// A, n×n, by rows.
    pub a: Vec<Vec<ExprId>>,
    /// B, n.
    pub b: Vec<ExprId>,
    /// C, n.
    pub c: Vec<ExprId>,
    /// D.
    pub d: ExprId,
    /// The leading denominator coefficients that were divided by (one per realised function;
    /// see [`Proper::leading`]): each must stay nonzero at run time.
    pub leading: Vec<ExprId>,
}

impl Realisation {
    /// A pure gain: no states, y = d u.
    pub fn gain(d: ExprId) -> Realisation {
        Realisation {
            a: Vec::new(),
            b: Vec::new(),
            c: Vec::new(),
            d,
            leading: Vec::new(),
        }
    }

    /// The number of states.
    pub fn order(&self) -> usize {
        self.b.len()
    }

    /// The cascade of `parts` in signal order (the first one sees the input, the last one gives
    /// the output), with the states of the parts stacked in that order. For two parts,
    /// u₂ = y₁ = C₁x₁ + D₁u gives
    ///
    /// ```text
    /// A = ┌ A₁     0  ┐   B = ┌ B₁    ┐   C = [ D₂C₁  C₂ ],   D = D₂D₁,
    ///     └ B₂C₁   A₂ ┘       └ B₂D₁  ┘
    /// ```
    ///
    /// folded from the left for more. Its transfer function is the product of the parts', and
    /// no part's states are mixed with another's (each keeps its own normalisation).
    pub fn chain(dag: &mut Dag, parts: &[Realisation]) -> Realisation {
        let one = dag.constant(1.0);
        parts
            .iter()
            .fold(Realisation::gain(one), |acc, p| acc.then(dag, p))
    }

    /// `self` followed by `next`.
    fn then(&self, dag: &mut Dag, next: &Realisation) -> Realisation {
        let (n1, n2) = (self.order(), next.order());
        let zero = dag.constant(0.0);
        let mut a: Vec<Vec<ExprId>> = self
            .a
            .iter()
            .map(|row| row.iter().copied().chain(vec![zero; n2]).collect())
            .collect();
        for (bi, row2) in next.b.iter().zip(&next.a) {
            let mut row: Vec<ExprId> = self.c.iter().map(|&cj| dag.mul(*bi, cj)).collect();
            row.extend_from_slice(row2);
            a.push(row);
        }
        debug_assert!(a.len() == n1 + n2 && a.iter().all(|r| r.len() == n1 + n2));
        let mut b = self.b.clone();
        b.extend(next.b.iter().map(|&bi| dag.mul(bi, self.d)));
        let mut c: Vec<ExprId> = self.c.iter().map(|&cj| dag.mul(next.d, cj)).collect();
        c.extend_from_slice(&next.c);
        let d = dag.mul(next.d, self.d);
        let mut leading = self.leading.clone();
        leading.extend_from_slice(&next.leading);
        Realisation {
            a,
            b,
            c,
            d,
            leading,
        }
    }

    /// The state rates A x + B u (the residual rows are ẋ − A x − B u). Zero and unit entries
    /// fold away, so a companion row is just ẋ_i = x_{i+1}.
    pub fn rates(&self, dag: &mut Dag, x: &[ExprId], u: ExprId) -> Vec<ExprId> {
        (0..self.order())
            .map(|i| {
                let bu = dag.mul(self.b[i], u);
                let terms: Vec<ExprId> = (0..self.order())
                    .map(|j| dag.mul(self.a[i][j], x[j]))
                    .chain([bu])
                    .collect();
                dag.sum(terms)
            })
            .collect()
    }

    /// The output C x + D u.
    pub fn output(&self, dag: &mut Dag, x: &[ExprId], u: ExprId) -> ExprId {
        let du = dag.mul(self.d, u);
        let terms: Vec<ExprId> = (0..self.order())
            .map(|j| dag.mul(self.c[j], x[j]))
            .chain([du])
            .collect();
        dag.sum(terms)
    }
}

/// The series connection of `parts` (sensor → controller → amplifier) as one transfer function:
/// their product, realised with the order the sum of theirs.
pub fn series(dag: &mut Dag, parts: &[Rational]) -> Rational {
    let one = dag.constant(1.0);
    parts
        .iter()
        .fold(Rational::constant(dag, one), |acc, p| acc.mul(dag, p))
}

/// Lowers a transfer-function expression (or a scalar one, which is a gain): numbers, `s`,
/// consts and `transfer` items (their definitions, recursively), `+ − · /`, whole powers and
/// negation are rational algebra; everything else (params, `pi`, function calls, scalar powers)
/// is a scalar that [`Lowerer::value`] lowers, with the same names and nodes as elsewhere.
pub fn lower_transfer(
    lower: &Lowerer<'_>,
    dag: &mut Dag,
    env: &mut dyn Env,
    expr: &Expr,
) -> R<Rational> {
    match &expr.kind {
        ExprKind::Number(v) => {
            let c = dag.constant(*v);
            Ok(Rational::constant(dag, c))
        }
        ExprKind::Name(id) if id.text == "s" => Ok(Rational::s(dag)),
        ExprKind::Name(id) => match lower.model.symbols.get(&id.text) {
            Some(Symbol::Item {
                kind: ItemKind::Const | ItemKind::Transfer,
                item,
                ..
            }) => {
                let e = lower.model.file.items[item]
                    .value
                    .as_ref()
                    .ok_or_else(|| internal("a const or transfer function without a value"))?;
                lower_transfer(lower, dag, env, e)
            }
            _ => scalar(lower, dag, env, expr),
        },
        ExprKind::Neg(inner) => Ok(lower_transfer(lower, dag, env, inner)?.neg(dag)),
        ExprKind::Binary { op, lhs, rhs } => match op {
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => {
                let a = lower_transfer(lower, dag, env, lhs)?;
                let b = lower_transfer(lower, dag, env, rhs)?;
                Ok(match op {
                    BinOp::Add => a.add(dag, &b),
                    BinOp::Sub => a.sub(dag, &b),
                    BinOp::Mul => a.mul(dag, &b),
                    _ => a.div(dag, &b),
                })
            }
            BinOp::Pow => {
                let base = lower_transfer(lower, dag, env, lhs)?;
                let exponent = match lower.value(dag, env, rhs)? {
                    SymVal::Scalar(e) => e,
                    _ => return Err(internal("a non-scalar exponent")),
                };
                if let Some(b) = base.as_scalar(dag) {
                    let p = dag.pow(b, exponent);
                    return Ok(Rational::constant(dag, p));
                }
                match dag.as_const(exponent) {
                    Some(k) if k.fract() == 0.0 && k.abs() <= 64.0 => Ok(base.powi(dag, k as i32)),
                    _ => Err(internal(
                        "a transfer function raised to a power that is no constant whole number",
                    )),
                }
            }
            BinOp::At => Err(internal("`@` in a transfer function")),
        },
        _ => scalar(lower, dag, env, expr),
    }
}

fn scalar(lower: &Lowerer<'_>, dag: &mut Dag, env: &mut dyn Env, e: &Expr) -> R<Rational> {
    match lower.value(dag, env, e)? {
        SymVal::Scalar(x) => Ok(Rational::constant(dag, x)),
        _ => Err(internal("a non-scalar in a transfer function")),
    }
}

#[cfg(test)]
mod tests {
    //! Each realisation's frequency response C(jωI − A)⁻¹B + D, from a complex solve, against
    //! the function evaluated directly from the formula as written (complex arithmetic on the
    //! params' defaults) and against the unreduced N(jω)/D(jω) of the lowered [`Rational`].

    use std::collections::HashMap;
    use std::f64::consts::PI;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use super::*;
    use crate::dag::Node;
    use crate::lower::expr::Kinematics;
    use crate::model::{CheckedModel, Marker};

    /// The paper's Table 1 loop (Kp … Td, As, Aa) plus the cases of the tests.
    const MODEL: &str = "model transfer_functions
param Kp = 0.25
param Ki = 5
param Ti = 1.5915
param Kd = 0.001
param Td = 0.0016
const As = 3.33e4
const Ts0 = 0
param Ts = 1e-5
param Tz = 0
param Aa = 4
param Ta = 1e-4
param fc = 50
param wn = 300
param zeta = 0.2
const Ad = 2
transfer pid = Kp + Ki/(1 + Ti*s) + Kd*s/(1 + Td*s)
transfer sensor0 = As/(1 + Ts0*s)
transfer sensor = As/(1 + Ts*s)
transfer sensor_z = As/(1 + Tz*s)
transfer amp = Aa/(1 + Ta*s)
transfer biproper = (s^2 + 3*s + 200)/(Ad*s^2 + 5*s + 100)
transfer lowpass = 1/(1 + s/(2*pi*fc))^3
transfer resonance = -wn^2/(s^2 + 2*zeta*wn*s + wn^2)
transfer cancel = (1 + s) - s
transfer loop = sensor*pid*amp
body rotor { mass = 50, inertia = diag(1, 1, 1) }
joint slide = prismatic(ground, rotor, axis = [1, 0, 0])
bearing amb = magnetic(rotor, ground, axis = [1, 0, 0]) {
  sensor = sensor, controller = pid, amplifier = amp
  ki = 133, kx = 8.9e5
}
";

    // Defaults of MODEL, for the reference formulas.
    const KP: f64 = 0.25;
    const KI: f64 = 5.0;
    const TI: f64 = 1.5915;
    const KD: f64 = 0.001;
    const TD: f64 = 0.0016;
    const AS: f64 = 3.33e4;
    const TS: f64 = 1e-5;
    const AA: f64 = 4.0;
    const TA: f64 = 1e-4;

    #[derive(Clone, Copy, Debug, PartialEq)]
    struct C {
        re: f64,
        im: f64,
    }

    fn c(re: f64) -> C {
        C { re, im: 0.0 }
    }

    impl C {
        fn abs(self) -> f64 {
            self.re.hypot(self.im)
        }
    }

    impl Add for C {
        type Output = C;
        fn add(self, o: C) -> C {
            C {
                re: self.re + o.re,
                im: self.im + o.im,
            }
        }
    }

    impl Sub for C {
        type Output = C;
        fn sub(self, o: C) -> C {
            C {
                re: self.re - o.re,
                im: self.im - o.im,
            }
        }
    }

    impl Neg for C {
        type Output = C;
        fn neg(self) -> C {
            C {
                re: -self.re,
                im: -self.im,
            }
        }
    }

    impl Mul for C {
        type Output = C;
        fn mul(self, o: C) -> C {
            C {
                re: self.re * o.re - self.im * o.im,
                im: self.re * o.im + self.im * o.re,
            }
        }
    }

    impl Div for C {
        type Output = C;
        fn div(self, o: C) -> C {
            let d = o.re * o.re + o.im * o.im;
            C {
                re: (self.re * o.re + self.im * o.im) / d,
                im: (self.im * o.re - self.re * o.im) / d,
            }
        }
    }

    /// Params are DAG inputs, valued at their defaults.
    struct TestEnv {
        params: HashMap<usize, ExprId>,
        defaults: Vec<f64>,
        values: Vec<f64>,
    }

    impl Env for TestEnv {
        fn param(&mut self, dag: &mut Dag, index: usize) -> ExprId {
            if let Some(&e) = self.params.get(&index) {
                return e;
            }
            let (v, e) = dag.var(format!("param{index}"));
            assert_eq!(v.index(), self.values.len());
            self.values.push(self.defaults[index]);
            self.params.insert(index, e);
            e
        }
        fn time(&mut self, _: &mut Dag) -> R<ExprId> {
            Err(LowerError::Internal("time in a transfer function".into()))
        }
        fn kinematics(&mut self, _: &mut Dag, _: &Lowerer<'_>, _: &Marker) -> R<Kinematics> {
            Err(LowerError::Internal(
                "kinematics in a transfer function".into(),
            ))
        }
    }

    struct Fixture {
        model: CheckedModel,
        dag: Dag,
        env: TestEnv,
    }

    fn fixture() -> Fixture {
        let model = crate::check_source(&crate::Source::new("tf.mbd", MODEL))
            .unwrap_or_else(|f| panic!("{}", f.render(crate::Style::Plain)));
        let defaults = model.params.iter().map(|p| p.default).collect();
        Fixture {
            model,
            dag: Dag::new(),
            env: TestEnv {
                params: HashMap::new(),
                defaults,
                values: Vec::new(),
            },
        }
    }

    impl Fixture {
        /// The `transfer` item `name`, lowered.
        fn transfer(&mut self, name: &str) -> Rational {
            let Some(Symbol::Item { item, .. }) = self.model.symbols.get(name) else {
                panic!("no item {name}");
            };
            let e = self.model.file.items[item].value.clone().expect("a value");
            let lower = Lowerer { model: &self.model };
            lower_transfer(&lower, &mut self.dag, &mut self.env, &e).unwrap()
        }

        fn eval(&self, e: ExprId) -> f64 {
            self.dag.eval(e, &self.env.values)
        }

        /// N(jω)/D(jω) of the unreduced function, by Horner's rule.
        fn rational_at(&self, r: &Rational, w: f64) -> C {
            let jw = C { re: 0.0, im: w };
            let horner = |p: &Poly| {
                p.coefs()
                    .iter()
                    .rev()
                    .fold(c(0.0), |acc, &k| acc * jw + c(self.eval(k)))
            };
            horner(&r.num) / horner(&r.den)
        }

        /// C(jωI − A)⁻¹B + D, solving (jωI − A)x = B by Gaussian elimination with partial
        /// pivoting and two steps of iterative refinement. The refinement matters: elimination
        /// is backward stable only normwise, and on a companion matrix at frequencies far above
        /// its poles (|jω| ≫ the poles, a_0 ≫ ω) the small components of x lose digits in
        /// proportion to (ω/ω_pole)^n (6e-10 for the third-order low-pass at 10 kHz without
        /// it); refining with the residual B − Mx makes the solve componentwise accurate.
        fn response(&self, r: &Realisation, w: f64) -> C {
            let n = r.order();
            let m: Vec<Vec<C>> = (0..n)
                .map(|i| {
                    let mut row: Vec<C> = (0..n).map(|j| -c(self.eval(r.a[i][j]))).collect();
                    row[i].im += w;
                    row
                })
                .collect();
            let b: Vec<C> = r.b.iter().map(|&e| c(self.eval(e))).collect();
            let mut x = solve(&m, &b);
            for _ in 0..2 {
                let residual: Vec<C> = (0..n)
                    .map(|i| (0..n).fold(b[i], |acc, j| acc - m[i][j] * x[j]))
                    .collect();
                let dx = solve(&m, &residual);
                for (xi, d) in x.iter_mut().zip(dx) {
                    *xi = *xi + d;
                }
            }
            (0..n).fold(c(self.eval(r.d)), |acc, j| {
                acc + c(self.eval(r.c[j])) * x[j]
            })
        }

        /// The worst relative difference, over 20 log-spaced frequencies from 0.1 Hz to
        /// 10 kHz, of the realisation's response from `reference` and from N(jω)/D(jω).
        fn worst(&self, r: &Rational, real: &Realisation, reference: impl Fn(C) -> C) -> f64 {
            (0..20)
                .map(|k| {
                    let f = 0.1 * 10f64.powf(5.0 * k as f64 / 19.0);
                    let w = 2.0 * PI * f;
                    let h = self.response(real, w);
                    let g = reference(C { re: 0.0, im: w });
                    let nd = self.rational_at(r, w);
                    ((h - g).abs() / g.abs()).max((h - nd).abs() / nd.abs())
                })
                .fold(0.0, f64::max)
        }
    }

    /// x with m x = b, by Gaussian elimination with partial pivoting.
    fn solve(m: &[Vec<C>], b: &[C]) -> Vec<C> {
        let n = b.len();
        let mut m: Vec<Vec<C>> = m
            .iter()
            .zip(b)
            .map(|(row, &bi)| row.iter().copied().chain([bi]).collect())
            .collect();
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
                .unwrap();
            m.swap(k, p);
            for i in k + 1..n {
                let f = m[i][k] / m[k][k];
                let pivot = m[k].clone();
                for (mij, mkj) in m[i].iter_mut().zip(pivot).skip(k) {
                    *mij = *mij - f * mkj;
                }
            }
        }
        let mut x = vec![c(0.0); n];
        for k in (0..n).rev() {
            let acc = (k + 1..n).fold(m[k][n], |acc, j| acc - m[k][j] * x[j]);
            x[k] = acc / m[k][k];
        }
        x
    }

    fn pid(s: C) -> C {
        c(KP) + c(KI) / (c(1.0) + c(TI) * s) + c(KD) * s / (c(1.0) + c(TD) * s)
    }

    fn sensor(s: C) -> C {
        c(AS) / (c(1.0) + c(TS) * s)
    }

    fn amp(s: C) -> C {
        c(AA) / (c(1.0) + c(TA) * s)
    }

    #[test]
    fn pid_realises_the_paper_controller() {
        let mut f = fixture();
        let r = f.transfer("pid");
        let real = r.realise(&mut f.dag).unwrap();
        // Denominator (1 + Ti s)(1 + Td s): two states.
        assert_eq!(real.order(), 2);
        // Biproper: D = G(∞) = Kp + Kd/Td = 0.25 + 0.001/0.0016 = 0.875.
        assert!((f.eval(real.d) - 0.875).abs() < 1e-15);
        let worst = f.worst(&r, &real, pid);
        println!("pid: worst relative error {worst:.2e}");
        assert!(worst < 1e-10, "{worst}");
        f.dag.verify().unwrap();
    }

    /// `As/(1 + Ts*s)` with `const Ts = 0`: the s coefficient is a compile-time zero, so the
    /// degree drops and the sensor is the gain As = 3.33e4 with no states.
    #[test]
    fn sensor_with_a_constant_zero_time_is_a_gain() {
        let mut f = fixture();
        let r = f.transfer("sensor0");
        assert_eq!(r.order(), 0);
        let real = r.realise(&mut f.dag).unwrap();
        assert_eq!(real.order(), 0);
        assert_eq!(f.dag.as_const(real.d), Some(AS));
        let worst = f.worst(&r, &real, |_| c(AS));
        println!("sensor, Ts = 0: worst relative error {worst:.2e}");
        assert_eq!(worst, 0.0);
    }

    /// With `param Tz = 0` the same function keeps its state: a param may be set to anything,
    /// so its coefficient counts, and the caller is told which coefficient to watch.
    #[test]
    fn a_param_coefficient_counts_towards_the_degree() {
        let mut f = fixture();
        let r = f.transfer("sensor_z");
        assert_eq!(r.order(), 1);
        let p = r.proper(&mut f.dag).unwrap();
        assert_eq!(p.order(), 1);
        assert!(matches!(f.dag.node(p.leading()), Node::Var(_)));
        assert_eq!(f.eval(p.leading()), 0.0, "Tz's default");
    }

    #[test]
    fn sensor_and_amplifier_are_first_order_lags() {
        let mut f = fixture();
        for (name, reference, gain, time) in [
            ("sensor", sensor as fn(C) -> C, AS, TS),
            ("amp", amp, AA, TA),
        ] {
            let r = f.transfer(name);
            let real = r.realise(&mut f.dag).unwrap();
            // A/(1 + T s) = (A/T)/(s + 1/T): A = [−1/T], B = [1], C = [A/T], D = 0.
            assert_eq!(real.order(), 1);
            assert_eq!(f.dag.as_const(real.d), Some(0.0));
            assert!((f.eval(real.a[0][0]) + 1.0 / time).abs() <= 1e-15 / time);
            assert!((f.eval(real.c[0]) - gain / time).abs() <= 1e-15 * gain / time);
            let worst = f.worst(&r, &real, reference);
            println!("{name}: worst relative error {worst:.2e}");
            assert!(worst < 1e-10, "{name}: {worst}");
        }
    }

    /// (s² + 3s + 200)/(2s² + 5s + 100) = (0.5 s² + 1.5 s + 100)/(s² + 2.5 s + 50) after
    /// normalising by a_n = 2: D = b_2 = 0.5, C = [b_0 − b_2 a_0, b_1 − b_2 a_1]
    /// = [100 − 25, 1.5 − 1.25] = [75, 0.25].
    #[test]
    fn biproper_function_has_feedthrough() {
        let mut f = fixture();
        let r = f.transfer("biproper");
        let p = r.proper(&mut f.dag).unwrap();
        assert_eq!(f.dag.as_const(p.leading()), Some(2.0));
        let real = p.realise(&mut f.dag);
        assert_eq!(real.order(), 2);
        assert_eq!(f.dag.as_const(real.d), Some(0.5));
        assert_eq!(f.dag.as_const(real.c[0]), Some(75.0));
        assert_eq!(f.dag.as_const(real.c[1]), Some(0.25));
        assert_eq!(f.dag.as_const(real.a[1][0]), Some(-50.0));
        assert_eq!(f.dag.as_const(real.a[1][1]), Some(-2.5));
        let worst = f.worst(&r, &real, |s| {
            (s * s + c(3.0) * s + c(200.0)) / (c(2.0) * s * s + c(5.0) * s + c(100.0))
        });
        println!("biproper: worst relative error {worst:.2e}");
        assert!(worst < 1e-10, "{worst}");
    }

    #[test]
    fn strictly_proper_functions_have_no_feedthrough() {
        let mut f = fixture();
        let wc = 2.0 * PI * 50.0;
        let (wn, zeta) = (300.0, 0.2);
        for (name, order, reference) in [
            (
                "lowpass",
                3,
                Box::new(move |s: C| {
                    let l = c(1.0) + s / c(wc);
                    c(1.0) / (l * l * l)
                }) as Box<dyn Fn(C) -> C>,
            ),
            (
                "resonance",
                2,
                Box::new(move |s: C| -c(wn * wn) / (s * s + c(2.0 * zeta * wn) * s + c(wn * wn))),
            ),
        ] {
            let r = f.transfer(name);
            let real = r.realise(&mut f.dag).unwrap();
            assert_eq!(real.order(), order, "{name}");
            assert_eq!(f.dag.as_const(real.d), Some(0.0), "{name}");
            let worst = f.worst(&r, &real, reference);
            println!("{name}: worst relative error {worst:.2e}");
            assert!(worst < 1e-10, "{name}: {worst}");
        }
    }

    /// (1 + s) − s: the s coefficient folds to a constant zero, so the result is the gain 1.
    #[test]
    fn cancelled_terms_lower_the_degree() {
        let mut f = fixture();
        let r = f.transfer("cancel");
        assert_eq!((r.num.degree(), r.den.degree()), (Some(0), Some(0)));
        let real = r.realise(&mut f.dag).unwrap();
        assert_eq!((real.order(), f.dag.as_const(real.d)), (0, Some(1.0)));
    }

    /// sensor → controller → amplifier, as the product's one realisation and as a chain of the
    /// three: both have 1 + 2 + 1 = 4 states (the checker's count for the bearing) and the
    /// response Gs·Gc·Ga.
    #[test]
    fn series_product_and_chain_agree() {
        let mut f = fixture();
        let parts = [f.transfer("sensor"), f.transfer("pid"), f.transfer("amp")];
        let product = series(&mut f.dag, &parts);
        // `loop = sensor*pid*amp` lowers to the same expressions.
        assert_eq!(product, f.transfer("loop"));
        let one = product.realise(&mut f.dag).unwrap();
        let realised = parts
            .iter()
            .map(|p| p.realise(&mut f.dag))
            .collect::<R<Vec<_>>>()
            .unwrap();
        let chain = Realisation::chain(&mut f.dag, &realised);
        assert_eq!(one.order(), 4);
        assert_eq!(chain.order(), 4);
        assert_eq!(f.model.bearings[0].states, 4);
        assert_eq!(chain.leading.len(), 3);
        let reference = |s: C| sensor(s) * pid(s) * amp(s);
        let worst_one = f.worst(&product, &one, reference);
        let worst_chain = f.worst(&product, &chain, reference);
        println!("series: product {worst_one:.2e}, chain {worst_chain:.2e}");
        assert!(worst_one < 1e-10, "{worst_one}");
        assert!(worst_chain < 1e-10, "{worst_chain}");
        f.dag.verify().unwrap();
    }

    /// The residual rows' building blocks: a companion row is a shift, the last row and the
    /// output carry the coefficients.
    #[test]
    fn rates_and_output_of_a_realisation() {
        let mut f = fixture();
        let r = f.transfer("biproper");
        let real = r.realise(&mut f.dag).unwrap();
        let (_, x0) = f.dag.var("x0");
        let (_, x1) = f.dag.var("x1");
        let (_, u) = f.dag.var("u");
        let rates = real.rates(&mut f.dag, &[x0, x1], u);
        assert_eq!(rates[0], x1);
        let y = real.output(&mut f.dag, &[x0, x1], u);
        // At x = (1, 2), u = 3: ẋ₁ = −50·1 − 2.5·2 + 3 = −52, y = 75·1 + 0.25·2 + 0.5·3 = 77.
        f.env.values.extend([1.0, 2.0, 3.0]);
        assert_eq!(f.eval(rates[1]), -52.0);
        assert_eq!(f.eval(y), 77.0);
    }
}
