//! [`Options`] of the integrator and the absolute [`Tolerance`], with IDA's defaults.

use crate::linear::SolverChoice;
use crate::model::Model;

/// The absolute tolerance: one value for all unknowns, or one per unknown.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same absolute tolerance for every unknown.
    Scalar(f64),
    /// One absolute tolerance per unknown (length `n`).
    Vector(Vec<f64>),
}

impl Tolerance {
    /// `atol` for every unknown of `model` but the velocities its kinematic rows define
    /// ([`crate::Model::kinematic_pairs`]: the bodies' velocities and quaternion rates), which
    /// get `rate_atol`.
    ///
    /// The unknowns carry different units, and one `atol` in all of them asks far more of
    /// the velocities than of the positions: a velocity error `δv` in a motion at frequency
    /// `ω` moves its position by `δv/ω`. So `rate_atol = ω·atol`, with `ω` the lowest
    /// frequency whose motions the positions' `atol` must hold, asks about the same of both
    /// (as Modelica tools scale each state's tolerance by its `nominal` value). A heuristic,
    /// to check against a tighter run: on the pump the gaps stay within `atol`
    /// (`docs/performance.md`); on the rotating cantilever's impact, `ω` its first mode, the tip moved 1.4e-7 m from the
    /// scalar-`atol` run at 0.01 s.
    pub fn with_rates(model: &(impl Model + ?Sized), atol: f64, rate_atol: f64) -> Self {
        let mut tolerances = vec![atol; model.n_unknowns()];
        for (_, velocity) in model.kinematic_pairs() {
            // (A pair outside the unknowns is the model's error, reported where the
            // condensation checks the pairs.)
            if let Some(tolerance) = tolerances.get_mut(velocity) {
                *tolerance = rate_atol;
            }
        }
        Tolerance::Vector(tolerances)
    }

    /// The tolerance of unknown `i`.
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Tolerance::Scalar(a) => *a,
            Tolerance::Vector(v) => v[i],
        }
    }
}

/// The smallest relative tolerance the integrators accept: 100 ε ≈ 2.2e-14 (ε the unit
/// round-off of `f64`).
///
/// An unknown is computed to a few ulps of its value at best, and to more where it comes from
/// larger terms; a relative tolerance below about a hundred ulps asks the error test for less
/// than the rounding errors of the unknowns themselves, and the steps shrink until the run
/// fails. (RADAU5 refuses `rtol ≤ 10 ε`; CVODE and IDA stop with "too much accuracy
/// requested" once `ε ‖y‖` exceeds the tolerance.)
pub const MIN_RTOL: f64 = 100.0 * f64::EPSILON;

/// Whether `rtol` is a relative tolerance the integrators can reach (finite, at least
/// [`MIN_RTOL`]); the reason if not.
pub fn check_rtol(rtol: f64) -> Result<(), String> {
    if rtol.is_finite() && rtol >= MIN_RTOL {
        return Ok(());
    }
    Err(format!(
        "rtol must be a number of at least {MIN_RTOL:.1e} (100 ε, ε = {:.1e} the unit \
         round-off of f64), got {rtol}: below that the unknowns' own rounding errors exceed \
         what the error test asks, and the steps would shrink until the run fails",
        f64::EPSILON
    ))
}

