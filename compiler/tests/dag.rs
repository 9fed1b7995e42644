//! Property tests of the expression DAG: simplification on insertion and tape scheduling do not
//! change values, the invariants hold, and every symbolic derivative equals a central finite
//! difference.

use mbd_compiler::dag::{Dag, ExprId, Func, Func2, Tape, VarId};
use proptest::prelude::*;

/// A random expression, kept as a tree so that it can be evaluated naively, without the DAG.
#[derive(Clone, Debug)]
enum Tree {
    Var(usize),
    Const(f64),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    Div(Box<Tree>, Box<Tree>),
    Neg(Box<Tree>),
    Powi(Box<Tree>, i32),
    /// `(1 + a²)^b`: a real power of a positive base.
    Pow(Box<Tree>, Box<Tree>),
    /// Functions applied to arguments kept inside their domains: sin a, cos a, tan(sin a),
    /// exp(sin a), ln(1 + a²), sqrt(1 + a²), |a|.
    Call(u8, Box<Tree>),
    /// `atan2(a, 1 + b²)`: away from the branch cut, where the sign of a zero decides.
    Atan2(Box<Tree>, Box<Tree>),
    Min(Box<Tree>, Box<Tree>),
    Max(Box<Tree>, Box<Tree>),
}

fn tree() -> impl Strategy<Value = Tree> {
    let leaf = prop_oneof![
        (0..3usize).prop_map(Tree::Var),
        prop_oneof![Just(0.0), Just(1.0), Just(-1.0), Just(2.0), -3.0..3.0f64]
            .prop_map(Tree::Const),
    ];
    leaf.prop_recursive(5, 48, 2, |inner| {
        let b = |t: Tree| Box::new(t);
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Add(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Sub(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Mul(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Div(b(x), b(y))),
            inner.clone().prop_map(move |x| Tree::Neg(b(x))),
            (inner.clone(), -3..4i32).prop_map(move |(x, n)| Tree::Powi(b(x), n)),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Pow(b(x), b(y))),
            (0..7u8, inner.clone()).prop_map(move |(f, x)| Tree::Call(f, b(x))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Atan2(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Min(b(x), b(y))),
            (inner.clone(), inner).prop_map(move |(x, y)| Tree::Max(b(x), b(y))),
        ]
    })
}

/// The tree's value, computed directly.
fn naive(t: &Tree, x: &[f64]) -> f64 {
    match t {
        Tree::Var(i) => x[*i],
        Tree::Const(c) => *c,
        Tree::Add(a, b) => naive(a, x) + naive(b, x),
        Tree::Sub(a, b) => naive(a, x) - naive(b, x),
        Tree::Mul(a, b) => naive(a, x) * naive(b, x),
        Tree::Div(a, b) => naive(a, x) / naive(b, x),
        Tree::Neg(a) => -naive(a, x),
        Tree::Powi(a, n) => naive(a, x).powi(*n),
        Tree::Pow(a, b) => (1.0 + naive(a, x).powi(2)).powf(naive(b, x)),
        Tree::Call(f, a) => {
            let v = naive(a, x);
            match f {
                0 => v.sin(),
                1 => v.cos(),
                2 => v.sin().tan(),
                3 => v.sin().exp(),
                4 => (1.0 + v * v).ln(),
                5 => (1.0 + v * v).sqrt(),
                _ => v.abs(),
            }
        }
        Tree::Atan2(a, b) => naive(a, x).atan2(1.0 + naive(b, x).powi(2)),
        Tree::Min(a, b) => naive(a, x).min(naive(b, x)),
        Tree::Max(a, b) => naive(a, x).max(naive(b, x)),
    }
}

/// The same expression built in the DAG.
fn build(dag: &mut Dag, t: &Tree, vars: &[ExprId]) -> ExprId {
    match t {
        Tree::Var(i) => vars[*i],
        Tree::Const(c) => dag.constant(*c),
        Tree::Add(a, b) => {
            let (a, b) = (build(dag, a, vars), build(dag, b, vars));
            dag.add(a, b)
        }
        Tree::Sub(a, b) => {
            let (a, b) = (build(dag, a, vars), build(dag, b, vars));
            dag.sub(a, b)
        }
        Tree::Mul(a, b) => {
            let (a, b) = (build(dag, a, vars), build(dag, b, vars));
            dag.mul(a, b)
        }
        Tree::Div(a, b) => {
            let (a, b) = (build(dag, a, vars), build(dag, b, vars));
            dag.div(a, b)
        }
        Tree::Neg(a) => {
            let a = build(dag, a, vars);
            dag.neg(a)
        }
        Tree::Powi(a, n) => {
            let a = build(dag, a, vars);
            dag.powi(a, *n)
        }
        Tree::Pow(a, b) => {
            let (a, b) = (build(dag, a, vars), build(dag, b, vars));
            let one = dag.constant(1.0);
            let sq = dag.powi(a, 2);
            let base = dag.add(one, sq);
            dag.pow(base, b)
        }
        Tree::Call(f, a) => {
            let a = build(dag, a, vars);
            let one = dag.constant(1.0);
            match f {
                0 => dag.call(Func::Sin, a),
                1 => dag.call(Func::Cos, a),
                2 => {
                    let s = dag.call(Func::Sin, a);
                    dag.call(Func::Tan, s)
                }
                3 => {
                    let s = dag.call(Func::Sin, a);
                    dag.call(Func::Exp, s)
                }
                4 | 5 => {
                    let sq = dag.powi(a, 2);
                    let arg = dag.add(one, sq);
                    dag.call(if *f == 4 { Func::Ln } else { Func::Sqrt }, arg)
                }
                _ => dag.call(Func::Abs, a),
            }
        }
        Tree::Atan2(a, b) | Tree::Min(a, b) | Tree::Max(a, b) => {
            let f = match t {
                Tree::Atan2(..) => Func2::Atan2,
                Tree::Min(..) => Func2::Min,
                _ => Func2::Max,
            };
            let (a, mut b) = (build(dag, a, vars), build(dag, b, vars));
            if f == Func2::Atan2 {
                let one = dag.constant(1.0);
                let sq = dag.powi(b, 2);
                b = dag.add(one, sq);
            }
            dag.call2(f, a, b)
        }
    }
}

/// Whether every subexpression is finite at `x` (derivatives through infinities are NaN).
fn finite_everywhere(t: &Tree, x: &[f64]) -> bool {
    let here = naive(t, x).is_finite();
    here && match t {
        Tree::Var(_) | Tree::Const(_) => true,
        Tree::Neg(a) | Tree::Powi(a, _) | Tree::Call(_, a) => finite_everywhere(a, x),
        Tree::Add(a, b)
        | Tree::Sub(a, b)
        | Tree::Mul(a, b)
        | Tree::Div(a, b)
        | Tree::Pow(a, b)
        | Tree::Atan2(a, b)
        | Tree::Min(a, b)
        | Tree::Max(a, b) => finite_everywhere(a, x) && finite_everywhere(b, x),
    }
}

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= abs + rel * a.abs().max(b.abs())
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    [-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, max_global_rejects: 1 << 20, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn simplification_and_tapes_keep_values_and_invariants(t in tree(), x in point()) {
        let mut dag = Dag::new();
        let vars: Vec<ExprId> = (0..3).map(|i| dag.var(format!("x{i}")).1).collect();
        let e = build(&mut dag, &t, &vars);
        prop_assert!(dag.verify().is_ok(), "{:?}", dag.verify());
        let want = naive(&t, &x);
        prop_assume!(finite_everywhere(&t, &x) && want.abs() < 1e8);
        let got = dag.eval(e, &x);
        prop_assert!(close(got, want, 1e-9, 1e-12), "dag {got} vs naive {want} for {t:?}");
        // Scheduled with other outputs that share its inputs, it computes the same.
        let tape = Tape::new(&dag, &[vars[2], e, vars[0]]);
        let mut scratch = vec![0.0; tape.ops.len()];
        let mut out = [0.0; 3];
        tape.eval(&x, &mut scratch, &mut out);
        prop_assert_eq!(out[1].to_bits(), got.to_bits(), "a shared tape computes what a single one does");
        prop_assert_eq!((out[0], out[2]), (x[2], x[0]));
    }

    #[test]
    fn derivatives_equal_central_differences(t in tree(), x in point(), which in 0..3usize) {
        let mut dag = Dag::new();
        let vars: Vec<(VarId, ExprId)> = (0..3).map(|i| dag.var(format!("x{i}"))).collect();
        let exprs: Vec<ExprId> = vars.iter().map(|v| v.1).collect();
        let e = build(&mut dag, &t, &exprs);
        let d = dag.diff(e, vars[which].0);
        prop_assert!(dag.verify().is_ok(), "{:?}", dag.verify());
        // Central differences at two steps; where they disagree by more than a tenth of what
        // the assertion allows, the function is not smooth enough there (a kink of
        // abs/min/max, a pole nearby), or the difference loses too many digits to round-off
        // (sin(3.3e5 − f(x)): an argument's rounding of 4e-11 against a change of 1e-6 is
        // 4e-5 of the difference), for a difference to be a reference.
        let central = |h: f64| -> Option<f64> {
            let (mut lo, mut hi) = (x, x);
            lo[which] -= h;
            hi[which] += h;
            let ok = finite_everywhere(&t, &lo) && finite_everywhere(&t, &hi);
            ok.then(|| (naive(&t, &hi) - naive(&t, &lo)) / (2.0 * h))
        };
        prop_assume!(finite_everywhere(&t, &x) && naive(&t, &x).abs() < 1e6);
        let (Some(coarse), Some(fd)) = (central(1e-4), central(1e-6)) else { return Ok(()) };
        prop_assume!(fd.abs() < 1e6 && close(coarse, fd, 1e-6, 1e-7));
        let sym = dag.eval(d, &x);
        prop_assert!(close(sym, fd, 1e-5, 1e-6), "d/dx{which}: symbolic {sym} vs difference {fd} for {t:?}");
    }
}

#[test]
fn atan2_derivative_in_every_quadrant() {
    // d atan2(y, x)/dy = x / (x² + y²), d/dx = −y / (x² + y²), at one point per quadrant.
    let mut dag = Dag::new();
    let (vy, y) = dag.var("y");
    let (vx, x) = dag.var("x");
    let e = dag.call2(Func2::Atan2, y, x);
    let (dy, dx) = (dag.diff(e, vy), dag.diff(e, vx));
    for (py, px) in [(0.5, 2.0), (0.5, -2.0), (-0.5, -2.0), (-0.5, 2.0)] {
        let r2 = px * px + py * py;
        assert!(close(dag.eval(dy, &[py, px]), px / r2, 1e-14, 0.0));
        assert!(close(dag.eval(dx, &[py, px]), -py / r2, 1e-14, 0.0));
    }
}

#[test]
fn shared_subexpressions_are_one_node_and_one_instruction() {
    let mut dag = Dag::new();
    let (_, x) = dag.var("x");
    let (_, y) = dag.var("y");
    let s1 = dag.add(x, y);
    let s2 = dag.add(y, x); // commutative operands are ordered: the same node
    assert_eq!(s1, s2);
    let a = dag.call(Func::Sin, s1);
    let b = dag.mul(a, a);
    let c = dag.add(a, b);
    // x, y, x+y, sin(x+y), sin²: one instruction each, though `a` is used three times.
    let tape = Tape::new(&dag, &[b, c]);
    assert_eq!(tape.ops.len(), 6);
    // Simplifications: x·1 = x, x + 0 = x, −−x = x, x − x = 0, x + (−x) = 0, x^1 = x.
    let one = dag.constant(1.0);
    let zero = dag.constant(0.0);
    assert_eq!(dag.mul(x, one), x);
    assert_eq!(dag.add(x, zero), x);
    let nx = dag.neg(x);
    assert_eq!(dag.neg(nx), x);
    assert_eq!(dag.sub(x, x), zero);
    assert_eq!(dag.add(x, nx), zero);
    assert_eq!(dag.powi(x, 1), x);
    assert_eq!(dag.mul(x, zero), zero);
    let two = dag.constant(2.0);
    let three = dag.constant(3.0);
    let six = dag.mul(two, three);
    assert_eq!(dag.as_const(six), Some(6.0));
    assert!(dag.verify().is_ok());
}
