//! Why a param value was refused.

use std::fmt;

use crate::rules::shown;

/// Why a param value was refused (by the runtime's `Model::set_param`, or a generated
/// `Params::set`).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamError {
    /// No parameter of this name.
    Unknown {
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: Vec<String>,
    },
    /// The value is NaN or infinite.
    NonFinite {
        /// The parameter.
        name: String,
        /// The rejected value.
        value: f64,
    },
    /// The value makes the model invalid (a transfer function's leading coefficient becomes
    /// zero, a derived quantity is not finite); the model keeps its previous value.
    Invalid {
        /// The parameter.
        name: String,
        /// The rejected value.
        value: f64,
        /// What it breaks.
        reason: String,
    },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Unknown { name, known } => {
                write!(f, "unknown parameter `{name}`")?;
                if known.is_empty() {
                    write!(f, " (the model has no parameters)")
                } else {
                    write!(f, " (known: {})", known.join(", "))
                }
            }
            ParamError::NonFinite { name, value } => {
                write!(
                    f,
                    "parameter `{name}` must be finite, got {}",
                    shown(*value)
                )
            }
            ParamError::Invalid {
                name,
                value,
                reason,
            } => write!(
                f,
                "parameter `{name}` = {} is not allowed: {reason}",
                shown(*value)
            ),
        }
    }
}

impl std::error::Error for ParamError {}