/// The integration method of an [`crate::Integrator`], with the options that only it reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Variable-order (1–5), variable-step BDF after SUNDIALS IDA (the default).
    ///
    /// # The method
    ///
    /// History: the modified divided differences `φ₀ … φ_k` of the last `k + 1` solution
    /// values, with `ψᵢ = tₙ − tₙ₋ᵢ₋₁`. A step from `tₙ₋₁` to `tₙ = tₙ₋₁ + h` at order `k`:
    ///
    /// 1. Coefficients: `αᵢ = h/ψᵢ`, `βᵢ = βᵢ₋₁ ψᵢ₋₁/ψᵢ₋₁(old)`, `σᵢ = i! hⁱ/(ψ₀…ψᵢ₋₁)`,
    ///    `γᵢ = γᵢ₋₁ + αᵢ₋₁/h`; `φ*ᵢ = βᵢ φᵢ`. Leading coefficient `c_j = −αₛ/h`,
    ///    `αₛ = −Σ_{j=1..k} 1/j` (the fixed-leading-coefficient form).
    /// 2. Predictor: `y⁽⁰⁾ = Σ_{i=0..k} φ*ᵢ`, `y'⁽⁰⁾ = Σ_{i=1..k} γᵢ φ*ᵢ`.
    /// 3. Corrector: solve `G(y) = F(tₙ, y, y'⁽⁰⁾ + c_j (y − y⁽⁰⁾)) = 0` by modified Newton with
    ///    the iteration matrix `J = ∂F/∂y + c_j ∂F/∂y'` from an earlier `c_j,old`; the correction
    ///    is scaled by `2/(1 + c_j/c_j,old)` to make up for the stale `c_j`. `J` is re-evaluated
    ///    and refactorised only when `c_j/c_j,old ∉ [0.6, 1.667]`, or after a convergence failure
    ///    with an old `J`. Converged when `ρ/(1−ρ)·‖δ‖ ≤ 0.33` (`ρ` the estimated rate, `‖·‖` the
    ///    WRMS norm); at most 4 iterations; failure if `ρ > 0.9`.
    /// 4. Error test, on the differential unknowns only: with `e = y − y⁽⁰⁾`,
    ///    `C_k ‖e‖ ≤ 1`, `C_k = max(|α_k + αₛ − α⁰|, α_k)`, `α⁰ = −Σ_{i<k} αᵢ`.
    /// 5. Order and step selection from the estimates `ERK(k) = σ_k ‖e‖`,
    ///    `ERK(k−1) = σ_{k−1} ‖φ_k + e‖`, `ERK(k−2) = σ_{k−2} ‖φ_{k−1} + φ_k + e‖`,
    ///    `ERK(k+1) = ‖e − φ_{k+1}‖/(k+2)` with `TERK(q) = (q+1) ERK(q)`: lower the order if the
    ///    lower-order terms are smaller, raise it only after `k + 1` steps at constant step and
    ///    order; new step `h·r`, `r = (2 ERK + 10⁻⁴)^(−1/(k+1))`, doubled if `r ≥ 2`, kept if
    ///    `1 < r < 2`, reduced to `max(0.5, min(0.9, r))` if `r ≤ 1`. During the initial phase
    ///    the order is raised and the step doubled after every step until the first failure or
    ///    order reduction.
    /// 6. Polishing (when [`crate::BdfOptions::polish_algebraic`] is set and the model has
    ///    algebraic unknowns): after the error test has passed, up to 3 more full Newton
    ///    iterations `y ← y − J⁻¹ G(y)` (no `2/(1+ratio)` scaling), until the correction
    ///    reaches round-off (`‖δ‖ ≤ 10 ε ‖y‖`) or stops shrinking (`‖δ‖ > ‖δ_prev‖/4`; a
    ///    correction that does not shrink at all is not applied). A matrix reused from an
    ///    earlier step is kept if the first polishing correction is at most 10⁻³ of the last
    ///    corrector correction, or at round-off (a linear model with `c_j` unchanged);
    ///    otherwise `J` is re-evaluated and refactorised at the current iterate and the same
    ///    residual solved again. (On an index-2 model a `J` from an earlier step contracts
    ///    slowly, at any `c_j` ratio: its constraint gradient is off by the motion since, and
    ///    the multipliers amplify that error by `c_j`; a `J` at the converged solution gives
    ///    Newton's quadratic rate.) The algebraic equations (the constraints of an index-2
    ///    model) then hold to round-off at every accepted step instead of to a fraction of the
    ///    tolerance.
    /// 7. Failures: an error test failure retries with `r = 0.9 (2 ERK + 10⁻⁴)^(−1/(k+1))`
    ///    clamped to `[0.25, 0.9]` (first failure), `r = 0.25` (second), order 1 and `r = 0.25`
    ///    (later ones); a Newton failure retries with `r = 0.25`.
    ///
    /// The first step size follows IDA: `h₀ = 0.001·|t_out − t₀|`, reduced so that
    /// `‖h₀ y'₀‖ ≤ 0.5`. Before it, `F(t₀, y₀, y'₀)` is evaluated and the Newton correction it
    /// asks for at `c_j = 1/h₀` must be below the Newton tolerance, or the run stops with
    /// [`crate::IntegrateError::InconsistentInitialValues`]; that factorisation serves the first step.
    ///
    /// # Departures from IDA
    ///
    /// * In the Newton convergence norm the algebraic unknowns (flagged `false` by
    ///   [`crate::Model::differential`]) are weighted by `min(1, h)`: index-2 multipliers absorb the
    ///   round-off `ε c_j |y|` of `y'`, which otherwise stalls Newton at small steps and tight
    ///   absolute tolerances (the scaling RADAU5 applies to index-2 variables). An index-1
    ///   algebraic unknown (a bearing's control signal) is weighted so too; its row is solved
    ///   with the differential unknowns it is a function of.
    /// * A correction counts in the Newton convergence norm only by how far it exceeds its
    ///   round-off: the correction that the rounding errors of one residual evaluation ask
    ///   for (`ε Σⱼ |Jᵢⱼ| |yⱼ|` per row, solved with the iteration matrix at each
    ///   factorisation), times 4. At tolerances near round-off the multipliers, and the
    ///   velocities of light bodies on stiff springs, have more noise than their absolute
    ///   tolerance, and without the floor the iteration stalls on it (IDA and RADAU5 leave
    ///   that to the user's choice of tolerances).
    /// * Polishing (step 6) is not in IDA, which leaves the corrector at its convergence test.
    /// * A NaN or infinity from the residual or the Jacobian stops the run at once with
    ///   [`crate::IntegrateError::NonFiniteResidual`] / [`crate::IntegrateError::NonFiniteJacobian`] (IDA
    ///   would treat a "recoverable" residual error by cutting the step).
    /// * A singular iteration matrix is handled like a Newton failure (the step is cut by 4);
    ///   after `max_convergence_failures` of them the run stops with
    ///   [`crate::IntegrateError::SingularJacobian`].
    ///
    /// Output at any `t ∈ [tₙ − h, tₙ]` comes from the interpolating polynomial of the history
    /// ([`crate::Integrator::interpolate`]); steps are never shortened to hit output times (only
    /// `t_stop`).
    ///
    /// All work arrays are allocated by [`crate::Integrator::new`]; [`crate::Integrator::step`],
    /// [`crate::Integrator::interpolate`] and [`crate::Integrator::run`] with a non-allocating sink do not
    /// allocate.
    Bdf(BdfOptions),
    /// The 3-stage Radau IIA collocation method, order 5 and L-stable, after RADAU5.
    ///
    /// # The method
    ///
    /// A step from `(tₙ, yₙ, y'ₙ)` of size `h` solves for the stage increments
    /// `Zᵢ = Yᵢ − yₙ`, `i = 1, 2, 3`:
    ///
    /// ```text
    /// F(tₙ + cᵢ h, yₙ + Zᵢ, Y'ᵢ) = 0,   Y'ᵢ = (1/h) Σⱼ Wᵢⱼ Zⱼ,   W = A⁻¹
    /// ```
    ///
    /// and sets `yₙ₊₁ = yₙ + Z₃`, `y'ₙ₊₁ = Y'₃` (the method is stiffly accurate). It is
    /// L-stable and of order 5 for the differential unknowns of an index-2 system (order 3 for
    /// the index-2 multipliers), so lightly damped stiff modes neither limit the step nor ring.
    ///
    /// * **Newton.** The simplified Newton matrix `I ⊗ J_y + (W/h) ⊗ J_p` (`J_y = ∂F/∂y`,
    ///   `J_p = ∂F/∂y'` at one point of the step, see below) splits in `W`'s eigenbasis into a real matrix
    ///   `E₁ = J_y + (γ/h) J_p` and a complex one `E₂ = J_y + ((α − iβ)/h) J_p` of size `n`:
    ///   per iteration three residuals, one real and one complex solve. `J_y` and `J_p` are
    ///   kept apart, so that `E₁` and `E₂` can be refactorised for a new `h` without a new
    ///   Jacobian: from one evaluation of [`crate::Model::jacobian_parts`], or, for a model
    ///   without it, from [`crate::Model::jacobian`]'s `J_y + c J_p` at `c = γ/h` and
    ///   `c = α/h`, `J_p` their difference over `(γ − α)/h`. The Jacobian is evaluated in the middle of the step, at `tₙ + h/2` on the
    ///   starting values' polynomial: on a spinning rotor `J` turns with the rotor, and the
    ///   middle is nearest to all three stages (measured on the pump's first second: 1242
    ///   steps and 562 Newton failures, against 1556 and 719 with `J` at `tₙ`). Convergence and the early rejection of slow iterations follow RADAU5 (rate
    ///   `θ`, stop when `θ/(1−θ)·‖ΔZ‖ ≤ κ`, `κ = max(10ε/rtol', min(0.03, √rtol'))`, at most 7
    ///   iterations); the norm is the WRMS norm over all `3n` increments with the algebraic
    ///   unknowns weighted by `min(1, h)`, each counted only above its round-off, as the BDF
    ///   integrator does (see its departures from IDA).
    /// * **Error estimate** (RADAU5's, for `F = J_p y' − f`): `e = E₁⁻¹ J_p (y'ₙ + Σ dᵢ Zᵢ/h)`,
    ///   over the differential unknowns; on the first step and after a rejection, if `‖e‖ ≥ 1`,
    ///   refined once as `e = E₁⁻¹ (J_p (y'ₙ + Σ dᵢ Zᵢ/h) − F(tₙ, yₙ + e, y'ₙ))`. The estimate is
    ///   `O(h⁴)`, so, as RADAU5 does, the tolerances are mapped to `rtol' = 0.1 rtol^(2/3)`,
    ///   `atol' = atol·rtol'/rtol`, which makes the global error track the requested `rtol`.
    /// * **Step size**: `h_new = h·min(8, max(1/5, fac/‖e‖^(1/4)))`, `fac = 0.9(1 + 2·7)/(k + 2·7)`
    ///   after `k` Newton iterations, with Gustafsson's predictive controller after accepted
    ///   steps. `h` and the factorisations are kept when `h_new/h` is within
    ///   `keep_step` (default `[1, 1.2]`) and Newton contracted by
    ///   `θ ≤ jacobian_reuse` (default 0.001); the Jacobian is kept when `θ` is that
    ///   small. With `costs`, each is renewed within those limits once keeping it has
    ///   cost more Newton iterations than renewing it would.
    /// * **Starting values** for Newton: the collocation polynomial of the last step, extrapolated;
    ///   on the first step `Zᵢ = cᵢ h y'₀`. The same polynomial (through `yₙ₋₁` and the three
    ///   stages) gives the output between steps ([`crate::Integrator::interpolate`]).
    /// * **Failures**: a Newton failure halves `h`, one that converges too slowly takes the
    ///   factor RADAU5 predicts; an error-test failure takes `h_new` (`h/10` on the first
    ///   step); each re-evaluates the Jacobian unless it is fresh.
    ///
    /// Each step costs a Jacobian evaluation (one `jacobian_parts`, or two `jacobian`s of a
    /// model without parts) and a real and a complex factorisation
    /// unless the Jacobian can be kept, which RADAU5's rule allows only when Newton
    /// contracts fast; the method pays off when its longer steps (it is not held back by
    /// lightly damped stiff modes, as BDF of orders 3–5 is) outweigh that.
    ///
    /// The options used: `rtol` (at least [`MIN_RTOL`], as for BDF; RADAU5 requires 10 ε), `atol`,
    /// `max_steps`, `h_init`, `h_max`, `h_min`, `t_stop`, `solver` (for `E₁`; `E₂` always
    /// uses the complex sparse LU), `check_initial`,
    /// `max_convergence_failures`, `max_error_test_failures` and its own [`RadauOptions`].
    Radau5(RadauOptions),
}

