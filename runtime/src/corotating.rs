//! [`CoRotating`]: a model whose spinning bodies' quaternions are integrated relative to a
//! steady spin, so that the iteration matrix does not turn with the rotor.
//!
//! A body spinning at Ω about the unit axis a of its own frame has λ(t) = λ̃ ⊗ σ(t) with
//! σ(t) = [cos(Ωt/2), sin(Ωt/2) a] and λ̃ constant. Its Jacobian in λ turns with σ, once per
//! revolution, and an integrator that keeps an iteration matrix over steps of a sizeable part
//! of a revolution sees Newton fail. In λ̃ an axisymmetric rotor's equations do not depend on
//! the spin angle, so the iteration matrix stays valid as long as the motion relative to the
//! spin is slow.
//!
//! The change of unknowns is exact and linear in the unknowns, with P(t) = R(σ(t)) the 4×4
//! orthogonal matrix of right multiplication by σ (λ̃ ⊗ σ = P λ̃):
//!
//! ```text
//! λ = P λ̃                      λ' = P λ̃' + Ṗ λ̃
//! w = P w̃ + Ṗ λ̃                w' = P w̃' + Ṗ w̃ + P̈ λ̃ + Ṗ λ̃'
//! ```
//!
//! (w the velocity unknowns of λ), that is y = T ỹ and y' = T ỹ' + Ṫ ỹ. The
//! residual rows of λ and w are turned back by Pᵀ (S below), so that F̃ = S F(t, T ỹ, T ỹ' +
//! Ṫ ỹ) is invariant under the spin too, and its Jacobian is
//!
//! ```text
//! ∂F̃/∂ỹ + c ∂F̃/∂ỹ' = S ((J_y + c J_y') T + J_y' Ṫ)
//! ```
//!
//! with J_y and J_y' from one evaluation of the wrapped model's parts
//! ([`Model::jacobian_parts`]), or else J_y' = ((J_y + c J_y') − J_y)/c from two of its
//! Jacobians.
//!
//! The solution is the wrapped model's, but the error test sees other unknowns, and weighs
//! them component by component: the wrapper drops the model's [`Model::norm_groups`] of the
//! spinning bodies. Those groups are there because an inertial quaternion's components cross
//! zero twice per revolution, where a component's own size would collapse its tolerance to
//! atol; λ̃ does not turn, its small components are the rotor's tilt (what a bearing gap is
//! made of), and weighed by the group's ‖λ̃‖ = 1 they would be held only to rtol. So the same
//! rtol and atol hold a rotor's tilt to atol, and its rates to atol where the model's groups
//! held them to rtol·‖λ'‖ = rtol·Ω/2 (1.6e4 times looser at 3000 rpm, rtol 1e-6, atol 1e-8).
//! On the maglev pump's pitching deck (10.5 s, Radau IIA with RADAU5's default step keeping)
//! this took 7102 steps instead of 6135 with the groups, but 34 error-test failures instead
//! of 174 and 688 factorisations instead of 2589, and its gaps' error against a much tighter
//! run fell from 2.7e-9 to 8.2e-10 m; the fixed deck was unchanged (7514 against 7495 steps).
//! A group that only partly overlaps a spinning body's λ or w is dropped whole. The argument
//! holds while the body spins near Ω: in a run-up λ̃ turns about the axis, its components
//! cross zero, and component weights hold them to atol there (tighter, not looser).

use std::cell::RefCell;

use crate::model::{CscPattern, Model, ModelError, ParamError, PatternError};

/// A body spinning steadily about an axis of its own frame, as [`CoRotating`] needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Spin {
    /// Index of λ₀ among the unknowns (λ₁, λ₂, λ₃ follow). The kinematic rows of λ have the
    /// same indices.
    pub lambda: usize,
    /// Index of w₀, the velocity unknown of λ₀ (w₁, w₂, w₃ follow; the kinematic rows relate
    /// λ' to w). The dynamic rows of λ have the same indices.
    pub rate: usize,
    /// The spin axis, a unit vector in the body frame.
    pub axis: [f64; 3],
    /// The spin rate Ω, rad/s.
    pub omega: f64,
}

