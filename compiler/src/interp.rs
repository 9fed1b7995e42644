//! The interpreter: the lowered kernels evaluated from tapes, implementing
//! [`mbd_runtime::Model`], so that a `.mbd` file runs without rustc.
//!
//! Every kernel is scheduled into three tapes (residual, Jacobian, acceleration-level
//! constraints); every instance has an index table that says where each kernel input comes
//! from and where each output goes. Evaluation allocates nothing: scratch space is made once.

use std::cell::RefCell;

use mbd_runtime::linear::{DenseLu, LinearSolver};
use mbd_runtime::{CscPattern, Model, ModelError, ParamError};

use crate::dag::{ExprId, Tape};
use crate::lower::{Dae, Input, LowerError, Part, Row, SideRef};

/// Where a kernel input's value comes from.
#[derive(Clone, Copy, Debug)]
enum Src {
    Y(usize),
    Yp(usize),
    Data(usize),
    Param(usize),
    Time,
    Frame(usize),
}

#[derive(Clone, Debug)]
struct KernelTapes {
    residual: Tape,
    jacobian: Tape,
    accel: Tape,
}

#[derive(Clone, Debug)]
struct Bound {
    kernel: usize,
    inputs: Vec<Src>,
    /// Global residual row of each residual output (`None`: dropped, a frame's row).
    rows: Vec<Option<usize>>,
    /// Output column of each residual output of an output kernel.
    output_cols: Vec<usize>,
    /// For each Jacobian output: its value slot and whether it is a ∂/∂y' entry.
    jac: Vec<Option<(usize, bool)>>,
    /// Global constraint index of each acceleration output.
    accel: Vec<usize>,
}

struct Scratch {
    inputs: Vec<f64>,
    tape: Vec<f64>,
    out: Vec<f64>,
    frames: Vec<f64>,
}

/// A lowered model run from tapes.
pub struct Interpreter {
    dae: Dae,
    params: Vec<f64>,
    data: Vec<f64>,
    data_tape: Tape,
    frame_tapes: Vec<(Tape, Vec<Input>)>,
    tapes: Vec<KernelTapes>,
    bound: Vec<Bound>,
    pattern: CscPattern,
    scratch: RefCell<Scratch>,
}

