//! mbd for a user's crate, behind one dependency: the runtime (`mbd::runtime`, with its
//! common items at the top level) and `mbd::model!`, which compiles a `.mbd` file in place
//! into a module whose `model(&Params)` is a [`Model`] for the [`Integrator`].
//!
//! ```text
//! mbd::model!("models/pendulum.mbd");
//! let model = pendulum::model(&pendulum::Params::default())?;
//! let mut integrator = mbd::Integrator::new(model, 0.0, mbd::Options::default())?;
//! ```
//!
//! The path is relative to the invoking crate's manifest directory; edits to the file rebuild
//! the crate; a model with mistakes fails the build with the rendered diagnostics. For a
//! build script instead, use `mbd_compiler::Builder` with `mbd_runtime::include_model!`.

pub use mbd_runtime as runtime;
pub use mbd_runtime::{
    CsvSink, IntegrateError, Integrator, Method, Model, ModelError, NullSink, Options, ParamError,
    Solution, Tolerance,
};

/// Compiles the `.mbd` file at the given path (relative to the invoking crate's manifest
/// directory) into `pub mod <file stem> { ... }`, reaching the runtime through this crate.
pub use mbd_macros::model_through_facade as model;