impl Default for Method {
    /// BDF with its defaults.
    fn default() -> Self {
        Method::Bdf(BdfOptions::default())
    }
}

impl Method {
    /// BDF with its defaults.
    pub fn bdf() -> Self {
        Method::Bdf(BdfOptions::default())
    }

    /// Radau IIA with RADAU5's defaults.
    pub fn radau5() -> Self {
        Method::Radau5(RadauOptions::default())
    }

    /// Whether it is Radau IIA.
    pub fn is_radau(&self) -> bool {
        matches!(self, Method::Radau5(_))
    }
}

/// The options of [`Method::Bdf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BdfOptions {
    /// Maximum BDF order, 1 to 5 (default 5).
    pub max_order: usize,
    /// Newton iterations per attempt (IDA's `maxcor`, default 4).
    pub max_newton_iterations: usize,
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

impl Default for BdfOptions {
    fn default() -> Self {
        BdfOptions {
            max_order: 5,
            max_newton_iterations: 4,
            newton_tolerance: 0.33,
            polish_algebraic: false,
        }
    }
}

/// The options of [`Method::Radau5`]: when it renews its step size and its Jacobian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadauOptions {
    /// Radau IIA keeps its Jacobian for the next step when the Newton iteration of the step
    /// just accepted contracted at least this fast (RADAU5's `THET`, default 0.001; RADAU5
    /// advises about 0.1 when a Jacobian costs much against a step). Must be in [0, 1).
    ///
    /// On the maglev pump with co-rotating unknowns ([`crate::CoRotating`]), the first
    /// second of the fixed deck: 0.001 gives 926 steps, 352 Jacobians and 693
    /// factorisations; 0.01 gives 933, 120 and 485; 0.1 gives 970, 29 and 241. In the
    /// inertial unknowns the iteration matrix turns with the rotor, and 0.1 took 1.7× the
    /// steps from Newton failures.
    pub jacobian_reuse: f64,
    /// Radau IIA keeps its step size, and so its factorisations, when the size proposed
    /// after an accepted step is within this range of it, `[lo, hi]` with `lo ≤ 1 ≤ hi`, and
    /// Newton contracted fast enough to keep the Jacobian (`jacobian_reuse`); RADAU5's
    /// `WORK(5)`, `WORK(6)`, default `[1, 1.2]`. RADAU5 suggests `[0.99, 2]` for large
    /// systems, where a factorisation costs much against a Newton iteration: a step a little
    /// longer than proposed stays under the error test's control, and one shorter than
    /// allowed costs steps, not accuracy.
    ///
    /// Steps, factorisations and thousands of residual evaluations on the maglev pump in
    /// co-rotating unknowns over 10.5 s (`mbd simulate maglev_pump --t-end 10.5 --dt-out 0.01
    /// --method radau --frame co-rotating --jacobian-reuse 0.1 --set deck_start=1.5
    /// --keep-step LO,HI`, and
    /// `--set pitch=0.5235987755982988` or `--set roll=0.5235987755982988` for the moving
    /// decks; a real and a complex factorisation cost about six Newton iterations of three
    /// residuals there):
    ///
    /// | range | fixed deck | pitching deck | rolling deck |
    /// |---|---|---|---|
    /// | `[1, 1.2]` | 7514, 237, 44.9 | 7102, 688, 45.6 | 7408, 489, 64.0 |
    /// | `[0.9, 1.2]` | 6815, 179, 40.7 | 6986, 466, 44.9 | 7079, 220, 61.6 |
    /// | `[0.95, 1.5]` | 7603, 98, 48.8 | 7234, 353, 46.4 | 8085, 131, 68.9 |
    /// | `[0.99, 2]` | 7512, 33, 44.7 | 7327, 299, 46.4 | 8763, 71, 71.9 |
    ///
    /// `[0.99, 2]` ran each deck 10–29 % faster than the default, cases interleaved. But a
    /// window alone can hold the step under what the error test allows for a whole run (the
    /// rolling deck's 8763 steps against 7079); `mbd pump` now uses `[0.9, 2]` with
    /// [`RadauOptions::costs`], which end that: 6978, 7016 and 6954 steps.
    pub keep_step: [f64; 2],
    /// What Radau IIA's renewals cost, for rules that weigh them against the work they save
    /// (default `None`: RADAU5's rules, [`RadauOptions::jacobian_reuse`] and
    /// [`RadauOptions::keep_step`] alone). With costs, those two stay limits, and within
    /// them Radau also renews when keeping has cost more than renewing would:
    ///
    /// * **The step size.** A step `h` kept under the proposed `h_new` loses the part
    ///   `1 − h/h_new` of its `k` Newton iterations. When the iterations lost since the last
    ///   factorisation add up to more than [`RadauCosts::factorisation`], Radau takes `h_new`
    ///   and refactorises.
    /// * **The Jacobian.** A step that needs `k` Newton iterations where the fewest since the
    ///   last Jacobian was `k₀` loses `k − k₀`. When the iterations lost since that Jacobian
    ///   add up to more than [`RadauCosts::jacobian`] plus [`RadauCosts::factorisation`],
    ///   Radau evaluates a new one.
    ///
    /// Either loss ends once it has cost as much as the renewal would have (the break-even
    /// rule of rent-or-buy problems), where RADAU5's window and rate
    /// can keep a step at half what the error test allows, or a Jacobian that costs an
    /// extra iteration at every step, for a whole run.
    pub costs: Option<RadauCosts>,
}

