//! The state space (A, B, C, D) of a model at its operating point, between named inputs and
//! the model's outputs.
//!
//! A and B come from the reduction ([`crate::reduce`]). The outputs are the model's output
//! functions g(t, y, y'); the model gives no derivatives of them, so C and D are their
//! directional derivatives along each state's and each input's direction in (x, ẋ), by
//! fourth-order central differences with a step of 1e-6 of the direction scaled to a largest
//! unknown of one (an error of about 1e-10 of an
//! output's size over the step, far below any tolerance of the analyses).

use faer::Mat;
use mbd_runtime::Model;

use crate::operating::OperatingPoint;
use crate::reduce::{Input, MappedInput, Reduction};
use crate::{Complex, Error};

/// A linear time-invariant model ẋ = A x + B u, y = C x + D u.
#[derive(Clone, Debug)]
pub struct StateSpace {
    /// k × k.
    pub a: Mat<f64>,
    /// k × m.
    pub b: Mat<f64>,
    /// p × k.
    pub c: Mat<f64>,
    /// p × m.
    pub d: Mat<f64>,
    /// The inputs' names (m).
    pub inputs: Vec<String>,
    /// The outputs' names (p).
    pub outputs: Vec<String>,
    /// The outputs' values at the operating point (p): the linear model is about them.
    pub output_values: Vec<f64>,
}

/// The step of the central differences of the outputs.
const STEP: f64 = 1e-6;

impl StateSpace {
    /// The state space of the model at `op` reduced by `reduction`, from `inputs` to every
    /// output of the model.
    pub fn new<M: Model>(
        op: &OperatingPoint<M>,
        reduction: &Reduction,
        inputs: &[Input],
    ) -> Result<Self, Error> {
        let n = op.n();
        let k = reduction.states();
        let columns: Vec<MappedInput> = inputs
            .iter()
            .map(|input| reduction.map_input(&load(op, input)?))
            .collect::<Result<_, Error>>()?;
        let m = inputs.len();
        let b = Mat::<f64>::from_fn(k, m, |i, j| columns[j].b[i]);
        let outputs = op.model.output_names();
        let p_out = outputs.len();
        let mut output_values = vec![0.0; p_out];
        op.model
            .outputs(0.0, &op.y, &vec![0.0; n], &mut output_values);
        let derivative = |dx: &[f64], dxp: &[f64]| output_derivative(op, dx, dxp);
        let mut c = Mat::<f64>::zeros(p_out, k);
        let rates = reduction.state_rates();
        for j in 0..k {
            let dx: Vec<f64> = (0..n).map(|i| reduction.p[(i, j)]).collect();
            let dxp: Vec<f64> = (0..n).map(|i| rates[(i, j)]).collect();
            for (i, v) in derivative(&dx, &dxp).into_iter().enumerate() {
                c[(i, j)] = v;
            }
        }
        let mut d = Mat::<f64>::zeros(p_out, m);
        for (j, mapped) in columns.iter().enumerate() {
            let dxp = reduction.rates(&mapped.b);
            for (i, v) in derivative(&mapped.q, &dxp).into_iter().enumerate() {
                d[(i, j)] = v;
            }
        }
        Ok(StateSpace {
            a: reduction.a.clone(),
            b,
            c,
            d,
            inputs: inputs.iter().map(|i| i.name().to_string()).collect(),
            outputs,
            output_values,
        })
    }
}

