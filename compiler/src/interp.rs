//! The interpreter: the lowered kernels evaluated from tapes, so that a `.mbd` file runs
//! without rustc. It is an [`Assembled`] model whose [`Kernels`] are [`Tapes`]; generated
//! simulators are the same assembly with compiled kernels.

use std::cell::RefCell;

use crate::dag::{ExprId, Func, Func2, Op, Tape};
use crate::lower::{Dae, Input, LowerError, Program, layout};
use mbd_runtime::assembly::{Assembled, Kernels};

/// A lowered model run from tapes.
pub type Interpreter = Assembled<Tapes>;

/// Builds the interpreter of a lowered model.
pub fn interpret(dae: &Dae) -> Result<Interpreter, LowerError> {
    Ok(Assembled::new(layout(dae)?, Tapes::new(dae)))
}

/// A compiled tape and its own scratch (the constants stay in it from call to call).
#[derive(Debug)]
struct Run {
    code: Compiled,
    scratch: RefCell<Vec<f64>>,
}

impl Run {
    fn new(tape: &Tape) -> Self {
        let code = Compiled::new(tape);
        let scratch = RefCell::new(code.scratch());
        Run { code, scratch }
    }

    fn eval(&self, inputs: &[f64], out: &mut [f64]) {
        self.code.eval(inputs, &mut self.scratch.borrow_mut(), out);
    }
}

/// One kernel's three tapes.
#[derive(Debug)]
struct KernelTapes {
    residual: Run,
    jacobian: Run,
    accel: Run,
}

/// A program's tape and the params or time behind each of its inputs.
#[derive(Debug)]
struct ProgramTape {
    tape: Run,
    inputs: Vec<Input>,
}

impl ProgramTape {
    fn new(p: &Program) -> Self {
        ProgramTape {
            tape: Run::new(&Tape::new(&p.dag, &p.outputs)),
            inputs: p.inputs.clone(),
        }
    }
}

/// Every kernel of a model as tapes, each with its scratch buffer, and one buffer for the
/// programs' inputs (evaluation never allocates).
pub struct Tapes {
    kernels: Vec<KernelTapes>,
    data: ProgramTape,
    frames: Vec<ProgramTape>,
    inputs: RefCell<Vec<f64>>,
    sizes: (usize, usize),
}

