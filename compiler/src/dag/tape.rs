//! A tape: the nodes that a set of outputs needs, each scheduled once, in topological order.
//! The interpreter evaluates tapes; the emitter prints them as straight-line Rust.

use super::{Dag, ExprId, Func, Func2, Node};

/// One instruction: operands are slots of earlier instructions (`u32`, so an instruction is
/// 16 bytes and a tape stays in cache).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    /// A constant.
    Const(f64),
    /// Input `i` of the value slice.
    Var(u32),
    /// `a + b`
    Add(u32, u32),
    /// `a · b`
    Mul(u32, u32),
    /// `a / b`
    Div(u32, u32),
    /// `−a`
    Neg(u32),
    /// `a^n`
    Powi(u32, i32),
    /// `a^b`
    Pow(u32, u32),
    /// `f(a)`
    Call(Func, u32),
    /// `f(a, b)`
    Call2(Func2, u32, u32),
}

/// Straight-line code for some outputs of a DAG: instruction `k` writes slot `k`.
#[derive(Clone, Debug, PartialEq)]
pub struct Tape {
    /// The instructions.
    pub ops: Vec<Op>,
    /// The slot of each output.
    pub outputs: Vec<usize>,
}

impl Tape {
    /// Schedules every node that `outputs` depend on, once each (common subexpressions of
    /// different outputs are computed once).
    pub fn new(dag: &Dag, outputs: &[ExprId]) -> Tape {
        let Some(last) = outputs.iter().map(|e| e.index()).max() else {
            return Tape {
                ops: Vec::new(),
                outputs: Vec::new(),
            };
        };
        let mut needed = vec![false; last + 1];
        for e in outputs {
            needed[e.index()] = true;
        }
        for i in (0..=last).rev() {
            if needed[i] {
                for c in dag.nodes()[i].children() {
                    needed[c.index()] = true;
                }
            }
        }
        let mut slot = vec![usize::MAX; last + 1];
        let mut ops = Vec::new();
        for i in 0..=last {
            if !needed[i] {
                continue;
            }
            let s = |e: ExprId| slot[e.index()] as u32;
            let op = match dag.nodes()[i] {
                Node::Const(bits) => Op::Const(f64::from_bits(bits)),
                Node::Var(v) => Op::Var(v.index() as u32),
                Node::Add(a, b) => Op::Add(s(a), s(b)),
                Node::Mul(a, b) => Op::Mul(s(a), s(b)),
                Node::Div(a, b) => Op::Div(s(a), s(b)),
                Node::Neg(a) => Op::Neg(s(a)),
                Node::Powi(a, n) => Op::Powi(s(a), n),
                Node::Pow(a, b) => Op::Pow(s(a), s(b)),
                Node::Call(f, a) => Op::Call(f, s(a)),
                Node::Call2(f, a, b) => Op::Call2(f, s(a), s(b)),
            };
            slot[i] = ops.len();
            ops.push(op);
        }
        Tape {
            ops,
            outputs: outputs.iter().map(|e| slot[e.index()]).collect(),
        }
    }

    /// Runs the tape: `scratch` must hold `ops.len()` values; outputs go to `out`.
    pub fn eval(&self, vars: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        for (k, op) in self.ops.iter().enumerate() {
            let v = |i: u32| scratch[i as usize];
            scratch[k] = match *op {
                Op::Const(c) => c,
                Op::Var(i) => vars.get(i as usize).copied().unwrap_or(f64::NAN),
                Op::Add(a, b) => v(a) + v(b),
                Op::Mul(a, b) => v(a) * v(b),
                Op::Div(a, b) => v(a) / v(b),
                Op::Neg(a) => -v(a),
                Op::Powi(a, n) => v(a).powi(n),
                Op::Pow(a, b) => v(a).powf(v(b)),
                Op::Call(f, a) => f.apply(v(a)),
                Op::Call2(f, a, b) => f.apply(v(a), v(b)),
            };
        }
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[s];
        }
    }
}
