//! Residual and Jacobian evaluation per call on the 20-link chain: compiled kernels, the tape
//! interpreter, and finite-difference Jacobians of the compiled residual (column-grouped over
//! the model's pattern, and one column at a time), measured side by side in one run.

use criterion::{Criterion, criterion_group, criterion_main};
use mbd_runtime::{FiniteDifference, Model};

fn interpreted() -> mbd_compiler::interp::Interpreter {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/chain20.mbd"),
    )
    .unwrap_or_default();
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new("chain20", text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let dae = mbd_compiler::lower::lower(&model).unwrap_or_else(|e| panic!("{e}"));
    mbd_compiler::interp::interpret(&dae).unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let compiled = mbd_models::chain20::model(&Default::default()).expect("pattern");
    let interp = interpreted();
    let n = compiled.n_unknowns();
    let (y, yp) = compiled.initial(0.0).expect("initial values");
    let mut r = vec![0.0; n];
    let mut values = vec![0.0; compiled.pattern().nnz()];
    let fd =
        FiniteDifference::new(mbd_models::chain20::model(&Default::default()).expect("pattern"));
    let mut fd_values = vec![0.0; fd.pattern().nnz()];
    let fd_dense =
        FiniteDifference::dense(mbd_models::chain20::model(&Default::default()).expect("pattern"));
    let mut dense_values = vec![0.0; fd_dense.pattern().nnz()];
    let mut g = c.benchmark_group("chain20");
    g.bench_function("residual/compiled", |b| {
        b.iter(|| compiled.residual(0.1, std::hint::black_box(&y), &yp, &mut r))
    });
    g.bench_function("residual/interpreted", |b| {
        b.iter(|| interp.residual(0.1, std::hint::black_box(&y), &yp, &mut r))
    });
    g.bench_function("jacobian/compiled", |b| {
        b.iter(|| compiled.jacobian(0.1, std::hint::black_box(&y), &yp, 30.0, &mut values))
    });
    g.bench_function("jacobian/interpreted", |b| {
        b.iter(|| interp.jacobian(0.1, std::hint::black_box(&y), &yp, 30.0, &mut values))
    });
    g.bench_function("jacobian/finite-difference-grouped", |b| {
        b.iter(|| fd.jacobian(0.1, std::hint::black_box(&y), &yp, 30.0, &mut fd_values))
    });
    g.bench_function("jacobian/finite-difference-dense", |b| {
        b.iter(|| fd_dense.jacobian(0.1, std::hint::black_box(&y), &yp, 30.0, &mut dense_values))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
