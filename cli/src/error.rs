//! Why a command failed, by cause. A command returns one; `main` prints it after `error: ` and
//! exits with 1 (130 for [`Error::Interrupted`]; clap's own usage errors exit with 2). Each message is complete: what failed,
//! where, and what to do.

use std::fmt;
use std::path::PathBuf;

/// Why a command failed.
#[derive(Debug)]
pub enum Error {
    /// A flag's value, or flags together, that the command refuses, or a name it does not know.
    Usage(String),
    /// A model with errors: the message and its diagnostics, rendered.
    Diagnostics(String),
    /// A file that cannot be read or written.
    Io {
        /// What was done to it: `read`, `write`, `create`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A model that checks but cannot be built or started (a compiler limitation or bug, a
    /// change of unknowns the model does not allow).
    Model(String),
    /// A simulation or a study that failed as it ran: where, why, and what was kept.
    Run(String),
    /// Data the command cannot use: a CSV row that is no number, nothing to plot.
    Data(String),
    /// A sweep plan that is refused: its path, the line and column of the entry at fault, and
    /// why.
    Plan(String),
    /// Stopped by Ctrl-C: how far it got and what was kept (exit code 130).
    Interrupted(String),
}

impl Error {
    /// A file that cannot be read.
    pub fn read(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io {
            action: "read",
            path: path.into(),
            error,
        }
    }

    /// A file that cannot be written (or created).
    pub fn write(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io {
            action: "write",
            path: path.into(),
            error,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Usage(m)
            | Error::Diagnostics(m)
            | Error::Model(m)
            | Error::Run(m)
            | Error::Data(m)
            | Error::Plan(m)
            | Error::Interrupted(m) => write!(f, "{m}"),
            Error::Io {
                action,
                path,
                error,
            } => write!(f, "cannot {action} {}: {error}", path.display()),
        }
    }
}

impl std::error::Error for Error {}

/// The studies' inner steps speak in messages; a typed error joins them as its message.
impl From<Error> for String {
    fn from(e: Error) -> String {
        e.to_string()
    }
}