impl Spin {
    /// The spin of a body at its initial values: its body-frame angular velocity
    /// ω' = 2 vec(λ* ⊗ w) gives Ω = |ω'| and a = ω'/Ω. `None` for a body at rest.
    pub fn from_initial(y0: &[f64], lambda: usize, rate: usize) -> Option<Spin> {
        let l: [f64; 4] = y0.get(lambda..lambda.checked_add(4)?)?.try_into().ok()?;
        let w: [f64; 4] = y0.get(rate..rate.checked_add(4)?)?.try_into().ok()?;
        let product = quat_mul([l[0], -l[1], -l[2], -l[3]], w);
        let spin = [2.0 * product[1], 2.0 * product[2], 2.0 * product[3]];
        let omega = spin.iter().map(|x| x * x).sum::<f64>().sqrt();
        (omega > 0.0 && omega.is_finite()).then(|| Spin {
            lambda,
            rate,
            axis: spin.map(|x| x / omega),
            omega,
        })
    }

    /// P, Ṗ and P̈ at `t`.
    fn matrices(&self, t: f64) -> [[[f64; 4]; 4]; 3] {
        let half = 0.5 * self.omega;
        let (s, c) = (half * t).sin_cos();
        let a = self.axis;
        let sigma = [c, s * a[0], s * a[1], s * a[2]];
        let rate = [-half * s, half * c * a[0], half * c * a[1], half * c * a[2]];
        let accel = sigma.map(|x| -half * half * x);
        [sigma, rate, accel].map(right_multiplication)
    }
}

/// The Hamilton product p ⊗ q.
fn quat_mul(p: [f64; 4], q: [f64; 4]) -> [f64; 4] {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// R(q) with p ⊗ q = R(q) p.
fn right_multiplication(q: [f64; 4]) -> [[f64; 4]; 4] {
    [
        [q[0], -q[1], -q[2], -q[3]],
        [q[1], q[0], q[3], -q[2]],
        [q[2], -q[3], q[0], q[1]],
        [q[3], q[2], -q[1], q[0]],
    ]
}

/// What an unknown (and the row of the same index) is to the change of unknowns.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    Plain,
    /// Component `k` of spin `s`'s λ.
    Lambda(usize, usize),
    /// Component `k` of spin `s`'s w.
    Rate(usize, usize),
}

/// The factors of the Jacobian's terms, one table per call: slot 0 holds 1, then each spin's
/// P, Ṗ and P̈ (16 entries each, row-major).
fn coef_slot(s: usize, order: usize, k: usize, j: usize) -> u32 {
    (1 + 48 * s + 16 * order + 4 * k + j) as u32
}

/// Whether entry `[k][j]` of R(σ) (and of its derivatives) is zero at all times: it is
/// ±σ_{k⊕j}, and σ₁..σ₃ are sin(Ωt/2) times the axis components.
fn always_zero(axis: [f64; 3], k: usize, j: usize) -> bool {
    let component = k ^ j;
    component > 0 && axis[component - 1] == 0.0
}

/// One term of an entry of the wrapper's Jacobian: `coefs[row] · coefs[col] · source[from]`
/// added into entry `into`, with `source` A = J_y + c J_y' or J_y'.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Term {
    from: u32,
    into: u32,
    row: u32,
    col: u32,
}

/// The terms of the wrapper's Jacobian, by source.
#[derive(Clone, Debug, Default, PartialEq)]
struct Terms {
    /// Entries of A that go unchanged into one entry (the unknowns and rows of no spin).
    copies: Vec<(u32, u32)>,
    /// The other terms from A.
    of_a: Vec<Term>,
    /// The terms from J_y'.
    of_rates: Vec<Term>,
}

#[derive(Debug)]
struct Work {
    y: Vec<f64>,
    yp: Vec<f64>,
    r: Vec<f64>,
    /// The wrapped model's `J_y + c J_y'` (or `J_y`) and `J_y'`.
    a: Vec<f64>,
    rates: Vec<f64>,
    coefs: Vec<f64>,
}