impl Default for RadauOptions {
    fn default() -> Self {
        RadauOptions {
            jacobian_reuse: 0.001,
            keep_step: [1.0, 1.2],
            costs: None,
        }
    }
}

/// Integrator settings. `Options::default()` gives IDA's defaults where IDA has them.
///
/// The local error of every accepted step satisfies `‖e‖_WRMS ≤ 1` with weights
/// `wᵢ = 1 / (rtol·|yᵢ| + atolᵢ)`, over the unknowns flagged differential.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The integration method and its own options (default [`Method::Bdf`]).
    pub method: Method,
    /// Relative tolerance (default 1e-6); at least [`MIN_RTOL`].
    pub rtol: f64,
    /// Absolute tolerance (default 1e-8 for all unknowns). Must be positive.
    pub atol: Tolerance,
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
    /// Sparse LUs eliminate the velocities by the model's kinematic rows first
    /// ([`crate::Model::kinematic_pairs`], [`crate::SparseLu::condensed`]; default true): the
    /// same solutions of the same iteration matrices, from smaller factors. The dense LU
    /// ignores it.
    pub condense_kinematics: bool,
    /// Check `F(t₀, y₀, y'₀) ≈ 0` before the first step (default true).
    pub check_initial: bool,
    /// Newton convergence failures allowed in one step (IDA's `maxncf`, default 10).
    pub max_convergence_failures: usize,
    /// Error test failures allowed in one step (IDA's `maxnef`, default 10).
    pub max_error_test_failures: usize,
    /// The width in time, s, to which an event (a sign change of a model's root function) is
    /// located on the dense output (default 1e-10; [`crate::events`]): events closer than it are
    /// one restart. Must be positive.
    pub event_tolerance: f64,
}

