//! Residual and Jacobian evaluation per call on the 20-link chain: compiled kernels, the tape
//! interpreter, and finite-difference Jacobians of the compiled residual (column-grouped over
//! the model's pattern, and one column at a time), measured side by side in one run; and on
//! the maglev pump: compiled and interpreted residual and Jacobian, and the sparse LU
//! factorisations and solves of Radau's two iteration matrices, whole and condensed by the
//! kinematic rows (what a step size change and a Newton iteration cost the integrator).

use criterion::{Criterion, criterion_group, criterion_main};
use mbd_runtime::{FiniteDifference, Model};

/// A model interpreted from its tapes.
type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

fn interpreted(name: &str) -> Interpreter {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.mbd")),
    )
    .unwrap_or_default();
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new(name, text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&model).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

/// The compiled 20-link chain with its default params.
fn chain20() -> mbd_runtime::Assembled<mbd_models::chain20::CompiledKernels> {
    use mbd_models::chain20::{CompiledKernels, LAYOUT};
    mbd_runtime::Assembled::new(LAYOUT.clone(), CompiledKernels).expect("a valid layout")
}

/// The compiled pump with its default params.
fn compiled_pump() -> mbd_runtime::Assembled<mbd_models::maglev_pump::CompiledKernels> {
    use mbd_models::maglev_pump::{CompiledKernels, LAYOUT};
    mbd_runtime::Assembled::new(LAYOUT.clone(), CompiledKernels).expect("a valid layout")
}

fn bench(c: &mut Criterion) {
    let compiled = chain20();
    let interp = interpreted("chain20");
    let n = compiled.n_unknowns();
    let (y, yp) = compiled.initial(0.0).expect("initial values");
    let mut r = vec![0.0; n];
    let mut values = vec![0.0; compiled.pattern().nnz()];
    let fd = FiniteDifference::new(chain20());
    let mut fd_values = vec![0.0; fd.pattern().nnz()];
    let fd_dense = FiniteDifference::dense(chain20());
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
    let compiled = compiled_pump();
    let interp = interpreted("maglev_pump");
    let n = compiled.n_unknowns();
    let (y, yp) = compiled.initial(0.0).expect("initial values");
    let mut r = vec![0.0; n];
    let mut values = vec![0.0; compiled.pattern().nnz()];
    compiled.jacobian(0.1, &y, &yp, 3e4, &mut values);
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
    g.finish();
    iteration_matrices(c);
}

/// The pump's iteration matrices at a generic state (0.02 s into the fixed deck's run, where
/// the velocities and multipliers are no longer zero), whole and condensed by the kinematic
/// rows (`SparseLu::condensed`), in faer's two variants: Radau's real `E₁` and complex `E₂`,
/// factorisation and solve.
fn iteration_matrices(c: &mut Criterion) {
    use mbd_runtime::SparseLuKind::{Simplicial, Supernodal};
    use mbd_runtime::{ComplexSparseLu, Integrator, LinearSolver, Method, Options, SparseLu};
    let model = compiled_pump();
    let n = model.n_unknowns();
    let options = Options {
        method: Method::radau5(),
        ..Options::default()
    };
    let mut run = Integrator::new(model, 0.0, options).expect("initial values");
    run.advance_to(0.02).expect("0.02 s of the fixed deck");
    let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
    run.interpolate(0.02, &mut y, &mut yp)
        .expect("in the last step");
    let model = run.into_model();
    let pattern = model.pattern();
    let pairs = model.kinematic_pairs();
    // Radau's E₁ = J_y + (γ/h) J_y' and E₂'s real and imaginary parts at h = 1 ms.
    let h = 1e-3;
    let (gamma, alpha, beta) = (3.637834252744496, 2.681082873627752, 3.050430199247411);
    let jacobian = |c: f64| {
        let mut v = vec![0.0; pattern.nnz()];
        model.jacobian(0.02, &y, &yp, c, &mut v);
        v
    };
    let (jy, e1) = (jacobian(0.0), jacobian(gamma / h));
    let e2_re = jacobian(alpha / h);
    let e2_im: Vec<f64> = e1
        .iter()
        .zip(&jy)
        .map(|(e, j)| (e - j) / (gamma / h) * (beta / h))
        .collect();
    let mut g = c.benchmark_group("maglev_pump/iteration_matrix");
    for (kind, kind_name) in [(Simplicial, "simplicial"), (Supernodal, "supernodal")] {
        for (pairs, how) in [(&[][..], "whole"), (&pairs[..], "condensed")] {
            let mut real = SparseLu::condensed(pattern, pairs, kind).expect("symbolic analysis");
            let mut complex = ComplexSparseLu::condensed(pattern, pairs, kind).expect("symbolic");
            g.bench_function(format!("factor real/{kind_name}/{how}"), |b| {
                b.iter(|| real.factor(std::hint::black_box(&e1)).expect("regular"))
            });
            g.bench_function(format!("factor complex/{kind_name}/{how}"), |b| {
                b.iter(|| {
                    complex
                        .factor(std::hint::black_box(&e2_re), &e2_im)
                        .expect("regular")
                })
            });
            // Factorised here too, so that a solve runs when picked alone; the right-hand
            // side is reset each time (solving in place repeatedly would overflow it).
            real.factor(&e1).expect("regular");
            complex.factor(&e2_re, &e2_im).expect("regular");
            let (mut x, mut z) = (vec![1.0; n], vec![1.0; n]);
            g.bench_function(format!("solve real/{kind_name}/{how}"), |b| {
                b.iter(|| {
                    x.fill(1.0);
                    real.solve(std::hint::black_box(&mut x)).expect("solved")
                })
            });
            g.bench_function(format!("solve complex/{kind_name}/{how}"), |b| {
                b.iter(|| {
                    x.fill(1.0);
                    z.fill(1.0);
                    complex
                        .solve(std::hint::black_box(&mut x), &mut z)
                        .expect("solved")
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, pump);
criterion_main!(benches);