/// Wraps a model and integrates the quaternions of its [`Spin`]s relative to their steady
/// spin (module docs). Its unknowns λ̃ and w̃ replace λ and w of each spinning body; every
/// other unknown, the outputs, the parameters and the differential flags are the wrapped
/// model's. The spin reference is fixed when the wrapper is made.
#[derive(Debug)]
pub struct CoRotating<M> {
    inner: M,
    spins: Vec<Spin>,
    roles: Vec<Role>,
    pattern: CscPattern,
    terms: Terms,
    work: RefCell<Work>,
}

impl<M: Model> CoRotating<M> {
    /// The wrapper of `inner` with `spins` (groups of four unknowns that do not overlap).
    pub fn new(inner: M, spins: Vec<Spin>) -> Result<Self, ModelError> {
        let n = inner.n_unknowns();
        let pattern = inner.pattern();
        if pattern.n_rows() != n || pattern.n_cols() != n {
            return Err(ModelError::new(format!(
                "the model's pattern is {}×{}, not {n}×{n}",
                pattern.n_rows(),
                pattern.n_cols()
            )));
        }
        // Each entry expands into at most 4 rows × 16 terms, indexed by u32.
        if u32::try_from(pattern.nnz().saturating_mul(64)).is_err() {
            return Err(ModelError::new(
                "the model's pattern is too large".to_string(),
            ));
        }
        let mut roles = vec![Role::Plain; n];
        for (s, spin) in spins.iter().enumerate() {
            let axis_norm = spin.axis.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(spin.omega.is_finite() && (axis_norm - 1.0).abs() <= 1e-12) {
                return Err(ModelError::new(format!(
                    "spin {s}: the rate must be finite and the axis a unit vector"
                )));
            }
            for k in 0..4 {
                for (index, role) in [
                    (spin.lambda.saturating_add(k), Role::Lambda(s, k)),
                    (spin.rate.saturating_add(k), Role::Rate(s, k)),
                ] {
                    match roles.get_mut(index) {
                        Some(r @ Role::Plain) => *r = role,
                        Some(_) => {
                            return Err(ModelError::new(format!(
                                "spin {s}: unknown {index} is in two groups of four"
                            )));
                        }
                        None => {
                            return Err(ModelError::new(format!(
                                "spin {s}: unknown {index} is past the model's {n}"
                            )));
                        }
                    }
                }
            }
        }
        let (pattern, terms) = expand(inner.pattern(), &roles, &spins)
            .map_err(|e| ModelError::new(format!("the co-rotating pattern: {e}")))?;
        let nnz = inner.pattern().nnz();
        let work = RefCell::new(Work {
            y: vec![0.0; n],
            yp: vec![0.0; n],
            r: vec![0.0; n],
            a: vec![0.0; nnz],
            rates: vec![0.0; nnz],
            coefs: vec![1.0; 1 + 48 * spins.len()],
        });
        Ok(CoRotating {
            inner,
            spins,
            roles,
            pattern,
            terms,
            work,
        })
    }

    /// The wrapped model.
    pub fn inner(&self) -> &M {
        &self.inner
    }

    /// The spin matrices R(σ), Ṙ, R̈ at `t` into their slots of `coefs` ([`coef_slot`]).
    fn spin_coefs(&self, t: f64, coefs: &mut [f64]) {
        for (s, (_, matrices)) in each_spin(&self.spins, t).enumerate() {
            let slot = coef_slot(s, 0, 0, 0) as usize;
            coefs[slot..slot + 48].copy_from_slice(matrices.as_flattened().as_flattened());
        }
    }

    /// `S (A T + R Ṫ)` into `values`, from the wrapped model's `A` and `R` in its pattern
    /// (`rates` none: `S A T`), with the spin matrices in `coefs`.
    fn turn(&self, coefs: &[f64], a: &[f64], rates: Option<&[f64]>, values: &mut [f64]) {
        values.fill(0.0);
        for &(from, into) in &self.terms.copies {
            values[into as usize] = a[from as usize];
        }
        let of_rates = rates.map(|r| (&self.terms.of_rates, r));
        for (list, source) in std::iter::once((&self.terms.of_a, a)).chain(of_rates) {
            for term in list {
                let factor = coefs[term.row as usize] * coefs[term.col as usize];
                values[term.into as usize] += factor * source[term.from as usize];
            }
        }
    }