impl Tapes {
    /// The tapes of a lowered model.
    pub fn new(dae: &Dae) -> Self {
        let kernels: Vec<KernelTapes> = dae
            .kernels
            .iter()
            .map(|k| {
                let tape = |exprs: Vec<ExprId>| Run::new(&Tape::new(&k.dag, &exprs));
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
        let outs = all.map(|t| t.code.outputs.len()).max().unwrap_or(0);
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
            inputs: RefCell::new(vec![0.0; inputs]),
            sizes: (inputs, outs),
        }
    }

    fn run_program(&self, p: &ProgramTape, t: f64, params: &[f64], out: &mut [f64]) {
        let mut inputs = self.inputs.borrow_mut();
        for (slot, value) in inputs
            .iter_mut()
            .zip(Program::input_values(&p.inputs, params, t))
        {
            *slot = value;
        }
        p.tape.eval(&inputs[..p.inputs.len()], out);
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
        self.kernels[kernel].residual.eval(inputs, out);
    }

    fn jacobian(&self, kernel: usize, inputs: &[f64], out: &mut [f64]) {
        self.kernels[kernel].jacobian.eval(inputs, out);
    }

    fn accel(&self, kernel: usize, inputs: &[f64], out: &mut [f64]) {
        self.kernels[kernel].accel.eval(inputs, out);
    }

    fn sizes(&self) -> (usize, usize) {
        self.sizes
    }
}

/// One instruction of a [`Compiled`] tape; operands are slots of its scratch.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    Add(u32, u32),
    /// `a − b`, for `a + (−b)` whose negation has no other use (IEEE `a − b` is `a + (−b)`).
    Sub(u32, u32),
    Mul(u32, u32),
    /// `a · b + c`, for a sum whose product has no other use (rounded twice, not fused).
    MulAdd(u32, u32, u32),
    Div(u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Pow(u32, u32),
    Call(Func, u32),
    Call2(Func2, u32, u32),
}

/// A tape rearranged for the interpreter, computing the same values bit for bit: the
/// constants sit in the scratch from the start ([`Compiled::scratch`]), the inputs are copied
/// in as one block, and only arithmetic is dispatched per call, with a product or a negation
/// that feeds only a sum merged into it.
#[derive(Clone, Debug, PartialEq)]
struct Compiled {
    /// Slots `0..consts.len()`: the constants.
    consts: Vec<f64>,
    /// Slots `consts.len()..base`: the inputs `0..base − consts.len()`.
    base: usize,
    /// Step `k` writes slot `base + k`.
    steps: Vec<Step>,
    /// The slot of each output.
    outputs: Vec<u32>,
}

impl Compiled {
    /// `tape` as the interpreter runs it.
    pub fn new(tape: &Tape) -> Compiled {
        let n = tape.ops.len();
        let mut uses = vec![0u32; n];
        let operands = |op: &Op| -> [Option<u32>; 2] {
            match *op {
                Op::Const(_) | Op::Var(_) => [None, None],
                Op::Neg(a) | Op::Powi(a, _) | Op::Call(_, a) => [Some(a), None],
                Op::Add(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Pow(a, b) => [Some(a), Some(b)],
                Op::Call2(_, a, b) => [Some(a), Some(b)],
            }
        };
        for op in &tape.ops {
            for a in operands(op).into_iter().flatten() {
                uses[a as usize] += 1;
            }
        }
        for &o in &tape.outputs {
            uses[o] += 1;
        }
        let consts: Vec<f64> = tape
            .ops
            .iter()
            .filter_map(|op| match *op {
                Op::Const(c) => Some(c),
                _ => None,
            })
            .collect();
        let n_vars = tape
            .ops
            .iter()
            .filter_map(|op| match *op {
                Op::Var(i) => Some(i as usize + 1),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let base = consts.len() + n_vars;
        // Whether op `k` is merged into its one user (and so has no slot).
        let single = |k: u32| uses[k as usize] == 1;
        let mut merged = vec![false; n];
        for op in &tape.ops {
            if let Op::Add(a, b) = *op {
                let is = |k: u32, f: fn(&Op) -> bool| single(k) && f(&tape.ops[k as usize]);
                let mul: fn(&Op) -> bool = |op| matches!(op, Op::Mul(..));
                let neg: fn(&Op) -> bool = |op| matches!(op, Op::Neg(..));
                let pick = [(a, mul), (b, mul), (b, neg), (a, neg)]
                    .into_iter()
                    .find(|&(k, f)| is(k, f));
                if let Some((k, _)) = pick {
                    merged[k as usize] = true;
                }
            }
        }
        let mut slot = vec![u32::MAX; n];
        let mut steps = Vec::new();
        let mut n_consts = 0;
        for (k, op) in tape.ops.iter().enumerate() {
            let s = |a: u32| slot[a as usize];
            let step = match *op {
                Op::Const(_) => {
                    slot[k] = n_consts;
                    n_consts += 1;
                    continue;
                }
                Op::Var(i) => {
                    slot[k] = (consts.len() + i as usize) as u32;
                    continue;
                }
                _ if merged[k] => continue,
                Op::Add(a, b) => {
                    let inner = |x: u32, y: u32| match tape.ops[x as usize] {
                        Op::Mul(p, q) if merged[x as usize] => Some(Step::MulAdd(s(p), s(q), s(y))),
                        Op::Neg(p) if merged[x as usize] => Some(Step::Sub(s(y), s(p))),
                        _ => None,
                    };
                    inner(a, b)
                        .or_else(|| inner(b, a))
                        .unwrap_or(Step::Add(s(a), s(b)))
                }
                Op::Mul(a, b) => Step::Mul(s(a), s(b)),
                Op::Div(a, b) => Step::Div(s(a), s(b)),
                Op::Neg(a) => Step::Neg(s(a)),
                Op::Powi(a, p) => Step::Powi(s(a), p),
                Op::Pow(a, b) => Step::Pow(s(a), s(b)),
                Op::Call(f, a) => Step::Call(f, s(a)),
                Op::Call2(f, a, b) => Step::Call2(f, s(a), s(b)),
            };
            slot[k] = (base + steps.len()) as u32;
            steps.push(step);
        }
        Compiled {
            consts,
            base,
            steps,
            outputs: tape.outputs.iter().map(|&o| slot[o]).collect(),
        }
    }

    /// A scratch buffer for [`Compiled::eval`], with the constants in place.
    pub fn scratch(&self) -> Vec<f64> {
        let mut s = vec![f64::NAN; self.base + self.steps.len()];
        s[..self.consts.len()].copy_from_slice(&self.consts);
        s
    }

    /// Runs the tape: `scratch` must come from [`Compiled::scratch`] (it is reused from call to
    /// call); outputs go to `out`. Inputs past the end of `vars` read as NaN.
    pub fn eval(&self, vars: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        let inputs = &mut scratch[self.consts.len()..self.base];
        let n = inputs.len().min(vars.len());
        inputs[..n].copy_from_slice(&vars[..n]);
        inputs[n..].fill(f64::NAN);
        let base = self.base;
        for (k, step) in self.steps.iter().enumerate() {
            let v = |i: u32| scratch[i as usize];
            scratch[base + k] = match *step {
                Step::Add(a, b) => v(a) + v(b),
                Step::Sub(a, b) => v(a) - v(b),
                Step::Mul(a, b) => v(a) * v(b),
                Step::MulAdd(a, b, c) => v(a) * v(b) + v(c),
                Step::Div(a, b) => v(a) / v(b),
                Step::Neg(a) => -v(a),
                Step::Powi(a, n) => v(a).powi(n),
                Step::Pow(a, b) => v(a).powf(v(b)),
                Step::Call(f, a) => f.apply(v(a)),
                Step::Call2(f, a, b) => f.apply(v(a), v(b)),
            };
        }
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[s as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Compiled;
    use crate::dag::{Dag, Func, Tape};

    /// The merged forms (a·b + c, a + (−b)), a product and a negation with two uses (not
    /// merged), constants and an input past the end of the values: bit for bit the tape.
    #[test]
    fn compiled_tapes_compute_what_tapes_do() {
        let mut dag = Dag::new();
        let (_, x) = dag.var("x");
        let (_, y) = dag.var("y");
        let (_, z) = dag.var("z");
        let (_, w) = dag.var("w");
        let c = dag.constant(0.3);
        let xy = dag.mul(x, y);
        let fma = dag.add(xy, z);
        let sub = dag.sub(fma, c);
        let shared = dag.mul(x, z);
        let s1 = dag.add(shared, y);
        let s2 = dag.add(shared, s1);
        let n = dag.neg(s2);
        let n1 = dag.add(n, x);
        let n2 = dag.mul(n, n1);
        let sin = dag.call(Func::Sin, n2);
        let late = dag.add(w, sin);
        let outs = [sub, s2, n2, sin, late, x, c];
        let tape = Tape::new(&dag, &outs);
        let code = Compiled::new(&tape);
        assert!(code.steps.len() < tape.ops.len());
        let vars = [0.7, -1.3, 2.9];
        let (mut a, mut b) = ([0.0; 7], [0.0; 7]);
        let mut scratch = vec![0.0; tape.ops.len()];
        tape.eval(&vars, &mut scratch, &mut a);
        let mut scratch = code.scratch();
        for _ in 0..2 {
            code.eval(&vars, &mut scratch, &mut b);
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        }
    }
}