/// What renewing Radau IIA's iteration matrices costs, in Newton iterations of the model
/// (each three residuals, a real and a complex solve): [`RadauOptions::costs`]. An infinite
/// cost never renews for cost: RADAU5's rule for that renewal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadauCosts {
    /// A real and a complex factorisation.
    pub factorisation: f64,
    /// A Jacobian evaluation (`J_y` and `J_p`), without the factorisations that follow it.
    pub jacobian: f64,
}

impl RadauCosts {
    /// Whether both costs are `>= 0` (infinity allowed, NaN not).
    pub fn is_valid(&self) -> bool {
        self.factorisation >= 0.0 && self.jacobian >= 0.0
    }
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::default(),
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-8),
            max_steps: 500_000,
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            t_stop: None,
            solver: SolverChoice::Auto,
            condense_kinematics: true,
            check_initial: true,
            max_convergence_failures: 10,
            max_error_test_failures: 10,
            event_tolerance: 1e-10,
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
        check_rtol(self.rtol)?;
        if !(self.event_tolerance.is_finite() && self.event_tolerance > 0.0) {
            return Err(format!(
                "event_tolerance must be finite and > 0, got {}",
                self.event_tolerance
            ));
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
        match self.method {
            Method::Bdf(bdf) => bdf.validate()?,
            Method::Radau5(radau) => radau.validate()?,
        }
        Ok(())
    }
}

