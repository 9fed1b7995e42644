//! Events located on the dense output, against closed forms.
//!
//! The damped oscillator of `common::oscillator` (ω = 2, ζ = 0.1, x(0) = 1, v(0) = 0) has
//! x(t) = e^{−ζωt} (cos ω_d t + (ζω/ω_d) sin ω_d t), ω_d = ω√(1 − ζ²), which is zero where
//! tan ω_d t = −ω_d/(ζω): t_k = (kπ − atan(ω_d/(ζω)))/ω_d, k = 1, 2, … (x falls through zero at
//! odd k and rises at even k). Its root 0 is x. Root 1 is (t − t_c)² − δ² with t_c = 1.2345 and
//! δ = 1e-3: negative only for 2 ms around t_c, far less than a step at these tolerances, so
//! that only the dip search sees it; it falls at t_c − δ and rises at t_c + δ.

mod common;

use mbd_runtime::{Integrator, Method, Options, Solution};

const TC: f64 = 1.2345;
const DELTA: f64 = 1e-3;

fn roots(_p: &[f64], t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
    out[0] = y[0];
    out[1] = (t - TC).powi(2) - DELTA * DELTA;
}

/// The oscillator's zeros in (0, t_end): (t_k, rising).
fn zeros(t_end: f64) -> Vec<(f64, bool)> {
    let (w, z) = (2.0f64, 0.1f64);
    let wd = w * (1.0 - z * z).sqrt();
    let phase = (wd / (z * w)).atan();
    (1..)
        .map(|k| ((k as f64 * std::f64::consts::PI - phase) / wd, k % 2 == 0))
        .take_while(|z| z.0 < t_end)
        .collect()
}

fn run(method: Method, dt_out: f64) -> Vec<mbd_runtime::Event> {
    let model = common::oscillator().roots(2, roots);
    let options = Options {
        method,
        ..Options::with_tolerances(1e-10, 1e-12)
    };
    let mut integrator = Integrator::new(model, 0.0, options).expect("integrator");
    let times: Vec<f64> = (0..=(3.5 / dt_out).round() as usize)
        .map(|k| k as f64 * dt_out)
        .collect();
    let mut sol = Solution::default();
    integrator.run(&times, &mut sol, None).expect("run");
    integrator.events().to_vec()
}

#[test]
fn zero_crossings_are_located_to_the_closed_form_whatever_the_output_interval() {
    let expected = zeros(3.5);
    assert_eq!(expected.len(), 2, "x crosses zero twice before 3.5 s");
    for method in [Method::radau5(), Method::bdf()] {
        let mut times = Vec::new();
        for dt_out in [0.5, 0.01] {
            let events = run(method, dt_out);
            let crossings: Vec<_> = events.iter().filter(|e| e.root == 0).collect();
            assert_eq!(
                crossings.len(),
                expected.len(),
                "{method:?}, {dt_out}: {events:?}"
            );
            for (e, (t, rising)) in crossings.iter().zip(&expected) {
                // The run's own error in x (rtol 1e-10) moves the zero by δx/|ẋ|, ≤ 1e-8.
                assert!((e.t - t).abs() < 1e-8, "{method:?}: {} against {t}", e.t);
                assert_eq!(e.rising, *rising);
            }
            times.push(crossings.iter().map(|e| e.t).collect::<Vec<_>>());
        }
        // The output interval does not move an event beyond the event tolerance (1e-10 s)
        // and the interpolant's difference between the two runs' steps.
        for (a, b) in times[0].iter().zip(&times[1]) {
            assert!((a - b).abs() < 1e-8, "{method:?}: {a} against {b}");
        }
    }
}

#[test]
fn a_dip_shorter_than_a_step_is_not_stepped_over() {
    for method in [Method::radau5(), Method::bdf()] {
        let events = run(method, 0.5);
        let dip: Vec<_> = events.iter().filter(|e| e.root == 1).collect();
        assert_eq!(dip.len(), 2, "{method:?}: {events:?}");
        assert!((dip[0].t - (TC - DELTA)).abs() < 1e-9 && !dip[0].rising);
        assert!((dip[1].t - (TC + DELTA)).abs() < 1e-9 && dip[1].rising);
    }
}

#[test]
fn a_model_without_roots_has_no_events() {
    let mut integrator =
        Integrator::new(common::oscillator(), 0.0, Options::default()).expect("integrator");
    let mut sol = Solution::default();
    integrator.run(&[0.0, 1.0], &mut sol, None).expect("run");
    assert!(integrator.events().is_empty());
}

#[test]
fn a_bad_event_tolerance_is_refused() {
    let options = Options {
        event_tolerance: 0.0,
        ..Options::default()
    };
    let err = Integrator::new(common::oscillator(), 0.0, options).unwrap_err();
    assert!(err.to_string().contains("event_tolerance"), "{err}");
}

/// Stepping by hand scans each step as a run does: the same events.
#[test]
fn steps_taken_one_by_one_are_scanned_too() {
    let model = common::oscillator().roots(2, roots);
    let mut integrator =
        Integrator::new(model, 0.0, Options::with_tolerances(1e-10, 1e-12)).expect("integrator");
    while integrator.step(3.5).expect("step") < 3.5 {}
    let by_steps = integrator.events().to_vec();
    let by_run = run(Method::bdf(), 0.5);
    assert_eq!(
        by_steps.len(),
        by_run.len(),
        "{by_steps:?} against {by_run:?}"
    );
    for (a, b) in by_steps.iter().zip(&by_run) {
        assert_eq!((a.root, a.rising), (b.root, b.rising));
        assert!((a.t - b.t).abs() < 1e-8);
    }
}
