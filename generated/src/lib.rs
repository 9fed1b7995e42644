//! The models of mbd compiled to Rust simulators by this crate's `build.rs` (through
//! `mbd_compiler::Builder`). `emitted/` holds the generated code of `double_pendulum` whole and
//! every model's code size, hash and kernel sizes; a test fails when they are stale.
//!
//! The crate depends on the contract alone (`Builder::contract_only`): each module has its
//! model's `LAYOUT`, `CompiledKernels` and `Params`, and a user of the crate assembles them,
//! directly (`mbd_runtime::Assembled::new(maglev_pump::LAYOUT.clone(),
//! maglev_pump::CompiledKernels)`) or by name through [`compiled`] with an [`Assemble`]. So the
//! models compile while the runtime's numerics do, rather than after them.

use mbd_contract::{Kernels, Layout};

/// How a user of the crate makes a model of a compiled model's layout and kernels (the
/// command line: `mbd_runtime::Assembled` behind a `Box<dyn Model>`).
pub trait Assemble {
    /// What it makes.
    type Model;
    /// The model of `layout`, with its params at their defaults, and `kernels`.
    fn assemble<K: Kernels + 'static>(&self, layout: Layout, kernels: K) -> Self::Model;
}

/// The paper's SDOF magnetic bearing, Table 1 and Eq. 21 (`models/sdof_amb.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod sdof_amb {
    mbd_contract::include_model!("sdof_amb");
}

/// The paper's rotating cantilever shaft, Fig. 6-8 (`models/rotating_cantilever.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod rotating_cantilever {
    mbd_contract::include_model!("rotating_cantilever");
}

/// The maglev water pump on a moving deck, Fig. 11-12 (`models/maglev_pump.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod maglev_pump {
    mbd_contract::include_model!("maglev_pump");
}

/// A double pendulum of two links (`models/double_pendulum.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod double_pendulum {
    mbd_contract::include_model!("double_pendulum");
}

/// A 20-link chain, the kernel benchmark (`models/chain20.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod chain20 {
    mbd_contract::include_model!("chain20");
}

/// Every rigid-body element kind at once (`models/mechanism.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod mechanism {
    mbd_contract::include_model!("mechanism");
}

/// Declares [`COMPILED`] and [`compiled`] over the modules above: one name per compiled model.
macro_rules! registry {
    ($($name:ident),* $(,)?) => {
        /// The names of the compiled models, in the order of [`compiled`]'s registry.
        pub const COMPILED: &[&str] = &[$(stringify!($name)),*];

        /// The compiled model `name`, assembled by `assemble`; `None` when no compiled model
        /// has that name (see [`COMPILED`]).
        ///
        /// ```
        /// struct Sizes;
        ///
        /// impl mbd_models::Assemble for Sizes {
        ///     type Model = usize;
        ///     fn assemble<K>(&self, layout: mbd_contract::Layout, _: K) -> usize {
        ///         layout.n_unknowns()
        ///     }
        /// }
        ///
        /// assert_eq!(mbd_models::compiled("maglev_pump", &Sizes), Some(314));
        /// assert!(mbd_models::compiled("no_such_model", &Sizes).is_none());
        /// ```
        pub fn compiled<A: Assemble>(name: &str, assemble: &A) -> Option<A::Model> {
            match name {
                $(stringify!($name) => Some(
                    assemble.assemble($name::LAYOUT.clone(), $name::CompiledKernels),
                ),)*
                _ => None,
            }
        }

        /// The `.mbd` text compiled model `name` was built from (`models/<name>.mbd`), for
        /// analyses that need the checked model (`mbd bearing-coefficients`).
        pub fn source(name: &str) -> Option<&'static str> {
            match name {
                $(stringify!($name) => Some(include_str!(concat!("../models/", stringify!($name), ".mbd"))),)*
                _ => None,
            }
        }
    };
}

// Adding a compiled model: its `pub mod` above, and its name here.
registry!(
    sdof_amb,
    rotating_cantilever,
    maglev_pump,
    double_pendulum,
    chain20,
    mechanism
);