impl BdfOptions {
    fn validate(&self) -> Result<(), String> {
        if !(1..=5).contains(&self.max_order) {
            return Err(format!("max_order must be 1..=5, got {}", self.max_order));
        }
        if self.max_newton_iterations == 0 {
            return Err("max_newton_iterations must be at least 1".into());
        }
        if self.newton_tolerance.is_nan() || self.newton_tolerance <= 0.0 {
            return Err("newton_tolerance must be > 0".into());
        }
        Ok(())
    }
}

/// A Radau IIA option out of its range, with the value given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadauOptionError {
    /// [`RadauOptions::jacobian_reuse`] not in [0, 1).
    JacobianReuse(f64),
    /// [`RadauOptions::keep_step`] not `[lo, hi]` with `0 < lo ≤ 1 ≤ hi < ∞`.
    KeepStep([f64; 2]),
    /// [`RadauOptions::costs`] with a cost below 0 or NaN.
    Costs(RadauCosts),
}

impl RadauOptions {
    /// Whether each option is in its range; the first that is not, if one is not.
    pub fn check(&self) -> Result<(), RadauOptionError> {
        if !(0.0..1.0).contains(&self.jacobian_reuse) {
            return Err(RadauOptionError::JacobianReuse(self.jacobian_reuse));
        }
        let [lo, hi] = self.keep_step;
        if !(lo > 0.0 && lo <= 1.0 && hi >= 1.0 && hi.is_finite()) {
            return Err(RadauOptionError::KeepStep(self.keep_step));
        }
        match self.costs {
            Some(costs) if !costs.is_valid() => Err(RadauOptionError::Costs(costs)),
            _ => Ok(()),
        }
    }

    fn validate(&self) -> Result<(), String> {
        self.check().map_err(|e| match e {
            RadauOptionError::JacobianReuse(v) => {
                format!("jacobian_reuse must be in [0, 1), got {v}")
            }
            RadauOptionError::KeepStep([lo, hi]) => {
                format!("keep_step must be [lo, hi] with 0 < lo <= 1 <= hi < inf, got [{lo}, {hi}]")
            }
            RadauOptionError::Costs(c) => format!(
                "costs must be >= 0 (Newton iterations), got factorisation {}, jacobian {}",
                c.factorisation, c.jacobian
            ),
        })
    }
}