    /// The wrapped model's unknowns `(y, y')` from the wrapper's `(ỹ, ỹ')` at `t`.
    ///
    /// # Panics
    /// If a slice's length is not the number of unknowns.
    pub fn to_inner(&self, t: f64, y: &[f64], yp: &[f64], y_out: &mut [f64], yp_out: &mut [f64]) {
        y_out.copy_from_slice(y);
        yp_out.copy_from_slice(yp);
        for (spin, [p, pd, pdd]) in each_spin(&self.spins, t) {
            let l = group(y, spin.lambda);
            let w = group(y, spin.rate);
            let lp = group(yp, spin.lambda);
            let wp = group(yp, spin.rate);
            // Seven products: Ṗ λ̃ serves λ and λ', and Ṗ (w̃ + λ̃') the two Ṗ terms of w'.
            let (p_l, pd_l, pdd_l) = (times(&p, l), times(&pd, l), times(&pdd, l));
            let (p_w, p_lp, p_wp) = (times(&p, w), times(&p, lp), times(&p, wp));
            let pd_w_lp = times(&pd, plus(w, lp));
            for k in 0..4 {
                y_out[spin.lambda + k] = p_l[k];
                y_out[spin.rate + k] = p_w[k] + pd_l[k];
                yp_out[spin.lambda + k] = p_lp[k] + pd_l[k];
                yp_out[spin.rate + k] = p_wp[k] + pd_w_lp[k] + pdd_l[k];
            }
        }
    }

    /// The inverse of [`CoRotating::to_inner`]: `(ỹ, ỹ')` from the wrapped model's `(y, y')`.
    fn inner_to_own(&self, t: f64, y: &mut [f64], yp: &mut [f64]) {
        for (spin, [p, pd, pdd]) in each_spin(&self.spins, t) {
            // Pᵀ x, and the products of P's derivatives with the new values.
            let back = |x: [f64; 4]| -> [f64; 4] {
                std::array::from_fn(|j| (0..4).map(|k| p[k][j] * x[k]).sum())
            };
            let l = back(group(y, spin.lambda));
            let pd_l = times(&pd, l);
            let w = back(minus(group(y, spin.rate), pd_l));
            let lp = back(minus(group(yp, spin.lambda), pd_l));
            let rest = minus(group(yp, spin.rate), times(&pd, w));
            let rest = minus(rest, times(&pdd, l));
            let wp = back(minus(rest, times(&pd, lp)));
            for k in 0..4 {
                y[spin.lambda + k] = l[k];
                y[spin.rate + k] = w[k];
                yp[spin.lambda + k] = lp[k];
                yp[spin.rate + k] = wp[k];
            }
        }
    }
}

/// Each spin with its P, Ṗ and P̈ at `t`, computed once for a run of spins that share Ω and a
/// (a shaft's nodes; computed per spin, the sines and cosines took about 3 % of the pump's run).
fn each_spin(spins: &[Spin], t: f64) -> impl Iterator<Item = (&Spin, [[[f64; 4]; 4]; 3])> {
    let mut last: Option<(&Spin, [[[f64; 4]; 4]; 3])> = None;
    spins.iter().map(move |spin| {
        let matrices = match last {
            Some((prev, m)) if prev.omega == spin.omega && prev.axis == spin.axis => m,
            _ => spin.matrices(t),
        };
        last = Some((spin, matrices));
        (spin, matrices)
    })
}

fn group(x: &[f64], at: usize) -> [f64; 4] {
    [x[at], x[at + 1], x[at + 2], x[at + 3]]
}

/// `M x` for a 4 × 4 `M` (inlined: called out of line, the calls cost what the products do).
#[inline(always)]
fn times(m: &[[f64; 4]; 4], x: [f64; 4]) -> [f64; 4] {
    m.map(|row| row[0] * x[0] + row[1] * x[1] + row[2] * x[2] + row[3] * x[3])
}

/// `a + b`.
#[inline(always)]
fn plus(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    std::array::from_fn(|k| a[k] + b[k])
}

/// `a − b`.
fn minus(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    std::array::from_fn(|k| a[k] - b[k])
}

