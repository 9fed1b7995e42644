//! The Radau IIA method (`Method::Radau5`) against independent references: the damped
//! oscillator's closed form (tolerance proportionality, interpolated output), Robertson's
//! kinetics (published reference values), and the GGL index-2 pendulum (a reference of the
//! same pendulum in its angle coordinate, energy and constraints).

mod common;

use common::{G, L, THETA0};
use mbd_runtime::{
    Integrator, Method, Options, RadauCosts, RadauOptions, Solution, Statistics, Tolerance,
};

fn radau(rtol: f64, atol: Tolerance) -> Options {
    Options {
        method: Method::radau5(),
        rtol,
        atol,
        ..Options::default()
    }
}

#[test]
fn oscillator_error_follows_the_tolerance() {
    // 200 outputs over 10 s: most fall between steps, so this checks the collocation
    // polynomial's output as well as the steps.
    let times = common::linspace(0.0, 10.0, 200);
    let mut errors = Vec::new();
    for rtol in [1e-5, 1e-7, 1e-9] {
        let options = radau(rtol, Tolerance::Scalar(rtol * 1e-2));
        let mut integrator = Integrator::new(common::oscillator(), 0.0, options).unwrap();
        let mut sol = Solution::new();
        integrator.run(&times, &mut sol, None).unwrap();
        let err = common::oscillator_error(&sol);
        println!("rtol {rtol:e}: max error {err:e}, {:?}", integrator.stats());
        // The solution is of size 1. The local error test runs at RADAU5's mapped tolerance
        // rtol' = 0.1 rtol^(2/3) (4.6e-5, 2.2e-6, 1e-7), and the global error stays below it
        // on this damped problem: measured 1.4e-5, 5.0e-7, 3.4e-8 (1.4, 5 and 34 × rtol).
        let mapped = 0.1 * rtol.powf(2.0 / 3.0);
        assert!(
            err < mapped,
            "rtol {rtol:e}: error {err:e} above {mapped:e}"
        );
        errors.push(err);
    }
    // Tighter tolerances buy accuracy: at least 10× per factor 100 in rtol.
    for w in errors.windows(2) {
        assert!(w[1] < 0.1 * w[0], "{errors:?}");
    }
}

#[test]
fn robertson_matches_the_reference_at_t_40() {
    let options = radau(1e-10, Tolerance::Vector(vec![1e-14, 1e-18, 1e-14]));
    let mut integrator = Integrator::new(common::robertson(), 0.0, options).unwrap();
    let mut sol = Solution::new();
    integrator.run(&[0.4, 4.0, 40.0], &mut sol, None).unwrap();
    let y = &sol.y[2];
    println!("t = 40: {y:?}, {:?}", integrator.stats());
    // Relative error below 1e-8 (measured 0.6–1.6e-9): the reference has 13 digits.
    for (i, (yi, reference)) in y.iter().zip(common::ROBERTSON_40).enumerate() {
        let rel = (yi - reference).abs() / reference;
        assert!(rel < 1e-8, "y{} = {yi} vs {reference}: rel {rel:e}", i + 1);
    }
    assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-12);
}

#[test]
fn pendulum_matches_the_angle_reference() {
    let (n_out, dt) = (50, 0.1);
    let reference = common::pendulum_angle(1e-4, dt, n_out);
    let options = radau(1e-8, Tolerance::Scalar(1e-10));
    let mut integrator = Integrator::new(common::pendulum(), 0.0, options).unwrap();
    let times: Vec<f64> = (1..=n_out).map(|i| i as f64 * dt).collect();
    let mut sol = Solution::new();
    integrator.run(&times, &mut sol, None).unwrap();
    println!("{:?}", integrator.stats());
    let e0 = -G * L * THETA0.cos();
    for ((y, out), theta) in sol.y.iter().zip(&sol.outputs).zip(&reference) {
        // Position against the reference angle, energy and both constraints.
        let (x, yy) = (L * theta.sin(), -L * theta.cos());
        let pos = (y[0] - x).hypot(y[1] - yy);
        assert!(pos < 1e-6 * L, "position error {pos:e}");
        assert!(
            (out[0] - e0).abs() < 1e-6 * G * L,
            "energy {} vs {e0}",
            out[0]
        );
        // Between steps the collocation polynomial meets the constraints only to its
        // accuracy (measured up to 7e-9 L² and 2e-8 L·m/s; the largest speed is 3 m/s).
        assert!(
            out[1].abs() < 1e-7 && out[2].abs() < 1e-6,
            "constraints {out:?}"
        );
    }
}

#[test]
fn output_before_the_first_step_is_the_initial_value() {
    let mut integrator = Integrator::new(
        common::oscillator(),
        0.0,
        radau(1e-6, Tolerance::Scalar(1e-8)),
    )
    .unwrap();
    let (mut y, mut yp) = (vec![0.0; 3], vec![0.0; 3]);
    integrator.interpolate(0.0, &mut y, &mut yp).unwrap();
    assert_eq!((y, yp), (vec![1.0, 0.0, 1.0], vec![0.0, -4.0, -4.0]));
    assert!(
        integrator
            .interpolate(0.5, &mut [0.0; 3], &mut [0.0; 3])
            .is_err()
    );
    integrator.step(1.0).unwrap();
    let t = integrator.t();
    assert!(
        integrator
            .interpolate(t + 0.1, &mut [0.0; 3], &mut [0.0; 3])
            .is_err()
    );
}

