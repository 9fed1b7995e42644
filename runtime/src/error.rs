//! [`IntegrateError`]: every way a run can fail, with the context a user needs to act on it.

use std::fmt;

use crate::model::ModelError;

/// An unknown named in an error: its index and its name from [`crate::Model::unknown_names`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// Index into `y`.
    pub index: usize,
    /// The model's name for it.
    pub name: String,
}

impl fmt::Display for Unknown {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` (unknown {})", self.name, self.index)
    }
}

/// Why an integration stopped early. Rows produced before the failure have already been
/// written to the sink.
#[derive(Debug)]
pub enum IntegrateError {
    /// The step size fell below the minimum (`Options::h_min`, or round-off relative to `t`)
    /// after error-test or Newton failures.
    StepSizeTooSmall {
        /// Time reached (last accepted step).
        t: f64,
        /// The step size that was rejected as too small.
        h: f64,
    },
    /// `Options::max_steps` steps were taken before reaching the end time.
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// The Newton iteration failed to converge `Options::max_convergence_failures` times in
    /// one step, even with a fresh Jacobian and smaller steps.
    NewtonDiverged {
        /// Time reached (last accepted step).
        t: f64,
        /// The last step size tried.
        h: f64,
        /// The unknown with the largest weighted correction in the last iteration.
        worst_unknown: Unknown,
    },
    /// The error test failed `Options::max_error_test_failures` times in one step.
    ErrorTestFailures {
        /// Time reached.
        t: f64,
        /// The last step size tried.
        h: f64,
    },
    /// The residual returned a NaN or an infinity.
    NonFiniteResidual {
        /// The time at which it was evaluated.
        t: f64,
        /// The first equation with a non-finite value.
        index: usize,
        /// The model's item that computed it, when the model can tell ([`crate::Model::culprit`]).
        culprit: Option<String>,
    },
    /// The Jacobian returned a NaN or an infinity.
    NonFiniteJacobian {
        /// The time at which it was evaluated.
        t: f64,
        /// Row of the first non-finite entry.
        row: usize,
        /// Column of the first non-finite entry.
        col: usize,
        /// The model's item that computed it, when the model can tell ([`crate::Model::culprit`]).
        culprit: Option<String>,
    },
    /// The iteration matrix `∂F/∂y + c_j ∂F/∂y'` is singular.
    SingularJacobian {
        /// The time at which it was factorised.
        t: f64,
    },
    /// `F(t₀, y₀, y'₀)` is not zero: the initial values do not satisfy the equations.
    InconsistentInitialValues {
        /// `max_i |F_i(t₀, y₀, y'₀)|`.
        residual_norm: f64,
        /// The equation where `|F_i|` is largest.
        worst_equation: usize,
    },
    /// The model could not produce initial values.
    Model(ModelError),
    /// Options or inputs that cannot work (wrong lengths, non-finite initial values,
    /// decreasing output times...).
    InvalidInput(String),
    /// The output sink failed (disk full, closed pipe...).
    Sink(std::io::Error),
    /// The sink asked the run to stop ([`crate::Sink::stop_requested`]).
    Stopped {
        /// Time reached (last accepted step).
        t: f64,
    },
    /// Restarts at events do not advance: [`crate::events::MAX_STALLED_RESTARTS`] in a row,
    /// each within `width` of the one before (a root that changes sign again as soon as the
    /// integration restarts, or whose events accumulate at one time). The integrator is left
    /// at the end of its last step, not restarted there.
    EventsStalled {
        /// The time of the restart refused.
        t: f64,
        /// The root of the last event ([`crate::Model::root_names`]).
        root: usize,
        /// Its name.
        name: String,
        /// The restarts in a row that did not advance.
        restarts: usize,
        /// How far from the one before a restart counts as not advancing, s
        /// ([`crate::events::STALL_WIDTH`] event tolerances).
        width: f64,
    },
}

impl fmt::Display for IntegrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use IntegrateError::*;
        match self {
            StepSizeTooSmall { t, h } => write!(
                f,
                "step size {h:e} too small at t = {t}: the solution may be singular or \
                 discontinuous here"
            ),
            TooManySteps { t, max_steps } => write!(
                f,
                "reached the limit of {max_steps} steps at t = {t}; raise max_steps or loosen \
                 the tolerances"
            ),
            NewtonDiverged {
                t,
                h,
                worst_unknown,
            } => write!(
                f,
                "Newton iteration diverged at t = {t} (h = {h:e}); largest correction in \
                 {worst_unknown}: check the Jacobian and the constraints"
            ),
            ErrorTestFailures { t, h } => write!(
                f,
                "local error test failed repeatedly at t = {t} (h = {h:e})"
            ),
            NonFiniteResidual { t, index, culprit } => {
                write!(
                    f,
                    "residual of equation {index} is NaN or infinite at t = {t}"
                )?;
                by(f, culprit)
            }
            NonFiniteJacobian {
                t,
                row,
                col,
                culprit,
            } => {
                write!(
                    f,
                    "Jacobian entry ({row}, {col}) is NaN or infinite at t = {t}"
                )?;
                by(f, culprit)
            }
            SingularJacobian { t } => write!(
                f,
                "iteration matrix dF/dy + cj dF/dy' is singular at t = {t}: an equation may be \
                 missing or redundant"
            ),
            InconsistentInitialValues {
                residual_norm,
                worst_equation,
            } => write!(
                f,
                "initial values are inconsistent: |F| = {residual_norm:e}, largest in equation \
                 {worst_equation}"
            ),
            Model(e) => write!(f, "{e}"),
            InvalidInput(s) => write!(f, "invalid input: {s}"),
            Sink(e) => write!(f, "writing output failed: {e}"),
            Stopped { t } => write!(f, "stopped on request at t = {t}"),
            EventsStalled {
                t,
                root,
                name,
                restarts,
                width,
            } => write!(
                f,
                "events do not let the integration advance at t = {t}: {restarts} restarts in a \
                 row, each within {width:e} s of the one before, the last at an event of `{name}` \
                 (root {root}); it changes sign again as soon as the integration restarts \
                 (chattering), or its events accumulate there"
            ),
        }
    }
}

impl std::error::Error for IntegrateError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            IntegrateError::Model(e) => Some(e),
            IntegrateError::Sink(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ModelError> for IntegrateError {
    fn from(e: ModelError) -> Self {
        IntegrateError::Model(e)
    }
}

impl From<std::io::Error> for IntegrateError {
    fn from(e: std::io::Error) -> Self {
        IntegrateError::Sink(e)
    }
}

/// ", computed by ITEM" when the item is known.
fn by(f: &mut fmt::Formatter<'_>, culprit: &Option<String>) -> fmt::Result {
    match culprit {
        Some(item) => write!(f, ", computed by {item}"),
        None => Ok(()),
    }
}