/// The wrapper's pattern and the terms of its Jacobian's entries, from the wrapped pattern.
/// Factors that are zero at all times ([`always_zero`]) make no term and no entry.
fn expand(
    inner: &CscPattern,
    roles: &[Role],
    spins: &[Spin],
) -> Result<(CscPattern, Terms), PatternError> {
    const ONE: u32 = 0;
    /// (unknown or row, its factor's slot)
    type Factors = Vec<(usize, u32)>;
    // (index, factor) pairs through the factor of R(σ)'s derivative `order`, entry [k][j].
    let through = |s: usize, order: usize, k: usize, at: usize| {
        (0..4)
            .filter(move |&j| !always_zero(spins[s].axis, k, j))
            .map(move |j| (at + j, coef_slot(s, order, k, j)))
    };
    // The unknowns ỹ_c̃ that y_c depends on through T (and through Ṫ), with the factor.
    let columns = |c: usize| -> (Factors, Factors) {
        match roles[c] {
            Role::Plain => (vec![(c, ONE)], Vec::new()),
            Role::Lambda(s, k) => {
                let l = spins[s].lambda;
                (through(s, 0, k, l).collect(), through(s, 1, k, l).collect())
            }
            Role::Rate(s, k) => {
                let (l, w) = (spins[s].lambda, spins[s].rate);
                let t = through(s, 0, k, w).chain(through(s, 1, k, l));
                let td = through(s, 1, k, w).chain(through(s, 2, k, l));
                (t.collect(), td.collect())
            }
        }
    };
    // The rows r̃ that row r goes into through S = Pᵀ: r̃_j = Σ_k P[k][j] r_k.
    let rows = |r: usize| -> Factors {
        match roles[r] {
            Role::Plain => vec![(r, ONE)],
            Role::Lambda(s, k) => through(s, 0, k, spins[s].lambda).collect(),
            Role::Rate(s, k) => through(s, 0, k, spins[s].rate).collect(),
        }
    };
    // (row, column, term, from J_y')
    let mut raw = Vec::new();
    for c in 0..inner.n_cols() {
        let (t, td) = columns(c);
        for from in inner.col_range(c) {
            let r = inner.row_idx()[from];
            for (rr, rc) in rows(r) {
                for (list, rates) in [(&t, false), (&td, true)] {
                    for &(cc, cf) in list {
                        let term = Term {
                            from: from as u32,
                            into: 0,
                            row: rc,
                            col: cf,
                        };
                        raw.push((rr, cc, term, rates));
                    }
                }
            }
        }
    }
    let pattern = CscPattern::from_entries(inner.n_cols(), raw.iter().map(|e| (e.0, e.1)))?;
    let mut terms = Terms::default();
    for (r, c, mut term, rates) in raw {
        term.into = pattern
            .find(r, c)
            .ok_or(PatternError::RowOutOfRange { col: c, row: r })? as u32;
        match (rates, term.row, term.col) {
            (false, ONE, ONE) => terms.copies.push((term.from, term.into)),
            (false, ..) => terms.of_a.push(term),
            (true, ..) => terms.of_rates.push(term),
        }
    }
    Ok((pattern, terms))
}

impl<M: Model> Model for CoRotating<M> {
    fn n_unknowns(&self) -> usize {
        self.inner.n_unknowns()
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let mut work = self.work.borrow_mut();
        let Work {
            y: yi,
            yp: ypi,
            r: ri,
            ..
        } = &mut *work;
        self.to_inner(t, y, yp, yi, ypi);
        self.inner.residual(t, yi, ypi, ri);
        r.copy_from_slice(ri);
        for (spin, [p, ..]) in each_spin(&self.spins, t) {
            for at in [spin.lambda, spin.rate] {
                let x = group(ri, at);
                for j in 0..4 {
                    r[at + j] = (0..4).map(|k| p[k][j] * x[k]).sum();
                }
            }
        }
    }

