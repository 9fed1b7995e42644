//! The interpreter: the lowered kernels evaluated from tapes, so that a `.mbd` file runs
//! without rustc. With the model's [`crate::lower::layout`], its [`Tapes`] are what the
//! runtime assembles into a model (`mbd_runtime::Assembled::new(layout, tapes)`); generated
//! simulators are the same assembly with compiled kernels.

use std::cell::RefCell;

use mbd_contract::{KernelShape, Kernels, ProgramShape};

use crate::cse::Schedule;
use crate::dae::{Dae, Input, Program};
use crate::dag::{Func, Func2, Op, Tape};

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

/// One kernel's three tapes, compiled.
#[derive(Debug)]
struct KernelRuns {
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
    fn new(p: &Program, tape: &Tape) -> Self {
        ProgramTape {
            tape: Run::new(tape),
            inputs: p.inputs.clone(),
        }
    }
}

/// Every kernel of a model as tapes, each with its scratch buffer, and one buffer for the
/// programs' inputs (evaluation never allocates).
pub struct Tapes {
    kernels: Vec<KernelRuns>,
    data: ProgramTape,
    frames: Vec<ProgramTape>,
    inputs: RefCell<Vec<f64>>,
    shapes: Vec<KernelShape>,
    programs: ProgramShape,
}

impl Tapes {
    /// The scheduled tapes ([`crate::cse`]) of a model, ready to run.
    pub fn new(dae: &Dae, schedule: &Schedule) -> Self {
        let kernels: Vec<KernelRuns> = schedule
            .kernels
            .iter()
            .map(|k| KernelRuns {
                residual: Run::new(&k.residual),
                jacobian: Run::new(&k.jacobian),
                accel: Run::new(&k.accel),
            })
            .collect();
        let data = ProgramTape::new(&dae.data, &schedule.data);
        let frames: Vec<ProgramTape> = dae
            .frames
            .iter()
            .zip(&schedule.frames)
            .map(|(f, tape)| ProgramTape::new(&f.motion, tape))
            .collect();
        let inputs = (std::iter::once(&data).chain(&frames))
            .map(|p| p.inputs.len())
            .max()
            .unwrap_or(0);
        Tapes {
            kernels,
            data,
            frames,
            inputs: RefCell::new(vec![0.0; inputs]),
            shapes: schedule.shapes(dae),
            programs: schedule.programs(dae),
        }
    }

    fn run_program(
        &self,
        p: &ProgramTape,
        t: f64,
        params: &[f64],
        signals: &[f64],
        out: &mut [f64],
    ) {
        let mut inputs = self.inputs.borrow_mut();
        for (slot, value) in inputs
            .iter_mut()
            .zip(Program::input_values(&p.inputs, params, signals, t))
        {
            *slot = value;
        }
        p.tape.eval(&inputs[..p.inputs.len()], out);
    }
}

impl Kernels for Tapes {
    fn data(&self, params: &[f64], data: &mut [f64]) {
        self.run_program(&self.data, 0.0, params, &[], data);
    }

    fn frames(&self, t: f64, params: &[f64], signals: &[f64], frames: &mut [f64]) {
        for (p, out) in self.frames.iter().zip(frames.chunks_exact_mut(21)) {
            self.run_program(p, t, params, signals, out);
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

    fn shape(&self, kernel: usize) -> Option<KernelShape> {
        self.shapes.get(kernel).copied()
    }

    fn programs(&self) -> ProgramShape {
        self.programs
    }
}

/// What an instruction does; its operands `[a, b, c]` are slots of the scratch (unused ones 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Add,
    /// `a − b`, for `a + (−b)` whose negation has no other use (IEEE `a − b` is `a + (−b)`).
    Sub,
    Mul,
    /// `a · b + c`, for a sum whose product has no other use (rounded twice, not fused).
    MulAdd,
    Div,
    Neg,
    /// `a^n`, with `n` in the second operand as the bits of an `i32`.
    Powi,
    Pow,
    Call(Func),
    Call2(Func2),
}

impl Kind {
    /// An order of the kinds, so that instructions of one kind can be put side by side.
    fn rank(self) -> u16 {
        let (kind, func) = match self {
            Kind::Add => (0, 0),
            Kind::Sub => (1, 0),
            Kind::Mul => (2, 0),
            Kind::MulAdd => (3, 0),
            Kind::Div => (4, 0),
            Kind::Neg => (5, 0),
            Kind::Powi => (6, 0),
            Kind::Pow => (7, 0),
            Kind::Call(f) => (8, f as u16),
            Kind::Call2(f) => (9, f as u16),
        };
        kind * 16 + func
    }

