//! The mbd runtime: the [`Model`] trait that every simulator implements, and (to come) the BDF
//! integrator for index-2 DAEs, dense and sparse linear solvers, consistent initialisation,
//! output sinks, statistics and structured errors.
//!
//! This crate knows nothing of the `.mbd` language or the compiler.
