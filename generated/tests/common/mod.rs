//! The compiled models assembled by the runtime, for the tests and benches of this crate.

use mbd_runtime::{Assembled, LayoutError, Model};

/// Assembles a compiled model into a boxed [`Model`].
pub struct Boxed;

impl mbd_models::Assemble for Boxed {
    type Model = Result<Box<dyn Model>, LayoutError>;
    fn assemble<K: mbd_runtime::contract::Kernels + 'static>(
        &self,
        layout: mbd_runtime::contract::Layout,
        kernels: K,
    ) -> Self::Model {
        Ok(Box::new(Assembled::new(layout, kernels)?))
    }
}

/// The compiled model `name` with its default params.
pub fn compiled(name: &str) -> Box<dyn Model> {
    mbd_models::compiled(name, &Boxed)
        .unwrap_or_else(|| panic!("no compiled model {name}"))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}