impl Interpreter {
    /// Prepares a lowered model for evaluation.
    pub fn new(dae: Dae) -> Result<Self, LowerError> {
        let n = dae.unknowns.len();
        let params: Vec<f64> = dae.params.iter().map(|p| p.1).collect();
        let data_tape = Tape::new(&dae.data.dag, &dae.data.outputs);
        let frame_tapes: Vec<(Tape, Vec<Input>)> = dae
            .frames
            .iter()
            .map(|f| {
                (
                    Tape::new(&f.motion.dag, &f.motion.outputs),
                    f.motion.inputs.clone(),
                )
            })
            .collect();
        let tapes: Vec<KernelTapes> = dae
            .kernels
            .iter()
            .map(|k| {
                let residual: Vec<ExprId> = k.residual.iter().map(|r| r.1).collect();
                let jacobian: Vec<ExprId> = k.jacobian.iter().map(|j| j.2).collect();
                let accel: Vec<ExprId> = k.accel.iter().map(|a| a.1).collect();
                KernelTapes {
                    residual: Tape::new(&k.dag, &residual),
                    jacobian: Tape::new(&k.dag, &jacobian),
                    accel: Tape::new(&k.dag, &accel),
                }
            })
            .collect();
        let eta = dae.eta();
        let mut entries = Vec::new();
        let mut bound = Vec::new();
        for inst in &dae.instances {
            let k = &dae.kernels[inst.kernel];
            let side_src = |side: usize, part: Part, c: usize| match inst.sides[side] {
                SideRef::Body(b) => {
                    let q = dae.bodies[b].q;
                    match part {
                        Part::Q => Src::Y(q + c),
                        Part::QDot => Src::Yp(q + c),
                        Part::V => Src::Y(q + 7 + c),
                        Part::A => Src::Yp(q + 7 + c),
                    }
                }
                SideRef::Frame(f) => match part {
                    Part::Q => Src::Frame(21 * f + c),
                    Part::QDot | Part::V => Src::Frame(21 * f + 7 + c),
                    Part::A => Src::Frame(21 * f + 14 + c),
                },
            };
            let inputs: Vec<Src> = k
                .inputs
                .iter()
                .map(|i| match *i {
                    Input::Side { side, part, k } => side_src(side, part, k),
                    Input::Own { k, rate } => {
                        if rate {
                            Src::Yp(inst.own[k])
                        } else {
                            Src::Y(inst.own[k])
                        }
                    }
                    Input::Data(d) => Src::Data(inst.data[d]),
                    Input::Param(p) => Src::Param(p),
                    Input::Time => Src::Time,
                })
                .collect();
            let side_row = |side: usize, offset: usize| match inst.sides[side] {
                SideRef::Body(b) => Some(dae.bodies[b].q + offset),
                SideRef::Frame(_) => None,
            };
            let mut output_cols = Vec::new();
            let rows: Vec<Option<usize>> = k
                .residual
                .iter()
                .map(|(row, _)| match *row {
                    Row::Kin { side, k } => side_row(side, k),
                    Row::Dyn { side, k } => side_row(side, 7 + k),
                    Row::Position(c) => Some(dae.mu + inst.constraint + c),
                    Row::Velocity(c) => Some(eta + inst.constraint + c),
                    Row::Output(c) => {
                        output_cols.push(inst.output + c);
                        None
                    }
                })
                .collect();
            let jac_cells: Vec<Option<(usize, usize, bool)>> = k
                .jacobian
                .iter()
                .map(|&(row, input, _)| {
                    let r = rows[row]?;
                    match inputs[input] {
                        Src::Y(c) => Some((r, c, false)),
                        Src::Yp(c) => Some((r, c, true)),
                        _ => None,
                    }
                })
                .collect();
            entries.extend(jac_cells.iter().flatten().map(|&(r, c, _)| (r, c)));
            let accel = k.accel.iter().map(|(c, _)| inst.constraint + c).collect();
            bound.push((inst.kernel, inputs, rows, output_cols, jac_cells, accel));
        }
        let pattern = CscPattern::from_entries(n, entries)
            .map_err(|e| LowerError::Internal(format!("the Jacobian pattern: {e}")))?;
        let bound = bound
            .into_iter()
            .map(|(kernel, inputs, rows, output_cols, cells, accel)| Bound {
                kernel,
                inputs,
                rows,
                output_cols,
                jac: cells
                    .into_iter()
                    .map(|c| {
                        c.and_then(|(r, col, rate)| pattern.find(r, col).map(|slot| (slot, rate)))
                    })
                    .collect(),
                accel,
            })
            .collect::<Vec<_>>();
        let inputs = bound.iter().map(|b| b.inputs.len()).max().unwrap_or(0);
        let tape = tapes
            .iter()
            .map(|t| {
                t.residual
                    .ops
                    .len()
                    .max(t.jacobian.ops.len())
                    .max(t.accel.ops.len())
            })
            .max()
            .unwrap_or(0);
        let tape = tape
            .max(data_tape.ops.len())
            .max(frame_tapes.iter().map(|f| f.0.ops.len()).max().unwrap_or(0));
        let out = tapes
            .iter()
            .map(|t| {
                t.residual
                    .outputs
                    .len()
                    .max(t.jacobian.outputs.len())
                    .max(t.accel.outputs.len())
            })
            .max()
            .unwrap_or(0);
        let scratch = Scratch {
            inputs: vec![0.0; inputs.max(dae.params.len() + 1)],
            tape: vec![0.0; tape],
            out: vec![0.0; out.max(21)],
            frames: vec![0.0; 21 * dae.frames.len()],
        };
        let mut interp = Interpreter {
            data: vec![0.0; dae.data.outputs.len()],
            dae,
            params,
            data_tape,
            frame_tapes,
            tapes,
            bound,
            pattern,
            scratch: RefCell::new(scratch),
        };
        interp.update_data();
        Ok(interp)
    }

    /// The lowered model.
    pub fn dae(&self) -> &Dae {
        &self.dae
    }

    /// Recomputes the per-instance data from the params.
    fn update_data(&mut self) {
        let values: Vec<f64> = self
            .dae
            .data
            .inputs
            .iter()
            .map(|i| {
                if let Input::Param(p) = i {
                    self.params[*p]
                } else {
                    0.0
                }
            })
            .collect();
        let mut tape = vec![0.0; self.data_tape.ops.len()];
        self.data_tape.eval(&values, &mut tape, &mut self.data);
    }

    /// The motion of every frame at `t` into `frames`.
    fn eval_frames(&self, t: f64, s: &mut Scratch) {
        for (f, (tape, inputs)) in self.frame_tapes.iter().enumerate() {
            for (slot, i) in inputs.iter().enumerate() {
                s.inputs[slot] = match i {
                    Input::Param(p) => self.params[*p],
                    _ => t,
                };
            }
            let (inputs, tape_buf, frames) = (&s.inputs, &mut s.tape, &mut s.frames);
            tape.eval(inputs, tape_buf, &mut frames[21 * f..21 * f + 21]);
        }
    }