    /// How many of the operands `[a, b, c]` are slots (Powi's `b` is an exponent).
    fn reads(self) -> usize {
        match self {
            Kind::Neg | Kind::Powi | Kind::Call(_) => 1,
            Kind::MulAdd => 3,
            _ => 2,
        }
    }
}

/// Consecutive instructions of one kind: the interpreter dispatches once per batch, not once
/// per instruction.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Batch {
    kind: Kind,
    /// Its instructions: from the previous batch's `end` to this one.
    end: u32,
}

/// A tape rearranged for the interpreter, computing the same values bit for bit:
/// - the constants sit in the scratch from the start ([`Compiled::scratch`]) and the inputs
///   are copied in as one block;
/// - a product or a negation that feeds only a sum is merged into it (`a·b + c`, `a − b`);
/// - the instructions are sorted by depth (1 + the deepest operand's depth), and within one
///   depth by kind, so that runs of one kind form [`Batch`]es. Each batch is a loop with no
///   dispatch inside; dispatching every instruction, the branch on its kind was mispredicted
///   often enough to cost more than the arithmetic.
#[derive(Clone, Debug, PartialEq)]
struct Compiled {
    /// Slots `0..consts.len()`: the constants.
    consts: Vec<f64>,
    /// Slots `consts.len()..base`: the inputs `0..base − consts.len()`.
    base: usize,
    /// Instruction `k` writes slot `base + k`; its operands.
    operands: Vec<[u32; 3]>,
    /// The instructions' kinds, batch by batch.
    batches: Vec<Batch>,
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
                        Op::Mul(p, q) if merged[x as usize] => {
                            Some((Kind::MulAdd, [s(p), s(q), s(y)]))
                        }
                        Op::Neg(p) if merged[x as usize] => Some((Kind::Sub, [s(y), s(p), 0])),
                        _ => None,
                    };
                    inner(a, b)
                        .or_else(|| inner(b, a))
                        .unwrap_or((Kind::Add, [s(a), s(b), 0]))
                }
                Op::Mul(a, b) => (Kind::Mul, [s(a), s(b), 0]),
                Op::Div(a, b) => (Kind::Div, [s(a), s(b), 0]),
                Op::Neg(a) => (Kind::Neg, [s(a), 0, 0]),
                Op::Powi(a, p) => (Kind::Powi, [s(a), p as u32, 0]),
                Op::Pow(a, b) => (Kind::Pow, [s(a), s(b), 0]),
                Op::Call(f, a) => (Kind::Call(f), [s(a), 0, 0]),
                Op::Call2(f, a, b) => (Kind::Call2(f), [s(a), s(b), 0]),
            };
            slot[k] = (base + steps.len()) as u32;
            steps.push(step);
        }
        let (operands, batches, place) = batch(base, &steps);
        Compiled {
            consts,
            base,
            operands,
            batches,
            outputs: tape.outputs.iter().map(|&o| place(slot[o])).collect(),
        }
    }

    /// A scratch buffer for [`Compiled::eval`], with the constants in place.
    pub fn scratch(&self) -> Vec<f64> {
        let mut s = vec![f64::NAN; self.base + self.operands.len()];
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
        let mut start = 0;
        for batch in &self.batches {
            let end = batch.end as usize;
            let (ops, at) = (&self.operands[start..end], self.base + start);
            start = end;
            // `v` is the scratch, `[a, b, c]` an instruction's operands.
            match batch.kind {
                Kind::Add => each(scratch, at, ops, |v, [a, b, _]| v[a] + v[b]),
                Kind::Sub => each(scratch, at, ops, |v, [a, b, _]| v[a] - v[b]),
                Kind::Mul => each(scratch, at, ops, |v, [a, b, _]| v[a] * v[b]),
                Kind::MulAdd => each(scratch, at, ops, |v, [a, b, c]| v[a] * v[b] + v[c]),
                Kind::Div => each(scratch, at, ops, |v, [a, b, _]| v[a] / v[b]),
                Kind::Neg => each(scratch, at, ops, |v, [a, _, _]| -v[a]),
                Kind::Powi => each(scratch, at, ops, |v, [a, n, _]| v[a].powi(n as u32 as i32)),
                Kind::Pow => each(scratch, at, ops, |v, [a, b, _]| v[a].powf(v[b])),
                Kind::Call(f) => each(scratch, at, ops, |v, [a, _, _]| f.apply(v[a])),
                Kind::Call2(f) => each(scratch, at, ops, |v, [a, b, _]| f.apply(v[a], v[b])),
            }
        }
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[s as usize];
        }
    }
}

