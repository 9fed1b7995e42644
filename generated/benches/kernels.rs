//! Residual and Jacobian evaluation per call on the 20-link chain: compiled kernels, the tape
//! interpreter, and finite-difference Jacobians of the compiled residual (column-grouped over
//! the model's pattern, and one column at a time), measured side by side in one run; and on
//! the maglev pump: compiled and interpreted residual and Jacobian, and the sparse LU
//! factorisation of its iteration matrix (what a Jacobian update costs the integrator).

use criterion::{Criterion, criterion_group, criterion_main};
use mbd_runtime::{FiniteDifference, Model};

fn interpreted(name: &str) -> mbd_compiler::interp::Interpreter {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.mbd")),
    )
    .unwrap_or_default();
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new(name, text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let dae = mbd_compiler::lower::lower(&model).unwrap_or_else(|e| panic!("{e}"));
    mbd_compiler::interp::interpret(&dae).unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let compiled = mbd_models::chain20::model(&Default::default()).expect("pattern");
    let interp = interpreted("chain20");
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

fn pump(c: &mut Criterion) {
    use mbd_runtime::LinearSolver;
    let compiled = mbd_models::maglev_pump::model(&Default::default()).expect("pattern");
    let interp = interpreted("maglev_pump");
    let n = compiled.n_unknowns();
    let (y, yp) = compiled.initial(0.0).expect("initial values");
    let mut r = vec![0.0; n];
    let mut values = vec![0.0; compiled.pattern().nnz()];
    compiled.jacobian(0.1, &y, &yp, 3e4, &mut values);
    let mut lu = mbd_runtime::SparseLu::new(compiled.pattern()).expect("symbolic analysis");
    let mut g = c.benchmark_group("maglev_pump");
    g.bench_function("residual/compiled", |b| {
        b.iter(|| compiled.residual(0.1, std::hint::black_box(&y), &yp, &mut r))
    });
    g.bench_function("residual/interpreted", |b| {
        b.iter(|| interp.residual(0.1, std::hint::black_box(&y), &yp, &mut r))
    });
    g.bench_function("jacobian/compiled", |b| {
        b.iter(|| compiled.jacobian(0.1, std::hint::black_box(&y), &yp, 3e4, &mut values))
    });
    g.bench_function("jacobian/interpreted", |b| {
        b.iter(|| interp.jacobian(0.1, std::hint::black_box(&y), &yp, 3e4, &mut values))
    });
    compiled.jacobian(0.1, &y, &yp, 3e4, &mut values);
    g.bench_function("factorisation/sparse-lu", |b| {
        b.iter(|| lu.factor(std::hint::black_box(&values)).expect("regular"))
    });
    // Factorised here too, so that the solve runs when the bench is picked alone; the
    // right-hand side is reset each time (solving in place repeatedly would overflow it).
    lu.factor(&values).expect("regular");
    let mut rhs = vec![1.0; n];
    g.bench_function("solve/sparse-lu", |b| {
        b.iter(|| {
            rhs.fill(1.0);
            lu.solve(std::hint::black_box(&mut rhs)).expect("solved")
        })
    });
    g.finish();
}

criterion_group!(benches, bench, pump);
criterion_main!(benches);
