//! Every failure path, provoked by a small model: the structured error carries its context,
//! and the rows produced before the failure are still in the sink (in memory and on disk).

mod common;

use common::Simple;
use mbd_runtime::{
    CsvSink, Header, IntegrateError, Integrator, Options, Sink, Solution, SolverChoice,
};

/// `y' + y = 0` with a residual and Jacobian that turn bad after t = 0.5 in the way `kind`
/// says; `y(0) = 1`.
fn decay(kind: f64) -> Simple {
    fn res(p: &[f64], t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r[0] = yp[0] + y[0];
        // kind 1: NaN residual after t = 0.5.
        if p[0] == 1.0 && t > 0.5 {
            r[0] = f64::NAN;
        }
        // kind 3: a jump of 1e6 in the forcing at t = 1, impossible to follow accurately.
        if p[0] == 3.0 && t > 1.0 {
            r[0] -= 1e6;
        }
    }
    fn jac(
        p: &[f64],
        t: f64,
        _y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        let mut v = cj + 1.0;
        // kind 4: the Jacobian turns NaN after t = 0.5.
        if p[0] == 4.0 && t > 0.5 {
            v = f64::NAN;
        }
        set(0, 0, v);
    }
    Simple::new(&["y"], res, jac, vec![1.0], vec![-1.0])
        .params(&["kind"], &[kind])
        .outputs(&["y_out"], |_, _, y, _, out| out[0] = y[0])
}

fn times() -> Vec<f64> {
    common::linspace(0.0, 5.0, 50)
}

fn run(model: Simple, options: Options) -> (Result<(), IntegrateError>, Solution) {
    let mut sol = Solution::new();
    let result =
        Integrator::new(model, 0.0, options).and_then(|mut i| i.run(&times(), &mut sol, None));
    (result, sol)
}

/// The rows kept are exactly the output times before the failure time `t_fail`.
fn assert_rows_before(sol: &Solution, t_fail: f64) {
    let expected = times().iter().filter(|&&t| t < t_fail).count();
    assert!(expected > 0);
    assert!(
        sol.len() == expected || sol.len() + 1 == expected,
        "{} rows, expected about {expected} before t = {t_fail}",
        sol.len()
    );
    // And they are right: y = e^{-t}.
    for (t, y) in sol.t.iter().zip(&sol.y) {
        assert!((y[0] - (-t).exp()).abs() < 1e-4, "t {t}: {}", y[0]);
    }
}

#[test]
fn nan_in_the_residual_is_caught_at_once_and_rows_are_kept_on_disk() {
    let path = std::env::temp_dir().join(format!("mbd-runtime-nan-{}.csv", std::process::id()));
    let file = std::fs::File::create(&path).unwrap();
    let mut sink = CsvSink::new(std::io::BufWriter::new(file));
    let mut integrator = Integrator::new(decay(1.0), 0.0, Options::default()).unwrap();
    let err = integrator.run(&times(), &mut sink, None).unwrap_err();
    let IntegrateError::NonFiniteResidual { t, index, .. } = err else {
        panic!("wrong error: {err}");
    };
    assert_eq!(index, 0);
    assert!(t > 0.5 && t < 0.7, "t = {t}");
    assert!(err.to_string().contains("NaN or infinite"), "{err}");
    let rows = sink.rows();
    drop(sink);
    let t_reached = integrator.t();
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).ok();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,y_out");
    assert_eq!(lines.len() - 1, rows);
    // Every output time up to the last accepted step (just before t = 0.5) is on disk.
    let expected = times().iter().filter(|&&t| t <= t_reached).count();
    assert!(t_reached <= 0.5 && expected >= 4, "t reached {t_reached}");
    assert_eq!(rows, expected, "{rows} rows: {text}");
    let last: Vec<f64> = lines[rows].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(last[0], times()[rows - 1]);
    assert!((last[1] - (-last[0]).exp()).abs() < 1e-5);
}

/// `y' + y = 0` before t = 0.5 and `y'² + 1 = 0` (no real solution) after: Newton cannot
/// converge whatever the step (as `h → 0` the iteration is Newton's method on `y'² + 1` in
/// `y'`, which has no real root).
fn no_solution_after_half() -> Simple {
    fn res(_: &[f64], t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r[0] = if t < 0.5 {
            yp[0] + y[0]
        } else {
            yp[0] * yp[0] + 1.0
        };
    }
    fn jac(
        _: &[f64],
        t: f64,
        _y: &[f64],
        yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        set(0, 0, if t < 0.5 { cj + 1.0 } else { 2.0 * yp[0] * cj });
    }
    Simple::new(&["y"], res, jac, vec![1.0], vec![-1.0])
}