/// Runs one batch: instruction `k` of `ops` writes `value(scratch, its operands)` into slot
/// `at + k` (a loop per kind, monomorphised, with no dispatch inside).
fn each(
    scratch: &mut [f64],
    at: usize,
    ops: &[[u32; 3]],
    value: impl Fn(&[f64], [usize; 3]) -> f64,
) {
    for (s, op) in (at..).zip(ops) {
        scratch[s] = value(scratch, op.map(|i| i as usize));
    }
}

/// Sorts the instructions `steps` (instruction `k` writing slot `base + k`) by depth and, within
/// a depth, by kind; returns their operands in the new order, the batches, and where a slot
/// moved to.
fn batch(
    base: usize,
    steps: &[(Kind, [u32; 3])],
) -> (Vec<[u32; 3]>, Vec<Batch>, impl Fn(u32) -> u32) {
    let step_of = move |slot: u32| (slot as usize).checked_sub(base);
    let mut depth = vec![0u32; steps.len()];
    for (k, (kind, ops)) in steps.iter().enumerate() {
        depth[k] = 1 + ops[..kind.reads()]
            .iter()
            .filter_map(|&a| step_of(a).map(|j| depth[j]))
            .max()
            .unwrap_or(0);
    }
    let mut order: Vec<usize> = (0..steps.len()).collect();
    order.sort_by_key(|&k| (depth[k], steps[k].0.rank(), k));
    let mut moved = vec![0u32; steps.len()];
    for (new, &old) in order.iter().enumerate() {
        moved[old] = (base + new) as u32;
    }
    let place = move |slot: u32| step_of(slot).map_or(slot, |j| moved[j]);
    let mut operands = Vec::with_capacity(steps.len());
    let mut batches: Vec<Batch> = Vec::new();
    for &old in &order {
        let (kind, mut ops) = steps[old];
        for a in &mut ops[..kind.reads()] {
            *a = place(*a);
        }
        operands.push(ops);
        let end = operands.len() as u32;
        match batches.last_mut() {
            Some(last) if last.kind == kind => last.end = end,
            _ => batches.push(Batch { kind, end }),
        }
    }
    (operands, batches, place)
}

#[cfg(test)]
mod tests {
    use super::{Compiled, Kind};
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
        assert!(code.operands.len() < tape.ops.len());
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

    /// Independent instructions of one depth run as one batch per kind, whatever order the
    /// tape had them in, and still give the tape's values.
    #[test]
    fn instructions_of_one_depth_and_kind_form_one_batch() {
        let mut dag = Dag::new();
        let (_, x) = dag.var("x");
        let (_, y) = dag.var("y");
        let (_, z) = dag.var("z");
        let outs = [
            dag.mul(x, y),
            dag.add(x, y),
            dag.mul(y, z),
            dag.add(y, z),
            dag.mul(x, z),
        ];
        let sum = dag.add(outs[0], outs[3]);
        let outs = [outs.as_slice(), &[sum]].concat();
        let tape = Tape::new(&dag, &outs);
        let code = Compiled::new(&tape);
        let kinds: Vec<Kind> = code.batches.iter().map(|b| b.kind).collect();
        assert_eq!(kinds, [Kind::Add, Kind::Mul, Kind::Add]);
        let vars = [0.7, -1.3, 2.9];
        let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
        tape.eval(&vars, &mut vec![0.0; tape.ops.len()], &mut a);
        code.eval(&vars, &mut code.scratch(), &mut b);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    }
}
