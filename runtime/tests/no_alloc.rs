//! The step loop does not allocate once the integrator is built: a counting global
//! allocator (`common/counting.rs`) watches `step`, `interpolate` and `run` (with a CSV sink
//! over a pre-allocated buffer), for the dense and the sparse solvers.

#![allow(
    unsafe_code,
    reason = "a GlobalAlloc implementation is unsafe by definition"
)]

mod common;
// Not in `common`: it installs the global allocator of the binary that includes it.
#[path = "common/counting.rs"]
mod counting;

use counting::count;

use mbd_runtime::{
    CsvSink, Integrator, Method, Model, NullSink, Options, SolverChoice, SparseLuKind,
};

/// Runs [`check_method`] with each method on a fresh model from `make`.
fn check<M: Model>(
    name: &str,
    make: impl Fn() -> M,
    solver: SolverChoice,
    t_end: f64,
    refactors: bool,
    kind: Option<SparseLuKind>,
) {
    for method in [Method::bdf(), Method::radau5()] {
        let options = Options {
            solver,
            method,
            ..Options::with_tolerances(1e-6, 1e-8)
        };
        check_method(name, make(), options, t_end, refactors, kind);
    }
}

fn check_method<M: Model>(
    name: &str,
    model: M,
    options: Options,
    t_end: f64,
    refactors: bool,
    kind: Option<SparseLuKind>,
) {
    let (solver, method) = (options.solver, options.method);
    let name = format!("{name} ({method:?}, {solver:?})");
    let new = |model: M| {
        let integrator = Integrator::new(model, 0.0, options.clone()).unwrap();
        match kind {
            Some(kind) => integrator.with_sparse_lu(kind).unwrap(),
            None => integrator,
        }
    };
    let mut integrator = new(model);
    let n = integrator.model().n_unknowns();
    let mut y = vec![0.0; n];
    let mut yp = vec![0.0; n];
    // A few steps first: the sparse LU sizes its factor storage on the first
    // factorisations (faer grows its vectors to the fill of the pivot sequence it meets).
    for _ in 0..20 {
        integrator.step(t_end).unwrap();
    }
    let before = integrator.stats();
    let (steps, allocations) = count(|| {
        let mut steps = 0;
        while integrator.t() < t_end {
            integrator.step(t_end).unwrap();
            let t = integrator.t() - 0.5 * integrator.h_used();
            integrator.interpolate(t, &mut y, &mut yp).unwrap();
            steps += 1;
        }
        steps
    });
    // Radau takes fewer, longer steps than BDF: 31 on the block chain.
    let enough = if method.is_radau() { 25 } else { 50 };
    assert!(steps > enough, "{name}: only {steps} steps");
    // The window covers Jacobian updates and refactorisations, not only reuse (the linear
    // chain keeps its step nearly constant and rarely refactorises).
    let after = integrator.stats();
    assert!(
        !refactors || after.factorizations > before.factorizations,
        "{name}: no refactorisation in the counted window"
    );
    assert_eq!(
        allocations, 0,
        "{name}: {allocations} allocations in {steps} steps"
    );

    // The whole run loop, with a CSV sink writing into a buffer reserved in advance.
    let mut integrator = new(integrator.into_model());
    let times: Vec<f64> = common::linspace(0.0, t_end, 100);
    integrator.run(&times[..2], &mut NullSink, None).unwrap();
    let mut sink = CsvSink::new(Vec::with_capacity(16 << 20)).with_unknowns(true);
    let mut progress_calls = 0usize;
    let mut progress = |_: mbd_runtime::Progress| progress_calls += 1;
    let (result, allocations) =
        count(|| integrator.run(&times[2..], &mut sink, Some(&mut progress)));
    result.unwrap();
    assert!(progress_calls > 0);
    // The header line is written by `run` too; its names are already owned by the
    // integrator, so nothing is allocated there either.
    assert_eq!(allocations, 0, "{name} run: {allocations} allocations");
}

#[test]
fn the_step_loop_does_not_allocate() {
    // The counter works: a vector allocates once.
    let (v, allocations) = count(|| vec![1u8; 10]);
    assert_eq!((v.len(), allocations), (10, 1));
    let chain = common::chain::Chain::new;
    check(
        "pendulum",
        common::pendulum,
        SolverChoice::Dense,
        3.0,
        true,
        None,
    );
    check(
        "pendulum",
        common::pendulum,
        SolverChoice::Sparse,
        3.0,
        true,
        None,
    );
    check(
        "robertson",
        common::robertson,
        SolverChoice::Dense,
        1e4,
        true,
        None,
    );
    check(
        "robertson",
        common::robertson,
        SolverChoice::Sparse,
        1e4,
        true,
        None,
    );
    check(
        "chain",
        || chain(50),
        SolverChoice::Sparse,
        1.0,
        false,
        None,
    );
    check("chain", || chain(10), SolverChoice::Dense, 1.0, false, None);
    // Dense 6×6 coupling blocks, the LU condensed by the kinematic rows (the default for a
    // model that names them). (faer's supernodal variant, SparseLuKind::Supernodal,
    // allocates inside each numeric factorisation and is not checked here.)
    // And the refactoring LU (the pump's) on the same condensed matrices: it keeps its pivot
    // order and refactorises into the patterns it sized at its first pivoting.
    for kind in [SparseLuKind::Simplicial, SparseLuKind::Refactoring] {
        check(
            "block chain",
            || common::blockchain::BlockChain::new(100),
            SolverChoice::Sparse,
            0.5,
            false,
            Some(kind),
        );
    }
}
