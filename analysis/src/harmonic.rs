//! The linearised DAE's steady response to a harmonic load, without reducing it: with
//! x = Re(x̂ e^{iωt}) and a load Re(q̂ e^{iωt}) in E ẋ + A x = B u,
//!
//! ```text
//! (iω E + A) x̂ = q̂,
//! ```
//!
//! one complex sparse LU of the model's size per frequency (the integrator's, condensed by the
//! kinematic rows as in its steps). The pencil of an index-2 DAE is regular, so this is
//! singular only where iω is one of its eigenvalues; the multipliers and control signals come
//! out with the motion. It is the reduced state space's C (iωI − A_r)⁻¹ B + D without forming
//! A_r's dense k × k system: linear in the model where that is cubic.

use mbd_runtime::{ComplexSparseLu, LinearError, Model, SparseLuKind};

use crate::Error;
use crate::operating::{OperatingPoint, shown};

/// The harmonic solves at one operating point: its Jacobians, and the LU, whose ordering and
/// symbolic analysis can pass on to the next point of the same model ([`Harmonic::into_lu`]).
pub(crate) struct Harmonic {
    fy: Vec<f64>,
    fp: Vec<f64>,
    scaled: Vec<f64>,
    lu: Option<ComplexSparseLu>,
}

impl Harmonic {
    /// The solves at `op`, reusing the LU `lu` of an earlier point of the same model.
    pub fn at<M: Model>(op: &OperatingPoint<M>, lu: Option<ComplexSparseLu>) -> Self {
        let (_, fy, fp) = op.jacobian_values();
        let scaled = vec![0.0; fp.len()];
        Harmonic { fy, fp, scaled, lu }
    }

    /// x̂ for q̂ = `re` + i `im` at ω = `omega` rad/s, in place.
    pub fn solve<M: Model>(
        &mut self,
        op: &OperatingPoint<M>,
        omega: f64,
        re: &mut [f64],
        im: &mut [f64],
    ) -> Result<(), Error> {
        let failed = |e: LinearError| match e {
            LinearError::Singular => Error::new(format!(
                "the linear model has an eigenvalue at iω = {}i: its response there is unbounded",
                shown(omega)
            )),
            other => Error::new(format!("the harmonic response's LU: {other}")),
        };
        let lu = match &mut self.lu {
            Some(lu) => lu,
            None => self.lu.insert(
                ComplexSparseLu::condensed(
                    op.model.pattern(),
                    &op.model.kinematic_pairs(),
                    SparseLuKind::default(),
                )
                .map_err(failed)?,
            ),
        };
        for (s, e) in self.scaled.iter_mut().zip(&self.fp) {
            *s = omega * e;
        }
        lu.factor(&self.fy, &self.scaled).map_err(failed)?;
        lu.solve(re, im).map_err(failed)
    }

    /// The LU, for the next point.
    pub fn into_lu(self) -> Option<ComplexSparseLu> {
        self.lu
    }
}