impl StateSpace {
    /// The outputs' complex amplitudes G(iω) u for the inputs' complex amplitudes `u`:
    /// C (iωI − A)⁻¹ B u + D u. An error when iω is an eigenvalue of A (to round-off).
    pub fn frequency_response(&self, omega: f64, u: &[Complex]) -> Result<Vec<Complex>, Error> {
        use faer::linalg::solvers::Solve;
        let k = self.a.nrows();
        let m = self.b.ncols();
        let bu = Mat::<Complex>::from_fn(k, 1, |i, _| {
            (0..m).fold(Complex::new(0.0, 0.0), |acc, j| acc + u[j] * self.b[(i, j)])
        });
        let shifted = Mat::<Complex>::from_fn(k, k, |i, j| {
            let diagonal = if i == j {
                Complex::new(0.0, omega)
            } else {
                Complex::new(0.0, 0.0)
            };
            diagonal - Complex::new(self.a[(i, j)], 0.0)
        });
        let x = shifted.partial_piv_lu().solve(&bu);
        if x.col_iter()
            .flat_map(|c| c.iter())
            .any(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(Error::new(format!(
                "the linear model has an eigenvalue at iω = {}i: its response there is unbounded",
                crate::operating::shown(omega)
            )));
        }
        Ok((0..self.c.nrows())
            .map(|i| {
                let cx = (0..k).fold(Complex::new(0.0, 0.0), |acc, j| {
                    acc + x[(j, 0)] * self.c[(i, j)]
                });
                (0..m).fold(cx, |acc, j| acc + u[j] * self.d[(i, j)])
            })
            .collect())
    }
}

/// The directional derivative of the outputs at the operating point along (dx, dxp), by
/// fourth-order central differences (module docs).
pub(crate) fn output_derivative<M: Model>(
    op: &OperatingPoint<M>,
    dx: &[f64],
    dxp: &[f64],
) -> Vec<f64> {
    let p_out = op.model.n_outputs();
    // Linear in the direction: differenced along it scaled to a largest unknown of one (or
    // rate, without unknowns), so that the step is 1e-6 of the unknowns, not of a direction
    // that may be microns long.
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let size = match largest(dx) {
        0.0 => largest(dxp),
        size => size,
    };
    if size == 0.0 || !size.is_finite() {
        return vec![0.0; p_out];
    }
    let dx: Vec<f64> = dx.iter().map(|x| x / size).collect();
    let dxp: Vec<f64> = dxp.iter().map(|x| x / size).collect();
    let at = |s: f64| {
        let y: Vec<f64> = op.y.iter().zip(&dx).map(|(y, d)| y + s * d).collect();
        let yp: Vec<f64> = dxp.iter().map(|d| s * d).collect();
        let mut out = vec![0.0; p_out];
        op.model.outputs(0.0, &y, &yp, &mut out);
        out
    };
    let (p1, m1, p2, m2) = (at(STEP), at(-STEP), at(2.0 * STEP), at(-2.0 * STEP));
    (0..p_out)
        .map(|i| size * (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * STEP))
        .collect()
}

/// The column of B (−∂F̃/∂u, full space) of an input.
pub(crate) fn load<M: Model>(op: &OperatingPoint<M>, input: &Input) -> Result<Vec<f64>, Error> {
    let n = op.n();
    let mut b = vec![0.0; n];
    let d = op
        .model
        .description()
        .ok_or_else(|| Error::new("the model has no description to find its inputs in"))?;
    match input {
        Input::Force {
            body, direction, ..
        } => {
            let body = d
                .bodies
                .get(body.index())
                .ok_or_else(|| Error::new("an input's body is not in the model"))?;
            // A body's dynamic rows are M ẇ − Q (loads enter as −Q), so −∂F/∂f is the
            // direction itself at its velocity rows.
            for (row, x) in body.unknowns.velocity().zip(direction) {
                b[row] = *x;
            }
        }
        Input::Load { vector, .. } => {
            if vector.len() != n {
                return Err(Error::new(format!(
                    "a load has {} values for the model's {n} rows",
                    vector.len()
                )));
            }
            b.copy_from_slice(vector);
        }
        Input::Control { bearing, .. } => {
            let bearing = d
                .bearings
                .get(bearing.index())
                .ok_or_else(|| Error::new("an input's bearing is not in the model"))?;
            // The control signal's row is u − y_c − d = 0: −∂F/∂d = 1 there.
            b[bearing.control] = 1.0;
        }
    }
    Ok(b)
}