#[test]
fn a_relative_tolerance_at_round_off_is_refused() {
    // Below 100 ε the unknowns' own rounding errors exceed the tolerance (and RADAU5's map
    // rtol' = 0.1 rtol^(2/3), atol' = atol rtol'/rtol needs rtol > 0): both methods refuse it
    // with the reason, and accept MIN_RTOL itself.
    for method in [Method::radau5(), Method::bdf()] {
        for rtol in [0.0, 1e-16, 2e-14, f64::NAN] {
            let options = Options {
                method,
                ..radau(rtol, Tolerance::Scalar(1e-8))
            };
            let err = Integrator::new(common::oscillator(), 0.0, options).unwrap_err();
            assert!(
                matches!(err, mbd_runtime::IntegrateError::InvalidInput(_)),
                "{err}"
            );
            let text = err.to_string();
            assert!(
                text.contains("rtol must be a number of at least 2.2e-14"),
                "{text}"
            );
            assert!(text.contains("rounding errors exceed"), "{text}");
        }
        let options = Options {
            method,
            ..radau(mbd_runtime::MIN_RTOL, Tolerance::Scalar(1e-8))
        };
        assert!(Integrator::new(common::oscillator(), 0.0, options).is_ok());
    }
}

/// The costs the two tests below give [`RadauOptions::costs`], in Newton iterations: of the
/// order the maglev pump measures (on these three-unknown models a factorisation costs
/// less). Both tests compare runs by the same costs, so they check that the rules spend
/// less by the costs they are given.
const COSTS: RadauCosts = RadauCosts {
    factorisation: 5.0,
    jacobian: 2.0,
};

/// A run's work in Newton iterations by [`COSTS`].
fn work(s: &Statistics) -> f64 {
    s.newton_iterations as f64
        + COSTS.factorisation * s.factorizations as f64
        + COSTS.jacobian * s.jacobian_evaluations as f64
}

#[test]
fn costs_end_a_kept_step_that_stays_short() {
    // With the window [0.99, 8] RADAU5's rule keeps every step whose proposal grows by less
    // than the most it may (8×), so the first step (2e-8 s) is never grown; with costs the
    // iterations lost end that after a few steps.
    let times = common::linspace(0.0, 10.0, 200);
    let options = |costs| Options {
        method: Method::Radau5(RadauOptions {
            keep_step: [0.99, 8.0],
            costs,
            ..RadauOptions::default()
        }),
        max_steps: 20_000,
        ..radau(1e-6, Tolerance::Scalar(1e-8))
    };
    let mut kept = Integrator::new(common::oscillator(), 0.0, options(None)).unwrap();
    let err = kept.run(&times, &mut Solution::new(), None).unwrap_err();
    println!("without costs: {err}, {:?}", kept.stats());
    assert!(
        matches!(err, mbd_runtime::IntegrateError::TooManySteps { t, .. } if t < 1e-3),
        "{err}"
    );

    let mut costed = Integrator::new(common::oscillator(), 0.0, options(Some(COSTS))).unwrap();
    let mut sol = Solution::new();
    costed.run(&times, &mut sol, None).unwrap();
    let mut plain = Integrator::new(
        common::oscillator(),
        0.0,
        radau(1e-6, Tolerance::Scalar(1e-8)),
    )
    .unwrap();
    plain.run(&times, &mut Solution::new(), None).unwrap();
    // It takes more steps than RADAU5's default window [1, 1.2] (measured 213 against 130:
    // Newton converges in one iteration on this linear problem, so a factorisation costs
    // five steps), but no more work (568 against 603 iterations), and it has the accuracy
    // of the first test (measured 1.5e-6).
    let (costed_work, plain_work) = (work(&costed.stats()), work(&plain.stats()));
    println!("with costs: {costed_work}, {:?}", costed.stats());
    println!("the default window: {plain_work}, {:?}", plain.stats());
    assert!(
        costed_work <= plain_work,
        "work {costed_work} against {plain_work}"
    );
    let err = common::oscillator_error(&sol);
    assert!(err < 0.1 * 1e-6f64.powf(2.0 / 3.0), "error {err:e}");
}

#[test]
fn costs_renew_a_jacobian_that_costs_iterations() {
    // Robertson to t = 4e5 with a Jacobian kept while Newton contracts at all (rate 0.9):
    // the Jacobian found at the start of a stiff phase is kept while it costs one or two
    // extra iterations per step. With costs, the run renews it once those add up to a renewal.
    let run = |costs| {
        let options = Options {
            method: Method::Radau5(RadauOptions {
                jacobian_reuse: 0.9,
                costs,
                ..RadauOptions::default()
            }),
            ..radau(1e-6, Tolerance::Vector(vec![1e-10, 1e-14, 1e-10]))
        };
        let mut integrator = Integrator::new(common::robertson(), 0.0, options).unwrap();
        let mut sol = Solution::new();
        integrator
            .run(&[0.4, 4.0, 40.0, 4e3, 4e5], &mut sol, None)
            .unwrap();
        let s = integrator.stats();
        let work = work(&s);
        println!("costs {costs:?}: work {work}, {s:?}");
        let at_40 = &sol.y[2];
        for (y, reference) in at_40.iter().zip(common::ROBERTSON_40) {
            assert!(
                ((y - reference) / reference).abs() < 1e-5,
                "{y} vs {reference}"
            );
        }
        (work, s.newton_iterations as f64 / s.steps as f64)
    };
    // Measured: work 1029 -> 866, 3.5 -> 2.7 iterations per step, 10 -> 17 Jacobians.
    let (kept, kept_rate) = run(None);
    let (costed, costed_rate) = run(Some(COSTS));
    assert!(costed < 0.9 * kept, "work {costed} against {kept}");
    assert!(
        costed_rate < kept_rate - 0.5,
        "{costed_rate} against {kept_rate} iterations per step"
    );
}