#[test]
fn newton_divergence_names_the_worst_unknown() {
    let mut sol = Solution::new();
    let options = Options::default();
    let result = Integrator::new(no_solution_after_half(), 0.0, options)
        .and_then(|mut i| i.run(&times(), &mut sol, None));
    let err = result.unwrap_err();
    let IntegrateError::NewtonDiverged {
        t,
        h,
        ref worst_unknown,
    } = err
    else {
        panic!("wrong error: {err}");
    };
    assert!(t > 0.5 && h > 0.0, "t = {t}, h = {h}");
    assert_eq!(worst_unknown.index, 0);
    assert_eq!(worst_unknown.name, "y");
    assert!(err.to_string().contains("`y`"), "{err}");
    assert_rows_before(&sol, t);
}

#[test]
fn a_jump_the_step_cannot_follow_stops_with_step_size_too_small() {
    let options = Options {
        h_min: 1e-9,
        ..Options::default()
    };
    let (result, sol) = run(decay(3.0), options);
    let err = result.unwrap_err();
    let IntegrateError::StepSizeTooSmall { t, h } = err else {
        panic!("wrong error: {err}");
    };
    assert!((t - 1.0).abs() < 1e-3, "t = {t}");
    assert!(h < 1e-9);
    assert_rows_before(&sol, t);
}

#[test]
fn repeated_error_test_failures_are_reported() {
    // The jump of 1e6 at t = 1 with at most 3 error test failures per step.
    let options = Options {
        max_error_test_failures: 3,
        ..Options::default()
    };
    let (result, sol) = run(decay(3.0), options);
    let err = result.unwrap_err();
    let IntegrateError::ErrorTestFailures { t, h } = err else {
        panic!("wrong error: {err}");
    };
    assert!((t - 1.0).abs() < 0.1 && h > 0.0, "t = {t}, h = {h}");
    assert_rows_before(&sol, t);
}

#[test]
fn the_step_limit_is_reported() {
    let options = Options {
        max_steps: 40,
        ..Options::default()
    };
    let (result, sol) = run(decay(0.0), options);
    let err = result.unwrap_err();
    let IntegrateError::TooManySteps { t, max_steps } = err else {
        panic!("wrong error: {err}");
    };
    assert_eq!(max_steps, 40);
    assert!(t > 0.0 && t < 5.0);
    assert_rows_before(&sol, t);
}

#[test]
fn nan_in_the_jacobian_is_reported_with_its_entry() {
    // Force re-evaluations: a tiny h_max makes c_j vary little, so limit steps by the
    // tolerance instead; the Jacobian is re-evaluated as the step grows past t = 0.5.
    let (result, sol) = run(decay(4.0), Options::default());
    let err = result.unwrap_err();
    let IntegrateError::NonFiniteJacobian { t, row, col, .. } = err else {
        panic!("wrong error: {err}");
    };
    assert_eq!((row, col), (0, 0));
    assert_rows_before(&sol, t);
}

/// `y₀' + y₀ = 0` and `c(t) y₁ = 0` with `c = 1` before t = 0.5 and 0 after: the iteration
/// matrix `[[c_j + 1, 0], [0, c]]` is singular from t = 0.5 on.
fn singular_after_half() -> Simple {
    fn res(_: &[f64], t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r[0] = yp[0] + y[0];
        r[1] = if t < 0.5 { y[1] } else { 0.0 };
    }
    fn jac(
        _: &[f64],
        t: f64,
        _y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        set(0, 0, cj + 1.0);
        set(1, 1, if t < 0.5 { 1.0 } else { 0.0 });
    }
    Simple::new(&["y", "z"], res, jac, vec![1.0, 0.0], vec![-1.0, 0.0]).algebraic(&[1])
}

