//! The contract between mbd's compiler and its runtime: the data that a compiled or
//! interpreted model hands to the runtime ([`Layout`], [`Kernels`], [`CscPattern`]) and what
//! the model is ([`Description`]).
//!
//! The crate has no dependencies, so that the build scripts and the proc-macro that compile
//! models build quickly: they need this crate, not the runtime's numerics.
//!
//! Lists and texts are [`std::borrow::Cow`]s: generated code holds a model's layout and
//! description as `static` data (borrowed), the interpreter builds them at run time (owned),
//! and both are the same type and compare equal.

pub mod description;
mod kernels;
mod layout;
mod param;
mod pattern;
pub mod rules;

pub use description::Description;
pub use kernels::{KernelShape, Kernels, ProgramShape};
pub use layout::{InstanceLayout, Layout, LayoutError, Refusal, Src};
pub use param::ParamError;
pub use pattern::{CscPattern, PatternError};
pub use rules::{Check, Rule};

/// A list: static in generated code, owned when built at run time.
pub type List<T> = std::borrow::Cow<'static, [T]>;

/// A text: static in generated code, owned when built at run time.
pub type Text = std::borrow::Cow<'static, str>;

/// Includes a model generated into `OUT_DIR` by the compiler's `build.rs` API: expands to
/// `include!(concat!(env!("OUT_DIR"), "/", NAME, ".rs"))`, so `include_model!("pump")`
/// brings in `$OUT_DIR/pump.rs`. (Also `mbd_runtime::include_model!`.) Generated code refers
/// only to the crate it was generated for: `::mbd_runtime`, or `::mbd_contract` with
/// `Builder::contract_only`.
#[macro_export]
macro_rules! include_model {
    ($name:literal) => {
        include!(concat!(env!("OUT_DIR"), "/", $name, ".rs"));
    };
}
