//! An example of a user's crate: `build.rs` compiles `models/spindle.mbd` to a Rust simulator
//! with `mbd_compiler::Builder`, and this module includes it.

/// The spindle of `models/spindle.mbd`: `spindle::model(&spindle::Params::default())` is an
/// `mbd_runtime::Model`.
#[allow(clippy::all, reason = "generated")]
pub mod spindle {
    mbd_runtime::include_model!("spindle");
}