    /// Runs `which` tape of every instance; `sink(bound, outputs)` takes the results.
    fn each(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        which: fn(&KernelTapes) -> &Tape,
        mut sink: impl FnMut(&Bound, &[f64]),
    ) {
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        self.eval_frames(t, s);
        for b in &self.bound {
            for (slot, src) in b.inputs.iter().enumerate() {
                s.inputs[slot] = match *src {
                    Src::Y(i) => y[i],
                    Src::Yp(i) => yp[i],
                    Src::Data(i) => self.data[i],
                    Src::Param(i) => self.params[i],
                    Src::Time => t,
                    Src::Frame(i) => s.frames[i],
                };
            }
            let tape = which(&self.tapes[b.kernel]);
            let n = tape.outputs.len();
            tape.eval(&s.inputs[..b.inputs.len()], &mut s.tape, &mut s.out[..n]);
            sink(b, &s.out[..n]);
        }
    }

    /// The acceleration-level constraints at (t, y, y'), one per scalar constraint.
    fn accel(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        self.each(
            t,
            y,
            yp,
            |k| &k.accel,
            |b, v| {
                for (c, x) in b.accel.iter().zip(v) {
                    out[*c] += x;
                }
            },
        );
    }
}

impl Model for Interpreter {
    fn n_unknowns(&self) -> usize {
        self.dae.unknowns.len()
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r.fill(0.0);
        self.each(
            t,
            y,
            yp,
            |k| &k.residual,
            |b, v| {
                for (row, x) in b.rows.iter().zip(v) {
                    if let Some(row) = row {
                        r[*row] += x;
                    }
                }
            },
        );
    }

    fn pattern(&self) -> &CscPattern {
        &self.pattern
    }

    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        values.fill(0.0);
        self.each(
            t,
            y,
            yp,
            |k| &k.jacobian,
            |b, v| {
                for (cell, x) in b.jac.iter().zip(v) {
                    if let Some((slot, rate)) = cell {
                        values[*slot] += if *rate { cj * x } else { *x };
                    }
                }
            },
        );
    }

    fn differential(&self) -> &[bool] {
        &self.dae.differential
    }

    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        initial::consistent(self, t0)
    }

    fn n_outputs(&self) -> usize {
        self.dae.outputs.len()
    }

    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.each(
            t,
            y,
            yp,
            |k| &k.residual,
            |b, v| {
                for (col, x) in b.output_cols.iter().zip(v) {
                    out[*col] = *x;
                }
            },
        );
    }

    fn unknown_names(&self) -> Vec<String> {
        self.dae.unknowns.clone()
    }

    fn output_names(&self) -> Vec<String> {
        self.dae.outputs.clone()
    }

    fn param_names(&self) -> Vec<String> {
        self.dae.params.iter().map(|p| p.0.clone()).collect()
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let Some(i) = self.dae.params.iter().position(|p| p.0 == name) else {
            return Err(ParamError::Unknown {
                name: name.into(),
                known: self.param_names(),
            });
        };
        if !value.is_finite() {
            return Err(ParamError::NonFinite {
                name: name.into(),
                value,
            });
        }
        self.params[i] = value;
        self.update_data();
        Ok(())
    }
}

/// Consistent initial values (DESIGN §3): the bodies' initial poses projected onto Φ = 0,
/// their velocities onto Φ_q w + Φ_t = 0, η = 0, q̇ = w, then the acceleration-level system
/// [M Φ_qᵀ; Φ_q 0] [ẇ; μ] = [P − Q; −γ] solved for ẇ and μ.
mod initial {
    use super::*;

