//! A chain of masses and springs solved with the dense and the sparse LU: same solution,
//! same work; the work counters are pinned with snapshots.

mod common;

use common::chain::Chain;
use mbd_runtime::{Integrator, Options, Solution, SolverChoice, Statistics};

fn solve(n_mass: usize, solver: SolverChoice) -> (Solution, Statistics, &'static str) {
    let options = Options {
        solver,
        ..Options::with_tolerances(1e-6, 1e-9)
    };
    let mut integrator = Integrator::new(Chain::new(n_mass), 0.0, options).unwrap();
    let mut sol = Solution::new();
    integrator
        .run(&common::linspace(0.0, 1.0, 20), &mut sol, None)
        .unwrap();
    (sol, integrator.stats(), integrator.solver_name())
}

#[test]
fn dense_and_sparse_give_the_same_result() {
    let (dense, dense_stats, dense_name) = solve(20, SolverChoice::Dense);
    let (sparse, sparse_stats, sparse_name) = solve(20, SolverChoice::Sparse);
    assert_eq!((dense_name, sparse_name), ("dense", "sparse"));
    let scale = dense.y.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 1e-6, "the chain must move: {scale:e}");
    let diff = dense
        .y
        .iter()
        .flatten()
        .zip(sparse.y.iter().flatten())
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    // Both solve the same linear systems to round-off; the step sequences coincide, so the
    // solutions differ by round-off only (far below the tolerance 1e-6·scale).
    assert!(
        diff <= 1e-9 * scale,
        "dense and sparse differ by {diff:e} (scale {scale:e})"
    );
    assert_eq!(dense_stats, sparse_stats);
    insta::assert_debug_snapshot!("chain20_stats", dense_stats);
}

#[test]
fn auto_picks_sparse_for_large_chains_and_dense_for_small() {
    let small = Integrator::new(Chain::new(4), 0.0, Options::default()).unwrap();
    assert_eq!(small.solver_name(), "dense");
    let large = Integrator::new(Chain::new(100), 0.0, Options::default()).unwrap();
    assert_eq!(large.solver_name(), "sparse");
}

#[test]
fn large_sparse_chain_statistics() {
    let (_, stats, name) = solve(200, SolverChoice::Auto);
    assert_eq!(name, "sparse");
    insta::assert_debug_snapshot!("chain200_sparse_stats", stats);
}

/// The three sparse LU variants and the dense LU agree on a model with dense coupling
/// blocks (a stand-in for 6-DOF beam elements).
#[test]
fn sparse_variants_agree_on_block_coupled_models() {
    use mbd_runtime::{Model, SparseLu, SparseLuKind};
    let times = common::linspace(0.0, 0.2, 4);
    let run = |kind: Option<SparseLuKind>| {
        let model = common::blockchain::BlockChain::new(30);
        let options = Options {
            solver: SolverChoice::Dense,
            ..Options::with_tolerances(1e-6, 1e-9)
        };
        let mut integrator = Integrator::new(model, 0.0, options).unwrap();
        if let Some(kind) = kind {
            let lu = SparseLu::with_kind(integrator.model().pattern(), kind).unwrap();
            integrator = integrator.with_linear_solver(Box::new(lu));
        }
        let mut sol = Solution::new();
        integrator.run(&times, &mut sol, None).unwrap();
        (sol, integrator.stats())
    };
    let (dense, dense_stats) = run(None);
    let scale = dense.y.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0);
    for kind in [
        SparseLuKind::Auto,
        SparseLuKind::Simplicial,
        SparseLuKind::Supernodal,
    ] {
        let (sparse, stats) = run(Some(kind));
        let diff = dense
            .y
            .iter()
            .flatten()
            .zip(sparse.y.iter().flatten())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff <= 1e-9 * scale, "{kind:?}: differs by {diff:e}");
        assert_eq!(stats.steps, dense_stats.steps, "{kind:?}");
    }
}

/// Eliminating the velocities by the kinematic rows before the LU
/// (`Options::condense_kinematics`) changes how the iteration matrices are factorised, not
/// their solutions: with both methods the runs agree to round-off, step by step.
#[test]
fn condensing_by_the_kinematic_rows_changes_only_the_factors() {
    use mbd_runtime::Method;
    let t_end = 0.2;
    for method in [Method::bdf(), Method::radau5()] {
        let start = |condense_kinematics: bool| {
            let options = Options {
                method,
                solver: SolverChoice::Sparse,
                condense_kinematics,
                ..Options::with_tolerances(1e-6, 1e-9)
            };
            let model = common::blockchain::BlockChain::new(30);
            Integrator::new(model, 0.0, options).unwrap()
        };
        let (mut whole, mut condensed) = (start(false), start(true));
        assert_eq!(
            (whole.solver_name(), condensed.solver_name()),
            ("sparse", "sparse, condensed")
        );
        // In lockstep while the two take the same steps. Round-off can flip a step-size
        // decision (measured: `run` through four outputs to t = 0.2 took 50 Radau steps whole
        // and 51 condensed; faer's supernodal LU against its simplicial one flips such
        // decisions too), after which they are two valid runs; before it they agree to
        // round-off. Stepped freely, both go all the way in lockstep (183 BDF and 50 Radau
        // steps).
        let (mut steps, mut scale) = (0, 0.0f64);
        while whole.t() < t_end
            && (whole.h_next() - condensed.h_next()).abs() <= 1e-9 * whole.h_next()
        {
            let (t_whole, t_condensed) =
                (whole.step(t_end).unwrap(), condensed.step(t_end).unwrap());
            assert!(
                (t_whole - t_condensed).abs() <= 1e-12 * t_whole,
                "{method:?}, step {steps}"
            );
            scale = whole.y().iter().fold(scale, |m, v| m.max(v.abs()));
            let diff = whole
                .y()
                .iter()
                .zip(condensed.y())
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                diff <= 1e-12 * scale.max(1e-6),
                "{method:?}, step {steps}: differs by {diff:e}"
            );
            steps += 1;
        }
        assert!(
            steps >= 20 && scale > 1e-6,
            "{method:?}: {steps} steps to t = {}, scale {scale:e}",
            whole.t()
        );
    }
}