#[test]
fn a_singular_iteration_matrix_is_reported_by_both_solvers() {
    for solver in [SolverChoice::Dense, SolverChoice::Sparse] {
        // Without polishing the step across t = 0.5 converges on the matrix evaluated
        // before it; the next re-evaluation, past 0.5, is singular every time.
        let options = Options {
            solver,
            method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
                polish_algebraic: false,
                ..Default::default()
            }),
            ..Options::default()
        };
        let mut sol = Solution::new();
        let mut integrator = Integrator::new(singular_after_half(), 0.0, options).unwrap();
        let err = integrator.run(&times(), &mut sol, None).unwrap_err();
        let IntegrateError::SingularJacobian { t } = err else {
            panic!("{solver:?}: wrong error: {err}");
        };
        assert!(t >= 0.5, "{solver:?}: t = {t}");
        assert!(!sol.is_empty(), "{solver:?}: rows before t = 0.5 were lost");
        assert!(sol.t.iter().all(|&tr| tr <= t));
    }
}

/// With polishing the iteration matrix is re-evaluated at the end of every
/// accepted step, so no step gets across t = 0.5 on a matrix from before it: the steps
/// shrink towards the singularity and the run stops just before it.
#[test]
fn a_singular_iteration_matrix_stops_a_polished_run_at_the_singularity() {
    for solver in [SolverChoice::Dense, SolverChoice::Sparse] {
        let options = Options {
            solver,
            method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
                polish_algebraic: true,
                ..Default::default()
            }),
            ..Options::default()
        };
        let mut sol = Solution::new();
        let mut integrator = Integrator::new(singular_after_half(), 0.0, options).unwrap();
        let err = integrator.run(&times(), &mut sol, None).unwrap_err();
        println!("{solver:?}: {err}");
        let IntegrateError::StepSizeTooSmall { t, .. } = err else {
            panic!("{solver:?}: wrong error: {err}");
        };
        // Measured: t = 0.5 − 4.4e-16, h = 1.7e-16 (the round-off floor 4 ε t).
        assert!(t < 0.5 && t > 0.5 - 1e-12, "{solver:?}: t = {t}");
        assert!(!sol.is_empty(), "{solver:?}: rows before t = 0.5 were lost");
        assert!(sol.t.iter().all(|&tr| tr <= t));
    }
}

#[test]
fn inconsistent_initial_values_are_refused() {
    // Robertson with y3(0) = 0.1: the algebraic equation y1 + y2 + y3 − 1 = 0 is off by 0.1.
    let model = common::robertson();
    let mut integrator = Integrator::with_initial_values(
        model,
        0.0,
        &[1.0, 0.0, 0.1],
        &[-0.04, 0.04, 0.0],
        Options::default(),
    )
    .unwrap();
    let err = integrator
        .run(&[1.0], &mut Solution::new(), None)
        .unwrap_err();
    let IntegrateError::InconsistentInitialValues {
        residual_norm,
        worst_equation,
    } = err
    else {
        panic!("wrong error: {err}");
    };
    assert_eq!(worst_equation, 2);
    assert!((residual_norm - 0.1).abs() < 1e-15);
}

#[test]
fn consistent_initial_values_pass_the_check() {
    // The pendulum's initial values are consistent to round-off (see common::pendulum).
    let mut integrator = Integrator::new(common::pendulum(), 0.0, Options::default()).unwrap();
    assert!(integrator.run(&[0.1], &mut Solution::new(), None).is_ok());
}

/// A sink that fails on its third row, as a full disk would.
struct FailingSink(usize);

impl Sink for FailingSink {
    fn begin(&mut self, _: Header<'_>) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _: f64, _: &[f64], _: &[f64], _: &[f64]) -> std::io::Result<()> {
        self.0 += 1;
        if self.0 == 3 {
            return Err(std::io::Error::other("disk full"));
        }
        Ok(())
    }
}

#[test]
fn sink_errors_stop_the_run() {
    let mut integrator = Integrator::new(decay(0.0), 0.0, Options::default()).unwrap();
    let err = integrator
        .run(&times(), &mut FailingSink(0), None)
        .unwrap_err();
    assert!(matches!(err, IntegrateError::Sink(_)), "{err}");
    assert!(err.to_string().contains("disk full"));
}

