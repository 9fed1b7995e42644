//! The symbolic expression DAG that equations of motion are built in.
//!
//! Invariants (checked by [`Dag::verify`]):
//! - **children before parents**: every node's operands have smaller ids, so the node vector
//!   is a topological order and evaluation is one forward sweep;
//! - **hash-consed**: a node is stored once; building the same node again returns the same id,
//!   so common subexpressions are shared by construction (within and across outputs);
//! - **simplified on insertion**: constants are folded and `x·0`, `x·1`, `x+0`, `−−x`,
//!   `x + (−x)`, `x^0`, `x^1` never appear; commutative operands are ordered by id.
//!
//! Derivatives ([`Dag::diff`]) are built in the same DAG, so they share nodes with the
//! expressions they come from. A [`Tape`] schedules the nodes that a set of outputs needs, each
//! once: that is the common-subexpression elimination of a kernel, and what the interpreter runs
//! and the emitter prints.

mod diff;
mod tape;

use std::collections::HashMap;
use std::fmt;

pub use tape::{Op, Tape};

/// A node of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(u32);

impl ExprId {
    /// The node's position in the DAG (also a topological rank).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A symbolic input of the DAG (an unknown, its derivative, a param, time, a constant of an
/// element instance...). What it stands for is the caller's business; the DAG knows its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarId(u32);

impl VarId {
    /// The variable's position in [`Dag::vars`] and in value slices passed to [`Dag::eval`].
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The variable at position `i` (positions are given out in order by [`Dag::var`]).
    pub fn from_index(i: usize) -> VarId {
        VarId(i as u32)
    }
}

/// Functions of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Func {
    /// sin
    Sin,
    /// cos
    Cos,
    /// tan
    Tan,
    /// exp
    Exp,
    /// natural logarithm
    Ln,
    /// square root
    Sqrt,
    /// absolute value
    Abs,
    /// 1 for x ≥ 0, else 0 (its derivative is taken as 0)
    Step,
}

impl Func {
    /// Applies the function.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Sqrt => x.sqrt(),
            Func::Abs => x.abs(),
            Func::Step => {
                if x >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Its name in the language and in generated code.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Step => "step",
        }
    }
}

/// Functions of two arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Func2 {
    /// atan2(y, x)
    Atan2,
    /// the smaller
    Min,
    /// the larger
    Max,
}

impl Func2 {
    /// Applies the function.
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Func2::Atan2 => a.atan2(b),
            Func2::Min => a.min(b),
            Func2::Max => a.max(b),
        }
    }
}

/// The operations. `a − b` is `a + (−b)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant (its bits, so that nodes hash; never NaN).
    Const(u64),
    /// An input.
    Var(VarId),
    /// `a + b`
    Add(ExprId, ExprId),
    /// `a · b`
    Mul(ExprId, ExprId),
    /// `a / b`
    Div(ExprId, ExprId),
    /// `−a`
    Neg(ExprId),
    /// `a^n` for a whole `n`
    Powi(ExprId, i32),
    /// `a^b`
    Pow(ExprId, ExprId),
    /// `f(a)`
    Call(Func, ExprId),
    /// `f(a, b)`
    Call2(Func2, ExprId, ExprId),
}

impl Node {
    /// The operands.
    pub fn children(&self) -> impl Iterator<Item = ExprId> {
        let (a, b) = match *self {
            Node::Const(_) | Node::Var(_) => (None, None),
            Node::Neg(a) | Node::Powi(a, _) | Node::Call(_, a) => (Some(a), None),
            Node::Add(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Pow(a, b)
            | Node::Call2(_, a, b) => (Some(a), Some(b)),
        };
        a.into_iter().chain(b)
    }
}

/// The expression DAG: an arena of hash-consed nodes. See the module docs for its invariants.
#[derive(Clone, Default)]
pub struct Dag {
    nodes: Vec<Node>,
    index: HashMap<Node, ExprId>,
    vars: Vec<String>,
    var_nodes: Vec<ExprId>,
}

impl fmt::Debug for Dag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Dag({} nodes, {} vars)",
            self.nodes.len(),
            self.vars.len()
        )
    }
}

