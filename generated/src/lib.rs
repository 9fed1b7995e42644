//! The reference models of mbd (`models/*.mbd`). They will be compiled to Rust simulators by this
//! crate's `build.rs`, with readable copies of the generated code checked in.