    pub(super) fn consistent(m: &Interpreter, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let dae = &m.dae;
        let n = dae.unknowns.len();
        let c = dae.constraints;
        let mut y = vec![0.0; n];
        let mut yp = vec![0.0; n];
        for b in &dae.bodies {
            y[b.q..b.q + 14].copy_from_slice(&m.data[b.initial..b.initial + 14]);
        }
        let q_cols: Vec<usize> = dae.bodies.iter().flat_map(|b| b.q..b.q + 7).collect();
        let w_cols: Vec<usize> = dae.bodies.iter().flat_map(|b| b.q + 7..b.q + 14).collect();
        let mut r = vec![0.0; n];
        let mut values = vec![0.0; m.pattern.nnz()];
        // Φ_q of the position rows (the same matrix is ∂(Φ_q w + Φ_t)/∂w).
        let phi_q =
            |y: &[f64], yp: &[f64], values: &mut [f64], cols: &[usize], rows0: usize| -> Vec<f64> {
                m.jacobian(t0, y, yp, 0.0, values);
                let mut a = vec![0.0; c * cols.len()];
                for (j, &col) in cols.iter().enumerate() {
                    for k in m.pattern.col_range(col) {
                        let row = m.pattern.row_idx()[k];
                        if (rows0..rows0 + c).contains(&row) {
                            a[(row - rows0) * cols.len() + j] = values[k];
                        }
                    }
                }
                a
            };
        // Minimal-norm correction x = −Aᵀ (A Aᵀ)⁻¹ b for the rows of `a` (c × cols).
        let correct = |a: &[f64], b: &[f64], ncols: usize| -> Result<Vec<f64>, ModelError> {
            let mut aat = vec![0.0; c * c];
            for i in 0..c {
                for j in 0..c {
                    aat[j * c + i] = (0..ncols)
                        .map(|k| a[i * ncols + k] * a[j * ncols + k])
                        .sum();
                }
            }
            let mut lu = DenseLu::new(&CscPattern::dense(c));
            lu.factor(&aat).map_err(|_| {
                ModelError::new(
                    "the constraints are redundant or singular at the initial configuration",
                )
            })?;
            let mut z = b.to_vec();
            lu.solve(&mut z)
                .map_err(|_| ModelError::new("the constraint projection is singular"))?;
            Ok((0..ncols)
                .map(|k| -(0..c).map(|i| a[i * ncols + k] * z[i]).sum::<f64>())
                .collect())
        };
        if c > 0 {
            for iteration in 0.. {
                m.residual(t0, &y, &yp, &mut r);
                let phi = r[dae.mu..dae.mu + c].to_vec();
                let norm = phi.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
                if norm < 1e-13 {
                    break;
                }
                if iteration == 50 || !norm.is_finite() {
                    return Err(ModelError::new(format!(
                        "the initial positions cannot be made to satisfy the constraints (residual {norm:e})"
                    )));
                }
                let a = phi_q(&y, &yp, &mut values, &q_cols, dae.mu);
                let dq = correct(&a, &phi, q_cols.len())?;
                for (&col, d) in q_cols.iter().zip(dq) {
                    y[col] += d;
                }
            }
            for _ in 0..3 {
                m.residual(t0, &y, &yp, &mut r);
                let g = r[dae.eta()..dae.eta() + c].to_vec();
                let a = phi_q(&y, &yp, &mut values, &w_cols, dae.eta());
                let dw = correct(&a, &g, w_cols.len())?;
                for (&col, d) in w_cols.iter().zip(dw) {
                    y[col] += d;
                }
            }
        }
        for (&q, &w) in q_cols.iter().zip(&w_cols) {
            yp[q] = y[w];
        }
        // [M Φ_qᵀ; Φ_q 0] [ẇ; μ] = rhs: linear in z = [ẇ, μ]; its matrix by exact probing.
        let nz = w_cols.len() + c;
        let mut acc = vec![0.0; c];
        let eval = |y: &[f64], yp: &[f64], r: &mut Vec<f64>, acc: &mut Vec<f64>| -> Vec<f64> {
            m.residual(t0, y, yp, r);
            m.accel(t0, y, yp, acc);
            w_cols
                .iter()
                .map(|&w| r[w])
                .chain(acc.iter().copied())
                .collect()
        };
        let base = eval(&y, &yp, &mut r, &mut acc);
        let mut a = vec![0.0; nz * nz];
        for j in 0..nz {
            let (mut yj, mut ypj) = (y.clone(), yp.clone());
            if j < w_cols.len() {
                ypj[w_cols[j]] = 1.0;
            } else {
                yj[dae.mu + j - w_cols.len()] = 1.0;
            }
            let col = eval(&yj, &ypj, &mut r, &mut acc);
            for i in 0..nz {
                a[j * nz + i] = col[i] - base[i];
            }
        }
        let mut lu = DenseLu::new(&CscPattern::dense(nz));
        lu.factor(&a).map_err(|_| {
            ModelError::new("the acceleration-level system is singular at the initial state")
        })?;
        let mut z: Vec<f64> = base.iter().map(|x| -x).collect();
        lu.solve(&mut z)
            .map_err(|_| ModelError::new("the acceleration-level system is singular"))?;
        for (j, &w) in w_cols.iter().enumerate() {
            yp[w] = z[j];
        }
        for k in 0..c {
            y[dae.mu + k] = z[w_cols.len() + k];
        }
        Ok((y, yp))
    }
}