impl Dag {
    /// An empty DAG.
    pub fn new() -> Self {
        Dag::default()
    }

    /// The nodes, in topological order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The node behind an id.
    pub fn node(&self, e: ExprId) -> Node {
        self.nodes[e.index()]
    }

    /// The names of the inputs, by [`VarId::index`].
    pub fn vars(&self) -> &[String] {
        &self.vars
    }

    /// A new input named `name`.
    pub fn var(&mut self, name: impl Into<String>) -> (VarId, ExprId) {
        let v = VarId(self.vars.len() as u32);
        self.vars.push(name.into());
        let e = self.insert(Node::Var(v));
        self.var_nodes.push(e);
        (v, e)
    }

    /// The node of an input.
    pub fn var_expr(&self, v: VarId) -> ExprId {
        self.var_nodes[v.index()]
    }

    /// The constant's value, if `e` is one.
    pub fn as_const(&self, e: ExprId) -> Option<f64> {
        match self.node(e) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    fn is(&self, e: ExprId, v: f64) -> bool {
        self.as_const(e) == Some(v)
    }

    fn insert(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(node);
        self.index.insert(node, id);
        id
    }

    /// A constant. NaN is stored as NaN's canonical bits, so it still hash-conses.
    pub fn constant(&mut self, v: f64) -> ExprId {
        let v = if v == 0.0 { 0.0 } else { v }; // one zero: −0 and +0 are the same node
        let bits = if v.is_nan() {
            f64::NAN.to_bits()
        } else {
            v.to_bits()
        };
        self.insert(Node::Const(bits))
    }

    /// `a + b`
    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x + y),
            (Some(0.0), _) => return b,
            (_, Some(0.0)) => return a,
            _ => {}
        }
        if self.node(a) == Node::Neg(b) || self.node(b) == Node::Neg(a) {
            return self.constant(0.0);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.insert(Node::Add(a, b))
    }

    /// `a − b`
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        if a == b {
            return self.constant(0.0);
        }
        let nb = self.neg(b);
        self.add(a, nb)
    }

    /// `a · b`
    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x * y),
            (Some(0.0), _) | (_, Some(0.0)) => return self.constant(0.0),
            (Some(1.0), _) => return b,
            (_, Some(1.0)) => return a,
            (Some(-1.0), _) => return self.neg(b),
            (_, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        // Pull negations out so that −a·b and a·(−b) are one node.
        if let Node::Neg(x) = self.node(a) {
            let p = self.mul(x, b);
            return self.neg(p);
        }
        if let Node::Neg(y) = self.node(b) {
            let p = self.mul(a, y);
            return self.neg(p);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.insert(Node::Mul(a, b))
    }

    /// `a / b`
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x / y),
            (Some(0.0), _) => return self.constant(0.0),
            (_, Some(1.0)) => return a,
            (_, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        if a == b {
            return self.constant(1.0);
        }
        self.insert(Node::Div(a, b))
    }

    /// `−a`
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        if let Some(x) = self.as_const(a) {
            return self.constant(-x);
        }
        if let Node::Neg(x) = self.node(a) {
            return x;
        }
        self.insert(Node::Neg(a))
    }

    /// `a^n`
    pub fn powi(&mut self, a: ExprId, n: i32) -> ExprId {
        match n {
            0 => return self.constant(1.0),
            1 => return a,
            _ => {}
        }
        if let Some(x) = self.as_const(a) {
            return self.constant(x.powi(n));
        }
        self.insert(Node::Powi(a, n))
    }

    /// `a^b`; a constant whole `b` up to 64 in size becomes [`Dag::powi`].
    pub fn pow(&mut self, a: ExprId, b: ExprId) -> ExprId {
        if let Some(y) = self.as_const(b)
            && y.fract() == 0.0
            && y.abs() <= 64.0
        {
            return self.powi(a, y as i32);
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x.powf(y));
        }
        self.insert(Node::Pow(a, b))
    }

    /// `f(a)`
    pub fn call(&mut self, f: Func, a: ExprId) -> ExprId {
        if let Some(x) = self.as_const(a) {
            return self.constant(f.apply(x));
        }
        self.insert(Node::Call(f, a))
    }

    /// `f(a, b)`
    pub fn call2(&mut self, f: Func2, a: ExprId, b: ExprId) -> ExprId {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(f.apply(x, y));
        }
        if a == b && f != Func2::Atan2 {
            return a;
        }
        self.insert(Node::Call2(f, a, b))
    }

    /// `Σ terms` (0 for none).
    pub fn sum(&mut self, terms: impl IntoIterator<Item = ExprId>) -> ExprId {
        let zero = self.constant(0.0);
        terms.into_iter().fold(zero, |acc, t| self.add(acc, t))
    }

    /// The inputs that `roots` depend on, in order of their index (each node visited once).
    pub fn vars_reached(&self, roots: &[ExprId]) -> Vec<VarId> {
        let mut seen = std::collections::HashSet::new();
        let mut stack: Vec<ExprId> = roots.to_vec();
        let mut vars = Vec::new();
        while let Some(e) = stack.pop() {
            if !seen.insert(e) {
                continue;
            }
            let node = self.node(e);
            if let Node::Var(v) = node {
                vars.push(v);
            }
            stack.extend(node.children());
        }
        vars.sort_by_key(|v| v.index());
        vars
    }

    /// Evaluates `e` with the inputs at `vars` (by [`VarId::index`]). For repeated evaluation of
    /// several outputs, build a [`Tape`] once.
    pub fn eval(&self, e: ExprId, vars: &[f64]) -> f64 {
        let tape = Tape::new(self, &[e]);
        let mut scratch = vec![0.0; tape.ops.len()];
        let mut out = [f64::NAN];
        tape.eval(vars, &mut scratch, &mut out);
        out[0]
    }

    /// Checks the invariants of the module docs; returns the first violation found.
    pub fn verify(&self) -> Result<(), String> {
        for (i, node) in self.nodes.iter().enumerate() {
            let id = ExprId(i as u32);
            if self.index.get(node) != Some(&id) {
                return Err(format!("node {i} {node:?} is not hash-consed to itself"));
            }
            if let Some(c) = node.children().find(|c| c.index() >= i) {
                return Err(format!(
                    "node {i} {node:?} refers to the later node {}",
                    c.index()
                ));
            }
            let konst = |c: ExprId| self.as_const(c).is_some();
            let folded = match *node {
                Node::Add(a, b) => {
                    konst(a) && konst(b) || self.is(a, 0.0) || self.is(b, 0.0) || a > b
                }
                Node::Mul(a, b) => {
                    konst(a) && konst(b)
                        || [0.0, 1.0, -1.0]
                            .iter()
                            .any(|&k| self.is(a, k) || self.is(b, k))
                        || a > b
                }
                Node::Neg(a) => konst(a) || matches!(self.node(a), Node::Neg(_)),
                Node::Powi(a, n) => konst(a) || n == 0 || n == 1,
                Node::Div(a, b) | Node::Pow(a, b) | Node::Call2(_, a, b) => konst(a) && konst(b),
                Node::Call(_, a) => konst(a),
                Node::Const(bits) => f64::from_bits(bits) == 0.0 && bits != 0,
                Node::Var(_) => false,
            };
            if folded {
                return Err(format!(
                    "node {i} {node:?} should have been simplified on insertion"
                ));
            }
        }
        if self.index.len() != self.nodes.len() {
            return Err("the index and the nodes disagree".into());
        }
        Ok(())
    }
}
