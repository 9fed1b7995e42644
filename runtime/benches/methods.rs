//! BDF against Radau IIA (`Options::method`) side by side on the test problems: the damped
//! oscillator (with its closed-form error), Robertson to t = 40, the GGL pendulum to t = 5
//! and a 50-mass chain to t = 1. Prints a table: counters, the error where a reference is
//! known, and the fastest of 7 interleaved timings of each run (the two methods alternate, so
//! a change in the machine's load hits both alike).

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use mbd_runtime::{Integrator, Method, Model, Options, Solution, Statistics, Tolerance};

struct Case {
    name: &'static str,
    make: fn() -> Box<dyn Model>,
    rtol: f64,
    atol: Tolerance,
    times: Vec<f64>,
    /// The largest error of a solution against the case's reference, if it has one.
    error: Option<fn(&Solution) -> f64>,
}

fn run(case: &Case, method: Method) -> (Statistics, Option<f64>, Duration) {
    let options = Options {
        method,
        rtol: case.rtol,
        atol: case.atol.clone(),
        max_steps: 1_000_000,
        ..Options::default()
    };
    let start = Instant::now();
    let mut integrator = Integrator::new((case.make)(), 0.0, options).expect("starts");
    let mut sol = Solution::new();
    integrator
        .run(&case.times, &mut sol, None)
        .expect("integrates");
    let wall = start.elapsed();
    (integrator.stats(), case.error.map(|e| e(&sol)), wall)
}

fn robertson_error(sol: &Solution) -> f64 {
    let y = sol.y.last().expect("a row at t = 40");
    y.iter()
        .zip(common::ROBERTSON_40)
        .map(|(a, r)| (a - r).abs() / r)
        .fold(0.0, f64::max)
}

fn main() {
    let cases = [
        Case {
            name: "oscillator 1e-6",
            make: || Box::new(common::oscillator()),
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-8),
            times: common::linspace(0.0, 10.0, 200),
            error: Some(common::oscillator_error),
        },
        Case {
            name: "oscillator 1e-9",
            make: || Box::new(common::oscillator()),
            rtol: 1e-9,
            atol: Tolerance::Scalar(1e-11),
            times: common::linspace(0.0, 10.0, 200),
            error: Some(common::oscillator_error),
        },
        Case {
            name: "robertson 1e-8",
            make: || Box::new(common::robertson()),
            rtol: 1e-8,
            atol: Tolerance::Vector(vec![1e-12, 1e-16, 1e-12]),
            times: vec![0.4, 4.0, 40.0],
            error: Some(robertson_error),
        },
        Case {
            name: "pendulum 1e-8",
            make: || Box::new(common::pendulum()),
            rtol: 1e-8,
            atol: Tolerance::Scalar(1e-10),
            times: common::linspace(0.0, 5.0, 50),
            error: None,
        },
        Case {
            name: "chain(50) 1e-6",
            make: || Box::new(common::chain::Chain::new(50)),
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-8),
            times: common::linspace(0.0, 1.0, 100),
            error: None,
        },
    ];
    eprintln!(
        "{:<16} {:<7} {:>7} {:>7} {:>6} {:>6} {:>7} {:>10} {:>10}",
        "case", "method", "steps", "reject", "jac", "lu", "resid", "error", "wall"
    );
    for case in &cases {
        let mut best = [Duration::MAX; 2];
        let mut last = Vec::new();
        for _ in 0..7 {
            last.clear();
            for (k, method) in [Method::bdf(), Method::radau5()].into_iter().enumerate() {
                let (stats, error, wall) = run(case, method);
                best[k] = best[k].min(wall);
                last.push((method, stats, error));
            }
        }
        for ((method, stats, error), wall) in last.iter().zip(best) {
            eprintln!(
                "{:<16} {:<7} {:>7} {:>7} {:>6} {:>6} {:>7} {:>10} {:>8.2}ms",
                case.name,
                format!("{method:?}"),
                stats.steps,
                stats.rejected_steps,
                stats.jacobian_evaluations,
                stats.factorizations,
                stats.residual_evaluations,
                error.map_or("-".into(), |e| format!("{e:.1e}")),
                wall.as_secs_f64() * 1e3
            );
        }
    }
}
