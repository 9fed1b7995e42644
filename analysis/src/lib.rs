//! Linear analyses of an mbd model: the operating point of a rotor at steady spin, the model
//! linearised there and reduced to a minimal state space, its modes, and their Campbell
//! diagram over a range of speeds.
//!
//! The pipeline, one step per module:
//!
//! ```text
//! Model ─► operating::find ─► OperatingPoint ─► reduce::Reduction::new ─► Reduction ─┬─► StateSpace (A, B, C, D) ─► export
//!          (steady spin, co-rotating unknowns,   (index-2 DAE → ODE: no spurious     └─► modes::modes
//!           equilibrium by Newton)                eigenvalues from multipliers)
//! ```
//!
//! [`mod@campbell`] repeats the pipeline over a range of speeds, in parallel, and follows the
//! modes from speed to speed: the Campbell diagram, its critical speeds and its stability
//! threshold.
//!
//! Everything reads the model through [`mbd_runtime::Model`] and its
//! [`mbd_runtime::Description`]: a compiled and an interpreted model give the same results.
//! Matrices are dense ([`faer::Mat`]) over the reduced states; the reduction itself works on
//! the constraints block by block (each body's unit quaternion, each joint), so its cost grows
//! linearly with the model, while an eigenvalue problem over k states costs O(k³).

pub mod campbell;
mod eigen;
pub mod export;
mod harmonic;
pub mod modes;
pub mod operating;
pub mod reduce;
pub mod sensitivity;
pub mod statespace;
pub mod unbalance;

pub use campbell::{
    Campbell, Critical, Line, LinePoint, Settings, Speeds, Threshold, Timing, campbell,
};
pub use modes::{Mode, Part, Whirl, lowest_modes, modes};
pub use operating::{Guess, OperatingPoint, SpeedParam, Steadiness, equation_name};
pub use reduce::{Input, Reduction};
pub use statespace::StateSpace;

pub use faer::c64 as Complex;

/// Why an analysis failed, in words meant for the user (what, where, and what to do).
#[derive(Clone, Debug, PartialEq)]
pub struct Error {
    /// The message.
    pub message: String,
}

impl Error {
    /// An error with this message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

impl From<mbd_runtime::ModelError> for Error {
    fn from(e: mbd_runtime::ModelError) -> Self {
        Error::new(e.message)
    }
}
