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
