//! Time per BDF step on the mass–spring chain, dense vs sparse LU, N = 10 … 2560 masses
//! (2N unknowns). One criterion iteration is one accepted step of a running integration
//! (its share of Jacobian evaluations and refactorisations included).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Duration;

use common::chain::Chain;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use mbd_runtime::{Integrator, Options, SolverChoice};

/// Largest chain the dense solver is run on (2·640 = 1280 unknowns: ~0.3 s per
/// factorisation; 5120 unknowns would take a 200 MB matrix and ~20 s per factorisation).
const DENSE_MAX: usize = 640;

fn integrator(n_mass: usize, solver: SolverChoice) -> Integrator<Chain> {
    let options = Options {
        solver,
        max_steps: usize::MAX,
        ..Options::with_tolerances(1e-6, 1e-9)
    };
    let mut integrator = Integrator::new(Chain::new(n_mass), 0.0, options).unwrap();
    // Past the start-up phase (order and step ramp-up). The chain starts at rest, so the
    // first step size comes from the first output time (IDA's rule): give it 1 s.
    integrator.step(1.0).unwrap();
    while integrator.t() < 0.05 {
        integrator.step(1e9).unwrap();
    }
    integrator
}

fn chain_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("chain_step");
    for n_mass in [10usize, 20, 40, 160, 640, 2560] {
        for (name, solver) in [
            ("dense", SolverChoice::Dense),
            ("sparse", SolverChoice::Sparse),
        ] {
            if solver == SolverChoice::Dense && n_mass > DENSE_MAX {
                continue;
            }
            let mut it = integrator(n_mass, solver);
            group.bench_with_input(BenchmarkId::new(name, n_mass), &n_mass, |b, _| {
                b.iter(|| black_box(it.step(1e9).unwrap()))
            });
            let s = it.stats();
            eprintln!(
                "chain N={n_mass} {name}: {} steps, {} Jacobians, {} Newton iterations",
                s.steps, s.jacobian_evaluations, s.newton_iterations
            );
        }
    }
    group.finish();
}

/// The block-coupled chain (6 coordinates per node, full 6×6 coupling blocks, like beam
/// elements): dense, simplicial and supernodal sparse LU.
fn block_chain_step(c: &mut Criterion) {
    use common::blockchain::BlockChain;
    use mbd_runtime::{Model, SparseLu, SparseLuKind};
    let mut group = c.benchmark_group("block_chain_step");
    for n_node in [25usize, 100, 400] {
        for name in ["dense", "simplicial", "supernodal"] {
            if name == "dense" && n_node > 100 {
                continue;
            }
            let options = Options {
                solver: SolverChoice::Dense,
                max_steps: usize::MAX,
                ..Options::with_tolerances(1e-6, 1e-9)
            };
            let mut it = Integrator::new(BlockChain::new(n_node), 0.0, options).unwrap();
            let kind = match name {
                "simplicial" => Some(SparseLuKind::Simplicial),
                "supernodal" => Some(SparseLuKind::Supernodal),
                _ => None,
            };
            if let Some(kind) = kind {
                let lu = SparseLu::with_kind(it.model().pattern(), kind).unwrap();
                it = it.with_linear_solver(Box::new(lu));
            }
            it.step(1.0).unwrap();
            while it.t() < 0.05 {
                it.step(1e9).unwrap();
            }
            group.bench_with_input(BenchmarkId::new(name, n_node), &n_node, |b, _| {
                b.iter(|| black_box(it.step(1e9).unwrap()))
            });
            let s = it.stats();
            eprintln!(
                "block chain nodes={n_node} {name}: {} steps, {} Jacobians",
                s.steps, s.jacobian_evaluations
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    targets = chain_step, block_chain_step
}
criterion_main!(benches);
