//! The models of mbd compiled to Rust simulators by this crate's `build.rs` (through
//! `mbd_compiler::Builder`). `emitted/` holds the generated code of `double_pendulum` whole and
//! every model's code size, hash and kernel sizes; a test fails when they are stale.

/// The paper's SDOF magnetic bearing, Table 1 and Eq. 21 (`models/sdof_amb.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod sdof_amb {
    mbd_runtime::include_model!("sdof_amb");
}

/// The paper's rotating cantilever shaft, Fig. 6-8 (`models/rotating_cantilever.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod rotating_cantilever {
    mbd_runtime::include_model!("rotating_cantilever");
}

/// The maglev water pump on a moving deck, Fig. 11-12 (`models/maglev_pump.mbd`).
#[allow(clippy::all, reason = "generated")]
pub mod maglev_pump {
    mbd_runtime::include_model!("maglev_pump");
}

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

/// Declares [`COMPILED`] and [`compiled`] over the modules above: one name per compiled model.
macro_rules! registry {
    ($($name:ident),* $(,)?) => {
        /// The names of the compiled models, in the order of [`compiled`]'s registry.
        pub const COMPILED: &[&str] = &[$(stringify!($name)),*];

        /// The compiled model `name` with its default params, as a boxed
        /// [`mbd_runtime::Model`]; `None` when no compiled model has that name (see
        /// [`COMPILED`]). The error is the generated layout's, which the tests of this crate
        /// rule out for the models here.
        ///
        /// ```
        /// use mbd_runtime::Model;
        ///
        /// for name in mbd_models::COMPILED {
        ///     let model = mbd_models::compiled(name).expect("listed").expect("a valid layout");
        ///     assert!(model.n_unknowns() > 0);
        /// }
        /// assert!(mbd_models::compiled("no_such_model").is_none());
        /// ```
        pub fn compiled(
            name: &str,
        ) -> Option<Result<Box<dyn mbd_runtime::Model>, mbd_runtime::LayoutError>> {
            match name {
                $(stringify!($name) => Some(
                    $name::model(&$name::Params::default())
                        .map(|m| Box::new(m) as Box<dyn mbd_runtime::Model>),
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
