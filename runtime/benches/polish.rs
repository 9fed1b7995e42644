//! Cost of polishing the corrector (`BdfOptions::polish_algebraic`), side by side with it off:
//! the GGL pendulum to t = 5, Robertson to t = 4e10 and a nearly linear sparse chain to
//! t = 1, whole runs. First a table on stderr: counters, largest constraint residual at the
//! accepted steps, and the fastest of 15 interleaved timings of each case (off and on
//! alternate, so a change in the machine's load hits both alike); then criterion timings.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use mbd_runtime::{
    CscPattern, Integrator, Model, ModelError, NullSink, Options, ParamError, Statistics, Tolerance,
};

/// The mass–spring chain with the first position flagged algebraic, so that polishing acts
/// on a large, nearly linear, sparse model (only the flags differ from the chain).
struct FlaggedChain(common::chain::Chain, Vec<bool>);

impl FlaggedChain {
    fn new(n_mass: usize) -> Self {
        let mut flags = vec![true; 2 * n_mass];
        flags[0] = false;
        Self(common::chain::Chain::new(n_mass), flags)
    }
}

impl Model for FlaggedChain {
    fn n_unknowns(&self) -> usize {
        self.0.n_unknowns()
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        self.0.residual(t, y, yp, r)
    }
    fn pattern(&self) -> &CscPattern {
        self.0.pattern()
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        self.0.jacobian(t, y, yp, cj, values)
    }
    fn differential(&self) -> &[bool] {
        &self.1
    }
    fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        self.0.initial(t0)
    }
    fn n_outputs(&self) -> usize {
        self.0.n_outputs()
    }
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.0.outputs(t, y, yp, out)
    }
    fn unknown_names(&self) -> Vec<String> {
        self.0.unknown_names()
    }
    fn output_names(&self) -> Vec<String> {
        self.0.output_names()
    }
    fn param_names(&self) -> Vec<String> {
        self.0.param_names()
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        self.0.set_param(name, value)
    }
}

/// Whole run over `times` with the given options.
fn run<M: Model>(model: M, options: &Options, times: &[f64]) -> Statistics {
    let mut integrator = Integrator::new(model, 0.0, options.clone()).unwrap();
    integrator.run(times, &mut NullSink, None).unwrap();
    integrator.stats()
}

/// Largest `|c(y)|` over the accepted steps to `t_end`.
fn worst_at_steps<M: Model>(model: M, options: &Options, t_end: f64, c: fn(&[f64]) -> f64) -> f64 {
    let mut integrator = Integrator::new(model, 0.0, options.clone()).unwrap();
    let mut worst = 0.0f64;
    while integrator.t() < t_end {
        integrator.step(t_end).unwrap();
        worst = worst.max(c(integrator.y()).abs());
    }
    worst
}

/// Pendulum position constraint `(x² + y² − L²)/2` (L = 1).
fn phi(q: &[f64]) -> f64 {
    0.5 * (q[0] * q[0] + q[1] * q[1] - 1.0)
}

/// Pendulum velocity constraint `x u + y v`.
fn phi_dot(q: &[f64]) -> f64 {
    q[0] * q[2] + q[1] * q[3]
}

/// Robertson's algebraic equation `y1 + y2 + y3 − 1`.
fn mass_balance(y: &[f64]) -> f64 {
    y[0] + y[1] + y[2] - 1.0
}

/// One benchmark case: a label, a whole run, and what to print about it.
struct Case {
    label: String,
    run: Box<dyn Fn() -> Statistics>,
    constraints: String,
}

fn options(on: bool, rtol: f64, atol: Tolerance) -> Options {
    Options {
        rtol,
        atol,
        method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
            polish_algebraic: on,
            ..Default::default()
        }),
        ..Options::default()
    }
}

fn cases() -> Vec<Case> {
    let onoff = |on: bool| if on { "on" } else { "off" };
    let mut cases = Vec::new();
    let pendulum_times = common::linspace(0.0, 5.0, 50);
    for rtol in [1e-6, 1e-10] {
        for on in [false, true] {
            let o = options(on, rtol, Tolerance::Scalar(1e-2 * rtol));
            let constraints = format!(
                "|Φ| ≤ {:.1e}, |Φ_q w| ≤ {:.1e}",
                worst_at_steps(common::pendulum(), &o, 5.0, phi),
                worst_at_steps(common::pendulum(), &o, 5.0, phi_dot)
            );
            let times = pendulum_times.clone();
            cases.push(Case {
                label: format!("pendulum_rtol{rtol:.0e}_polish_{}", onoff(on)),
                run: Box::new(move || run(common::pendulum(), &o, &times)),
                constraints,
            });
        }
    }
    // Robertson at rtol 1e-6, atol (1e-10, 1e-8, 1e-8): in IDA's form (all unknowns in the
    // error test, so polishing does not act) and with y3 flagged algebraic (index 1).
    let robertson_times: Vec<f64> = (0..12).map(|k| 0.4 * 10f64.powi(k)).collect();
    for (form, algebraic) in [("ida_form", false), ("y3_algebraic", true)] {
        for on in [false, true] {
            let o = options(on, 1e-6, Tolerance::Vector(vec![1e-10, 1e-8, 1e-8]));
            let model = move || {
                let m = common::robertson();
                if algebraic { m.algebraic(&[2]) } else { m }
            };
            let constraints = format!(
                "|y1 + y2 + y3 − 1| ≤ {:.1e}",
                worst_at_steps(model(), &o, 4e10, mass_balance)
            );
            let times = robertson_times.clone();
            cases.push(Case {
                label: format!("robertson_{form}_polish_{}", onoff(on)),
                run: Box::new(move || run(model(), &o, &times)),
                constraints,
            });
        }
    }
    // Chains of 160, 640 and 2560 masses (sparse LU) at rtol 1e-6.
    let chain_times = common::linspace(0.0, 1.0, 10);
    for n in [160, 640, 2560] {
        for on in [false, true] {
            let o = options(on, 1e-6, Tolerance::Scalar(1e-8));
            let times = chain_times.clone();
            cases.push(Case {
                label: format!("chain{n}_polish_{}", onoff(on)),
                run: Box::new(move || run(FlaggedChain::new(n), &o, &times)),
                constraints: String::new(),
            });
        }
    }
    cases
}

fn polish(c: &mut Criterion) {
    let cases = cases();
    let mut fastest = vec![f64::INFINITY; cases.len()];
    for _ in 0..15 {
        for (case, best) in cases.iter().zip(&mut fastest) {
            let t = Instant::now();
            black_box((case.run)());
            *best = best.min(t.elapsed().as_secs_f64());
        }
    }
    for (case, best) in cases.iter().zip(&fastest) {
        let s = (case.run)();
        eprintln!(
            "{}: fastest {:.1} µs, {}, steps {}, residuals {}, Jacobians {}, factorisations {}, \
             Newton {}, polish {}",
            case.label,
            best * 1e6,
            case.constraints,
            s.steps,
            s.residual_evaluations,
            s.jacobian_evaluations,
            s.factorizations,
            s.newton_iterations,
            s.polish_iterations
        );
    }
    for case in &cases {
        c.bench_function(&case.label, |b| b.iter(|| black_box((case.run)())));
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    targets = polish
}
criterion_main!(benches);
