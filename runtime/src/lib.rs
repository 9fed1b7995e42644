//! The mbd runtime: the [`Model`] trait that every simulator implements (compiled or
//! interpreted), the BDF [`Integrator`] for index-2 DAEs after SUNDIALS IDA, dense and sparse
//! linear solvers, output sinks, statistics and structured errors.
//!
//! This crate knows nothing of the `.mbd` language or the compiler.
//!
//! ```
//! use mbd_runtime::{CscPattern, Integrator, Model, ModelError, Options, ParamError, Solution};
//!
//! /// y' = -k y, y(0) = 1.
//! struct Decay { k: f64, pattern: CscPattern }
//!
//! impl Model for Decay {
//!     fn n_unknowns(&self) -> usize { 1 }
//!     fn residual(&self, _t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
//!         r[0] = yp[0] + self.k * y[0];
//!     }
//!     fn pattern(&self) -> &CscPattern { &self.pattern }
//!     fn jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], cj: f64, v: &mut [f64]) {
//!         v[0] = self.k + cj;
//!     }
//!     fn differential(&self) -> &[bool] { &[true] }
//!     fn initial(&self, _t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
//!         Ok((vec![1.0], vec![-self.k]))
//!     }
//!     fn n_outputs(&self) -> usize { 0 }
//!     fn outputs(&self, _t: f64, _y: &[f64], _yp: &[f64], _out: &mut [f64]) {}
//!     fn unknown_names(&self) -> Vec<String> { vec!["y".into()] }
//!     fn output_names(&self) -> Vec<String> { vec![] }
//!     fn param_names(&self) -> Vec<String> { vec!["k".into()] }
//!     fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
//!         match name {
//!             "k" if value.is_finite() => { self.k = value; Ok(()) }
//!             "k" => Err(ParamError::NonFinite { name: name.into(), value }),
//!             _ => Err(ParamError::Unknown { name: name.into(), known: self.param_names() }),
//!         }
//!     }
//! }
//!
//! let model = Decay { k: 2.0, pattern: CscPattern::dense(1) };
//! let mut integrator = Integrator::new(model, 0.0, Options::with_tolerances(1e-8, 1e-10))?;
//! let mut solution = Solution::new();
//! integrator.run(&[0.5, 1.0], &mut solution, None)?;
//! assert!((solution.y[1][0] - (-2.0f64).exp()).abs() < 1e-6);
//! # Ok::<(), mbd_runtime::IntegrateError>(())
//! ```

pub mod assembly;
mod bdf;
mod corotating;
mod drive;
mod error;
pub mod events;
mod fd;
mod integrator;
pub mod linear;
pub mod linearise;
mod model;
mod options;
mod output;
mod radau;
pub mod random;
pub mod signals;

pub use assembly::Assembled;
pub use corotating::{BodyUnknowns, Carrier, CoRotating, Expansion, Spin};
pub use error::{IntegrateError, Unknown};
pub use events::Event;
pub use fd::{FiniteDifference, JacobianCheck, Lcg, check_jacobian};
pub use integrator::{Integrator, Statistics};
pub use linear::{
    ComplexSparseLu, DenseLu, LinearError, LinearSolver, MAX_PIVOT_BLOCK, PIVOT_THRESHOLD,
    SolverChoice, SparseLu, SparseLuKind,
};
pub use mbd_contract as contract;
pub use mbd_contract::include_model;
pub use mbd_contract::{CscPattern, Description, LayoutError, ParamError, PatternError};
pub use model::{Model, ModelError};
pub use options::{
    BdfOptions, MIN_RTOL, Method, Options, RadauCosts, RadauOptionError, RadauOptions, Tolerance,
    check_rtol,
};
pub use output::{CsvSink, Header, NullSink, Progress, Sink, Solution};