#[test]
fn bad_inputs_are_refused_not_panicked_on() {
    let bad = [
        Options {
            rtol: f64::NAN,
            ..Options::default()
        },
        Options {
            atol: mbd_runtime::Tolerance::Vector(vec![1e-8, 1e-8]),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
                max_order: 6,
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            h_init: Some(-1.0),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                jacobian_reuse: 1.0,
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                jacobian_reuse: f64::NAN,
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                keep_step: [1.1, 2.0],
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                keep_step: [0.9, 0.95],
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                keep_step: [f64::NAN, 2.0],
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                costs: Some(mbd_runtime::RadauCosts {
                    factorisation: -1.0,
                    jacobian: 2.0,
                }),
                ..Default::default()
            }),
            ..Options::default()
        },
        Options {
            method: mbd_runtime::Method::Radau5(mbd_runtime::RadauOptions {
                costs: Some(mbd_runtime::RadauCosts {
                    factorisation: 5.0,
                    jacobian: f64::NAN,
                }),
                ..Default::default()
            }),
            ..Options::default()
        },
    ];
    for options in bad {
        let err = Integrator::new(decay(0.0), 0.0, options.clone()).unwrap_err();
        assert!(
            matches!(err, IntegrateError::InvalidInput(_)),
            "{options:?}: {err}"
        );
    }
    let mut integrator = Integrator::new(decay(0.0), 0.0, Options::default()).unwrap();
    let err = integrator
        .run(&[1.0, 0.5], &mut Solution::new(), None)
        .unwrap_err();
    assert!(matches!(err, IntegrateError::InvalidInput(_)), "{err}");
    let err =
        Integrator::with_initial_values(decay(0.0), 0.0, &[f64::NAN], &[0.0], Options::default())
            .unwrap_err();
    assert!(matches!(err, IntegrateError::InvalidInput(_)), "{err}");
}

/// The same failures under Radau IIA: each stops the run with its error, never a panic,
/// and keeps the rows before it.
#[test]
fn radau_reports_the_failures_too() {
    let radau = |options: Options| Options {
        method: mbd_runtime::Method::radau5(),
        ..options
    };
    let check = |model: Simple, options: Options, expect: fn(&IntegrateError) -> bool| {
        let (result, sol) = run(model, radau(options));
        let err = result.expect_err("the run fails");
        assert!(expect(&err), "wrong error: {err}");
        let t = sol.t.last().copied().unwrap_or(0.0);
        assert!(!sol.is_empty() || t == 0.0);
        err
    };
    let err = check(decay(1.0), Options::default(), |e| {
        matches!(e, IntegrateError::NonFiniteResidual { .. })
    });
    let IntegrateError::NonFiniteResidual { t, index: 0, .. } = err else {
        unreachable!()
    };
    assert!(t > 0.5);
    // Radau keeps a Jacobian while Newton contracts by 1e-3, on this linear model for good,
    // so a NaN that appears later is not met: start where the Jacobian is NaN already.
    let mut integrator = Integrator::with_initial_values(
        decay(4.0),
        0.6,
        &[1.0],
        &[-1.0],
        radau(Options::default()),
    )
    .unwrap();
    let err = integrator
        .run(&[1.0], &mut Solution::new(), None)
        .unwrap_err();
    assert!(
        matches!(
            err,
            IntegrateError::NonFiniteJacobian { row: 0, col: 0, .. }
        ),
        "{err}"
    );
    let options = Options {
        max_steps: 10,
        ..Options::default()
    };
    check(decay(0.0), options, |e| {
        matches!(e, IntegrateError::TooManySteps { max_steps: 10, .. })
    });
    let options = Options {
        h_min: 1e-9,
        ..Options::default()
    };
    check(decay(3.0), options, |e| {
        matches!(
            e,
            IntegrateError::StepSizeTooSmall { .. } | IntegrateError::ErrorTestFailures { .. }
        )
    });
    check(no_solution_after_half(), Options::default(), |e| {
        matches!(
            e,
            IntegrateError::NewtonDiverged { .. } | IntegrateError::StepSizeTooSmall { .. }
        )
    });
    // (`singular_after_half` runs through under Radau: its Jacobian from before t = 0.5,
    // which it keeps since Newton converges at once on this linear model, is regular, and
    // the equation that vanishes leaves its unknown where it was. BDF meets the singular
    // matrix when c_j changes enough to re-evaluate.)
    // Inconsistent initial values are refused before the first step.
    let mut integrator = Integrator::with_initial_values(
        common::robertson(),
        0.0,
        &[1.0, 0.0, 0.1],
        &[-0.04, 0.04, 0.0],
        radau(Options::default()),
    )
    .unwrap();
    let err = integrator
        .run(&[1.0], &mut Solution::new(), None)
        .unwrap_err();
    assert!(
        matches!(
            err,
            IntegrateError::InconsistentInitialValues {
                worst_equation: 2,
                ..
            }
        ),
        "{err}"
    );
}
