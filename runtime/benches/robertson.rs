//! Robertson's problem to t = 4e10: wall time of a whole run, with the step and Jacobian
//! counts printed beside it, at rtol 1e-6 and at IDA's `idaRoberts_dns` settings.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use mbd_runtime::{Integrator, NullSink, Options, Statistics, Tolerance};

/// Output times 0.4·10^k, k = 0 … 11, as in IDA's example.
fn times() -> Vec<f64> {
    (0..12).map(|k| 0.4 * 10f64.powi(k)).collect()
}

fn run(rtol: f64, atol: &[f64]) -> Statistics {
    let options = Options {
        rtol,
        atol: Tolerance::Vector(atol.to_vec()),
        ..Options::default()
    };
    let mut integrator = Integrator::new(common::robertson(), 0.0, options).unwrap();
    integrator.run(&times(), &mut NullSink, None).unwrap();
    integrator.stats()
}

fn robertson(c: &mut Criterion) {
    // rtol 1e-6 with IDA's absolute tolerances scaled by the same factor 1e-2.
    let tight = (1e-6, [1e-10, 1e-8, 1e-8]);
    // idaRoberts_dns: rtol 1e-4, atol (1e-8, 1e-6, 1e-6).
    let ida = (1e-4, [1e-8, 1e-6, 1e-6]);
    for (label, (rtol, atol)) in [("rtol1e-6", tight), ("ida_example", ida)] {
        let s = run(rtol, &atol);
        eprintln!("robertson {label}: {s:?}");
        c.bench_function(&format!("robertson_{label}"), |b| {
            b.iter(|| black_box(run(rtol, &atol)))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    targets = robertson
}
criterion_main!(benches);