    fn pattern(&self) -> &CscPattern {
        &self.pattern
    }

    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        let mut work = self.work.borrow_mut();
        let Work {
            y: yi,
            yp: ypi,
            a,
            rates,
            coefs,
            ..
        } = &mut *work;
        self.to_inner(t, y, yp, yi, ypi);
        // A = J_y + c J_y', from one evaluation of the parts, or else from two of the
        // wrapped model's Jacobian: J_y' = (A − J_y)/c, and when c is 0, A = J_y and
        // J_y' = (J_y + J_y') − J_y.
        if self.inner.jacobian_parts(t, yi, ypi, a, rates) {
            for (a, r) in a.iter_mut().zip(rates.iter()) {
                *a += cj * r;
            }
        } else if cj == 0.0 {
            self.inner.jacobian(t, yi, ypi, 0.0, a);
            self.inner.jacobian(t, yi, ypi, 1.0, rates);
            for (r, a) in rates.iter_mut().zip(a.iter()) {
                *r -= a;
            }
        } else {
            self.inner.jacobian(t, yi, ypi, cj, a);
            self.inner.jacobian(t, yi, ypi, 0.0, rates);
            for (r, a) in rates.iter_mut().zip(a.iter()) {
                *r = (a - *r) / cj;
            }
        }
        self.spin_coefs(t, coefs);
        self.turn(coefs, a, Some(rates), values);
    }

    /// `∂F̃/∂ỹ = S (J_y T + J_y' Ṫ)` and `∂F̃/∂ỹ' = S J_y' T` from one evaluation of the wrapped
    /// model's parts, if it gives them.
    fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        jy: &mut [f64],
        jp: &mut [f64],
    ) -> bool {
        let mut work = self.work.borrow_mut();
        let Work {
            y: yi,
            yp: ypi,
            a,
            rates,
            coefs,
            ..
        } = &mut *work;
        self.to_inner(t, y, yp, yi, ypi);
        if !self.inner.jacobian_parts(t, yi, ypi, a, rates) {
            return false;
        }
        self.spin_coefs(t, coefs);
        self.turn(coefs, a, Some(rates), jy);
        self.turn(coefs, rates, None, jp);
        true
    }

    fn differential(&self) -> &[bool] {
        self.inner.differential()
    }

    /// The wrapped model's groups but those of the spinning bodies' λ̃ and w̃, which are
    /// weighed component by component (module docs).
    fn norm_groups(&self) -> Vec<std::ops::Range<usize>> {
        let spinning = |r: &std::ops::Range<usize>| {
            self.spins.iter().any(|s| {
                [s.lambda, s.rate]
                    .iter()
                    .any(|&at| r.start < at.saturating_add(4) && at < r.end)
            })
        };
        self.inner
            .norm_groups()
            .into_iter()
            .filter(|r| !spinning(r))
            .collect()
    }

    /// The wrapped model's: a spinning body's kinematic rows keep their form,
    /// `Pᵀ(λ' − w − Φ_λᵀη) = λ̃' − w̃ − PᵀΦ_λᵀη`, so their entries on w̃ are `Pᵀ(−I)P = −I`
    /// (to round-off, in a 4 × 4 block of the pattern).
    fn kinematic_pairs(&self) -> Vec<(usize, usize)> {
        self.inner.kinematic_pairs()
    }

    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let (mut y, mut yp) = self.inner.initial(t0)?;
        self.inner_to_own(t0, &mut y, &mut yp);
        Ok((y, yp))
    }

    fn n_outputs(&self) -> usize {
        self.inner.n_outputs()
    }

    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let mut work = self.work.borrow_mut();
        let Work { y: yi, yp: ypi, .. } = &mut *work;
        self.to_inner(t, y, yp, yi, ypi);
        self.inner.outputs(t, yi, ypi, out);
    }

    fn unknown_names(&self) -> Vec<String> {
        let mut names = self.inner.unknown_names();
        for (name, role) in names.iter_mut().zip(&self.roles) {
            if *role != Role::Plain {
                name.push_str(" (co-rotating)");
            }
        }
        names
    }

    fn output_names(&self) -> Vec<String> {
        self.inner.output_names()
    }

    fn param_names(&self) -> Vec<String> {
        self.inner.param_names()
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        self.inner.set_param(name, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// λ̃ ⊗ σ = R(σ) λ̃, and Ṗ, P̈ are the time derivatives of P (central differences).
    #[test]
    fn the_spin_matrices_are_right_multiplication_and_its_derivatives() {
        let spin = Spin {
            axis: [0.6, 0.0, 0.8],
            omega: 7.0,
            ..spin_x()
        };
        let p = [0.3, -0.5, 0.7, 0.2];
        let (t, h) = (0.37, 1e-5);
        let [m, md, mdd] = spin.matrices(t);
        let (s, c) = (0.5 * 7.0 * t).sin_cos();
        let sigma = [c, 0.6 * s, 0.0, 0.8 * s];
        let expected = quat_mul(p, sigma);
        for k in 0..4 {
            let got: f64 = (0..4).map(|j| m[k][j] * p[j]).sum();
            assert!((got - expected[k]).abs() < 1e-15);
        }
        let [before, before_d, _] = spin.matrices(t - h);
        let [after, after_d, _] = spin.matrices(t + h);
        for k in 0..4 {
            for j in 0..4 {
                let d = (after[k][j] - before[k][j]) / (2.0 * h);
                let dd = (after_d[k][j] - before_d[k][j]) / (2.0 * h);
                assert!((d - md[k][j]).abs() < 1e-8, "Ṗ[{k}][{j}]");
                assert!((dd - mdd[k][j]).abs() < 1e-7, "P̈[{k}][{j}]");
            }
        }
    }

    /// The rotation matrix (body to world) of a unit quaternion, the textbook formula.
    fn rotation(q: [f64; 4]) -> [[f64; 3]; 3] {
        let [w, x, y, z] = q;
        [
            [
                w * w + x * x - y * y - z * z,
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                w * w - x * x + y * y - z * z,
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                w * w - x * x - y * y + z * z,
            ],
        ]
    }

    /// λ̃ ⊗ σ is the rotation A(λ̃) A(σ): first the spin about the body-frame axis a (which
    /// A(σ) keeps), then the body's rotation λ̃. So a body whose λ̃ stays put spins about its
    /// own axis a, which is what `Spin` means.
    #[test]
    fn the_spin_acts_in_the_body_frame() {
        let spin = Spin {
            axis: [0.0, 0.6, 0.8],
            ..spin_x()
        };
        let t = 0.41;
        let (s, c) = (0.5 * spin.omega * t).sin_cos();
        let sigma = [c, 0.0, 0.6 * s, 0.8 * s];
        let n = (0.3f64 * 0.3 + 0.5 * 0.5 + 0.7 * 0.7 + 0.2 * 0.2).sqrt();
        let body = [0.3 / n, -0.5 / n, 0.7 / n, 0.2 / n];
        let p = spin.matrices(t)[0];
        let product: [f64; 4] = std::array::from_fn(|k| (0..4).map(|j| p[k][j] * body[j]).sum());
        let (a, b, ab) = (rotation(body), rotation(sigma), rotation(product));
        for i in 0..3 {
            for j in 0..3 {
                let want: f64 = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                assert!((ab[i][j] - want).abs() < 1e-14, "A(λ̃ ⊗ σ)[{i}][{j}]");
            }
            let turned: f64 = (0..3).map(|k| b[i][k] * spin.axis[k]).sum();
            assert!((turned - spin.axis[i]).abs() < 1e-15, "A(σ) a = a");
        }
    }

    /// A model of `n` unknowns with a dense pattern (the wrapper's checks need no physics).
    struct Unknowns(usize, CscPattern);

    impl Model for Unknowns {
        fn n_unknowns(&self) -> usize {
            self.0
        }
        fn residual(&self, _t: f64, _y: &[f64], yp: &[f64], r: &mut [f64]) {
            r.copy_from_slice(yp);
        }
        fn pattern(&self) -> &CscPattern {
            &self.1
        }
        fn jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], cj: f64, values: &mut [f64]) {
            values.fill(cj);
        }
        fn differential(&self) -> &[bool] {
            &[]
        }
        /// Two quaternion-like groups and one of two unknowns.
        fn norm_groups(&self) -> Vec<std::ops::Range<usize>> {
            vec![0..4, 4..8, 8..10]
        }
        fn initial(&self, _t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
            Ok((vec![0.0; self.0], vec![0.0; self.0]))
        }
        fn n_outputs(&self) -> usize {
            0
        }
        fn outputs(&self, _t: f64, _y: &[f64], _yp: &[f64], _out: &mut [f64]) {}
        fn unknown_names(&self) -> Vec<String> {
            Vec::new()
        }
        fn output_names(&self) -> Vec<String> {
            Vec::new()
        }
        fn param_names(&self) -> Vec<String> {
            Vec::new()
        }
        fn set_param(&mut self, name: &str, _value: f64) -> Result<(), ParamError> {
            Err(ParamError::Unknown {
                name: name.into(),
                known: Vec::new(),
            })
        }
    }

    /// Spins that overlap, run past the unknowns, or have a bad axis or rate are refused with
    /// the reason.
    #[test]
    fn bad_spins_are_refused() {
        let spin = |lambda, rate, axis, omega| Spin {
            lambda,
            rate,
            axis,
            omega,
        };
        let x = [1.0, 0.0, 0.0];
        let cases = [
            (
                vec![spin(0, 4, x, 3.0), spin(2, 8, x, 3.0)],
                "in two groups",
            ),
            (vec![spin(0, 2, x, 3.0)], "in two groups"),
            (vec![spin(0, 4, [f64::NAN; 3], 3.0)], "unit vector"),
            (vec![spin(0, 7, x, 3.0)], "past the model's 10"),
            (vec![spin(usize::MAX, 4, x, 3.0)], "past the model's 10"),
            (vec![spin(0, 4, [1.0, 1.0, 0.0], 3.0)], "unit vector"),
            (vec![spin(0, 4, x, f64::NAN)], "finite"),
        ];
        for (spins, reason) in cases {
            let model = Unknowns(10, CscPattern::dense(10));
            let error = CoRotating::new(model, spins)
                .err()
                .expect("refused")
                .to_string();
            assert!(error.contains(reason), "{error}");
        }
    }

    /// A body at unknowns 0..8 spinning about x.
    fn spin_x() -> Spin {
        Spin {
            lambda: 0,
            rate: 4,
            axis: [1.0, 0.0, 0.0],
            omega: 3.0,
        }
    }

    /// The wrapper weighs a spinning body's λ̃ and w̃ component by component and keeps the
    /// model's other norm groups; a finite-difference wrapper keeps them all.
    #[test]
    fn spinning_bodies_leave_the_norm_groups() {
        let spin = spin_x();
        let wrapped =
            CoRotating::new(Unknowns(10, CscPattern::dense(10)), vec![spin]).expect("a valid spin");
        assert_eq!(wrapped.norm_groups(), vec![8..10]);
        // Groups that only partly overlap a spin's blocks (2..6 and 6..10) go too.
        let shifted = Spin {
            lambda: 2,
            rate: 6,
            ..spin_x()
        };
        let wrapped = CoRotating::new(Unknowns(10, CscPattern::dense(10)), vec![shifted])
            .expect("a valid spin");
        assert!(wrapped.norm_groups().is_empty());
        let differences = crate::FiniteDifference::new(Unknowns(10, CscPattern::dense(10)));
        assert_eq!(differences.norm_groups(), vec![0..4, 4..8, 8..10]);
    }

    /// A body spinning at Ω about a: the spin read back from its initial values.
    #[test]
    fn a_spin_is_read_from_initial_values() {
        let (omega, a) = (5.0, [0.0, 0.6, 0.8]);
        let l = [0.9f64.sqrt(), 0.0, 0.1f64.sqrt(), 0.0];
        // λ' = ½ λ ⊗ [0, ω a].
        let w = quat_mul(l, [0.0, omega * a[0], omega * a[1], omega * a[2]]).map(|x| 0.5 * x);
        let y: Vec<f64> = l.iter().chain(&w).copied().collect();
        let spin = Spin::from_initial(&y, 0, 4).expect("spinning");
        assert!((spin.omega - omega).abs() < 1e-14);
        for (got, want) in spin.axis.iter().zip(a) {
            assert!((got - want).abs() < 1e-14);
        }
        assert_eq!(
            Spin::from_initial(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0, 4),
            None
        );
    }
}
