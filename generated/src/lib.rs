//! The models of mbd compiled to Rust simulators by this crate's `build.rs` (through
//! `mbd_compiler::Builder`). Readable copies of the generated code are checked in under
//! `emitted/`; a test fails when they are stale.
//!
//! The paper's reference models in `models/` (`sdof_amb`, `rotating_cantilever`,
//! `maglev_pump`) are compiled here once their rotor-bearing elements lower.

/// A double pendulum of two links (`models/double_pendulum.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod double_pendulum {
    mbd_runtime::include_model!("double_pendulum");
}

/// A 20-link chain, the kernel benchmark (`models/chain20.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod chain20 {
    mbd_runtime::include_model!("chain20");
}

/// Every rigid-body element kind at once (`models/mechanism.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod mechanism {
    mbd_runtime::include_model!("mechanism");
}
