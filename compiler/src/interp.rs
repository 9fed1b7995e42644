//! The interpreter: the lowered kernels evaluated from tapes, so that a `.mbd` file runs
//! without rustc. It is an [`Assembled`] model whose [`Kernels`] are [`Tapes`]; generated
//! simulators are the same assembly with compiled kernels.

use std::cell::RefCell;

use crate::dag::{ExprId, Tape};
use crate::lower::{Dae, Input, LowerError, Program, layout};
use mbd_runtime::assembly::{Assembled, Kernels};

/// A lowered model run from tapes.
pub type Interpreter = Assembled<Tapes>;

/// Builds the interpreter of a lowered model.
pub fn interpret(dae: &Dae) -> Result<Interpreter, LowerError> {
    Ok(Assembled::new(layout(dae)?, Tapes::new(dae)))
}

/// One kernel's three tapes.
#[derive(Clone, Debug)]
struct KernelTapes {
    residual: Tape,
    jacobian: Tape,
    accel: Tape,
}

/// A program's tape and the params or time behind each of its inputs.
#[derive(Clone, Debug)]
struct ProgramTape {
    tape: Tape,
    inputs: Vec<Input>,
}

impl ProgramTape {
    fn new(p: &Program) -> Self {
        ProgramTape {
            tape: Tape::new(&p.dag, &p.outputs),
            inputs: p.inputs.clone(),
        }
    }
}

/// Every kernel of a model as tapes, with one scratch buffer (evaluation never allocates).
pub struct Tapes {
    kernels: Vec<KernelTapes>,
    data: ProgramTape,
    frames: Vec<ProgramTape>,
    scratch: RefCell<(Vec<f64>, Vec<f64>)>,
    sizes: (usize, usize),
}

impl Tapes {
    /// The tapes of a lowered model.
    pub fn new(dae: &Dae) -> Self {
        let kernels: Vec<KernelTapes> = dae
            .kernels
            .iter()
            .map(|k| {
                let tape = |exprs: Vec<ExprId>| Tape::new(&k.dag, &exprs);
                KernelTapes {
                    residual: tape(k.residual.iter().map(|r| r.1).collect()),
                    jacobian: tape(k.jacobian.iter().map(|j| j.2).collect()),
                    accel: tape(k.accel.iter().map(|a| a.1).collect()),
                }
            })
            .collect();
        let data = ProgramTape::new(&dae.data);
        let frames: Vec<ProgramTape> = dae
            .frames
            .iter()
            .map(|f| ProgramTape::new(&f.motion))
            .collect();
        let all = kernels
            .iter()
            .flat_map(|k| [&k.residual, &k.jacobian, &k.accel])
            .chain(std::iter::once(&data.tape))
            .chain(frames.iter().map(|f| &f.tape));
        let ops = all.clone().map(|t| t.ops.len()).max().unwrap_or(0);
        let outs = all.map(|t| t.outputs.len()).max().unwrap_or(0);
        let inputs = dae
            .kernels
            .iter()
            .map(|k| k.inputs.len())
            .chain(std::iter::once(dae.params.len() + 1))
            .max()
            .unwrap_or(0);
        Tapes {
            kernels,
            data,
            frames,
            scratch: RefCell::new((vec![0.0; ops], vec![0.0; inputs])),
            sizes: (inputs, outs),
        }
    }

    fn run_program(&self, p: &ProgramTape, t: f64, params: &[f64], out: &mut [f64]) {
        let mut guard = self.scratch.borrow_mut();
        let (tape, inputs) = &mut *guard;
        for (slot, value) in inputs
            .iter_mut()
            .zip(Program::input_values(&p.inputs, params, t))
        {
            *slot = value;
        }
        p.tape.eval(&inputs[..p.inputs.len()], tape, out);
    }

    fn run(&self, tape: &Tape, inputs: &[f64], out: &mut [f64]) {
        let mut guard = self.scratch.borrow_mut();
        tape.eval(inputs, &mut guard.0, out);
    }
}

impl Kernels for Tapes {
    fn data(&self, params: &[f64], data: &mut [f64]) {
        self.run_program(&self.data, 0.0, params, data);
    }

    fn frames(&self, t: f64, params: &[f64], frames: &mut [f64]) {
        for (f, p) in self.frames.iter().enumerate() {
            self.run_program(p, t, params, &mut frames[21 * f..21 * f + 21]);
        }
    }

    fn residual(&self, kernel: usize, inputs: &[f64], out: &mut [f64]) {
        self.run(&self.kernels[kernel].residual, inputs, out);
    }

    fn jacobian(&self, kernel: usize, inputs: &[f64], out: &mut [f64]) {
        self.run(&self.kernels[kernel].jacobian, inputs, out);
    }

    fn accel(&self, kernel: usize, inputs: &[f64], out: &mut [f64]) {
        self.run(&self.kernels[kernel].accel, inputs, out);
    }

    fn sizes(&self) -> (usize, usize) {
        self.sizes
    }
}
