//! [`Options`] of the integrator and the absolute [`Tolerance`], with IDA's defaults.

use crate::linear::SolverChoice;

/// The absolute tolerance: one value for all unknowns, or one per unknown.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same absolute tolerance for every unknown.
    Scalar(f64),
    /// One absolute tolerance per unknown (length `n`).
    Vector(Vec<f64>),
}

impl Tolerance {
    /// The tolerance of unknown `i`.
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Tolerance::Scalar(a) => *a,
            Tolerance::Vector(v) => v[i],
        }
    }
}

/// Integrator settings. `Options::default()` gives IDA's defaults where IDA has them.
///
/// The local error of every accepted step satisfies `‖e‖_WRMS ≤ 1` with weights
/// `wᵢ = 1 / (rtol·|yᵢ| + atolᵢ)`, over the unknowns flagged differential.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance (default 1e-6).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-8 for all unknowns). Must be positive.
    pub atol: Tolerance,
    /// Maximum BDF order, 1 to 5 (default 5).
    pub max_order: usize,
    /// Maximum number of steps in one [`crate::Integrator::run`] (default 500 000).
    pub max_steps: usize,
    /// First step size; `None` lets the integrator choose (IDA's rule: `0.001·|t_out − t₀|`,
    /// reduced so that `‖h·y'₀‖_WRMS ≤ 0.5`).
    pub h_init: Option<f64>,
    /// Largest step size (default ∞).
    pub h_max: f64,
    /// Smallest step size before [`crate::IntegrateError::StepSizeTooSmall`] (default 0:
    /// only round-off relative to `t` limits it).
    pub h_min: f64,
    /// A time the integrator must not step past (the model may be undefined beyond it).
    /// Without it the last step may overshoot the last output time, which is then
    /// interpolated.
    pub t_stop: Option<f64>,
    /// Dense, sparse or automatic linear solver (default automatic).
    pub solver: SolverChoice,
    /// Check `F(t₀, y₀, y'₀) ≈ 0` before the first step (default true).
    pub check_initial: bool,
    /// Newton iterations per attempt (IDA's `maxcor`, default 4).
    pub max_newton_iterations: usize,
    /// Newton convergence failures allowed in one step (IDA's `maxncf`, default 10).
    pub max_convergence_failures: usize,
    /// Error test failures allowed in one step (IDA's `maxnef`, default 10).
    pub max_error_test_failures: usize,
    /// Newton convergence constant: iterate until the estimated remaining correction is
    /// below this in the WRMS norm (IDA's `epcon`, default 0.33).
    pub newton_tolerance: f64,
    /// Polish the corrector at accepted steps so that algebraic equations (the constraints
    /// of an index-2 model) hold to round-off (default false). Acts only on models with at
    /// least one algebraic unknown ([`crate::Model::differential`] `false`); others run
    /// exactly as without it.
    ///
    /// The corrector stops at IDA's convergence test, which leaves a remaining correction
    /// of up to `newton_tolerance` in the WRMS norm, so a constraint `Φ(q) = 0` is met only
    /// to about `‖Φ_q‖·0.33·(rtol |q| + atol)`. With polishing, after the error test has
    /// passed, up to 3 more full Newton iterations are taken, until the correction is at
    /// round-off (`‖δ‖ ≤ 10 ε ‖y‖`) or stops shrinking. The iteration matrix
    /// `J = ∂F/∂y + c_j ∂F/∂y'` in hand is kept if it contracts by at least 10⁻³ in the
    /// first polishing iteration; otherwise (a nonlinear model with `J` from an earlier step: on an index-2
    /// model that iteration is slow, see the `Integrator` docs) it is re-evaluated and
    /// refactorised at the corrected solution, and Newton's quadratic rate takes the
    /// tolerance level to round-off in one or two iterations. The new `J` serves the next
    /// steps too.
    ///
    /// Cost per accepted step: one to three residual evaluations and linear solves, plus
    /// one Jacobian evaluation and factorisation when the matrix in hand is not good
    /// enough (most steps of a nonlinear model). The cleaner corrector solutions make the
    /// error estimates less noisy, so fewer steps are taken. Measured (crate README,
    /// `benches/polish.rs`): the GGL pendulum takes about 45 % fewer steps for 0.95–1.12×
    /// the wall time; Robertson with its algebraic unknown flagged 1.6–1.7×; a nearly
    /// linear chain with one unknown flagged algebraic 0.95–1.4×. On a large rotating model
    /// the matrix in hand almost never contracts fast enough, so every step pays a Jacobian
    /// and a factorisation: the maglev pump (314 unknowns, 3000 rpm) ran 9.3× slower with
    /// it (0.05 s: 1.38 s against 0.148 s wall, 1593 against 64 Jacobians). Hence off by
    /// default: turn it on when the constraints must hold below the tolerance.
    pub polish_algebraic: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-8),
            max_order: 5,
            max_steps: 500_000,
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            t_stop: None,
            solver: SolverChoice::Auto,
            check_initial: true,
            max_newton_iterations: 4,
            max_convergence_failures: 10,
            max_error_test_failures: 10,
            newton_tolerance: 0.33,
            polish_algebraic: false,
        }
    }
}

impl Options {
    /// Default options with these tolerances.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol: Tolerance::Scalar(atol),
            ..Self::default()
        }
    }

    /// Checks the options against a model of `n` unknowns.
    pub(crate) fn validate(&self, n: usize) -> Result<(), String> {
        if !(self.rtol.is_finite() && self.rtol >= 0.0) {
            return Err(format!("rtol must be finite and >= 0, got {}", self.rtol));
        }
        match &self.atol {
            Tolerance::Scalar(a) if !(a.is_finite() && *a > 0.0) => {
                return Err(format!("atol must be finite and > 0, got {a}"));
            }
            Tolerance::Vector(v) if v.len() != n => {
                return Err(format!(
                    "atol has {} entries, the model {n} unknowns",
                    v.len()
                ));
            }
            Tolerance::Vector(v) => {
                if let Some((i, a)) = v
                    .iter()
                    .enumerate()
                    .find(|(_, a)| !(a.is_finite() && **a > 0.0))
                {
                    return Err(format!("atol[{i}] must be finite and > 0, got {a}"));
                }
            }
            _ => {}
        }
        if !(1..=5).contains(&self.max_order) {
            return Err(format!("max_order must be 1..=5, got {}", self.max_order));
        }
        if self.max_newton_iterations == 0 {
            return Err("max_newton_iterations must be at least 1".into());
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 || !self.h_min.is_finite() || self.h_min < 0.0 {
            return Err(format!(
                "need h_max > 0 and finite h_min >= 0, got h_max = {}, h_min = {}",
                self.h_max, self.h_min
            ));
        }
        if let Some(h) = self.h_init
            && !(h.is_finite() && h > 0.0)
        {
            return Err(format!("h_init must be finite and > 0, got {h}"));
        }
        if let Some(t) = self.t_stop
            && !t.is_finite()
        {
            return Err(format!("t_stop must be finite, got {t}"));
        }
        if self.newton_tolerance.is_nan() || self.newton_tolerance <= 0.0 {
            return Err("newton_tolerance must be > 0".into());
        }
        Ok(())
    }
}
