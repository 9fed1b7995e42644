//! Events located on the dense output, against closed forms.
//!
//! The damped oscillator of `common::oscillator` (ω = 2, ζ = 0.1, x(0) = 1, v(0) = 0) has
//! x(t) = e^{−ζωt} (cos ω_d t + (ζω/ω_d) sin ω_d t), ω_d = ω√(1 − ζ²), which is zero where
//! tan ω_d t = −ω_d/(ζω): t_k = (kπ − atan(ω_d/(ζω)))/ω_d, k = 1, 2, … (x falls through zero at
//! odd k and rises at even k). Its root 0 is x. Root 1 is (t − t_c)² − δ² with t_c = 1.2345 and
//! δ = 1e-3: negative only for 2 ms around t_c, far less than a step at these tolerances, so
//! that only the dip search sees it; it falls at t_c − δ and rises at t_c + δ.
//!
//! The contact tests use `common::contact`: a unit mass, `x'' = −g − ω₀²(x − c) + ω_c² max(−x, 0)`,
//! whose equations switch where its root `x` crosses zero.
//!
//! *A mass dropped on a stiff spring* (g = 9.81, ω₀ = 0, ω_c² = 10⁶, from rest at x = h = 1):
//! free fall reaches the spring at t_c = √(2h/g) = 0.451524 s with speed v_c = √(2gh)
//! = 4.42945 m/s. In contact, x'' = −g − ω_c² x: x − x_e = R cos(ω_c τ + φ) about
//! x_e = −g/ω_c², with R cos φ = g/ω_c² and R sin φ = v_c/ω_c (τ from the onset); x is zero
//! again when ω_c τ + φ = 2π − φ, at τ_s = 2(π − φ)/ω_c (3.1436 ms), rising at v_c (energy is
//! conserved: the spring is elastic). The deepest compression is R − x_e, the force there
//! ω_c²(R − x_e) = g + √(g² + ω_c² v_c²). Each bounce is the same: the next onset is 2 t_c after
//! a separation (up and down at v_c), so the events are t_c, t_c + τ_s, 3t_c + τ_s,
//! 3t_c + 2τ_s.
//!
//! *A mass grazing a contact* (g = 0, ω₀ = 2π, c = 1 − d, d = 10⁻⁴, ω_c² = 10⁸, from rest at
//! x = c + 1): free, x = c + cos ω₀t dips below zero by d for 2 acos(c)/ω₀ = 4.5 ms around
//! t = 0.5 s, less than a step at rtol 1e-6. It reaches x = 0 at t_on = (π − acos c)/ω₀ with
//! speed v_a = ω₀ √(1 − c²) = 0.0889 m/s. In contact, x'' = −Ω² x + ω₀² c with Ω² = ω₀² + ω_c²:
//! x − x_e = R cos(Ωτ + φ) about x_e = ω₀² c/Ω², R cos φ = −x_e, R sin φ = v/Ω for an onset at
//! speed v, so the contact lasts τ = 2(π − φ)/Ω (0.305 ms), the mass leaves at v, and the
//! largest force is ω_c²(R − x_e). The motion is then the mirror image of the approach about
//! the contact's middle t_m = t_on + τ/2: x(t) = c + cos ω₀(2t_m − t), so x(1) = 1.999552
//! where passing through the contact would give c + 1 = 1.9999.

mod common;

use std::f64::consts::PI;

use mbd_runtime::events::{MAX_STALLED_RESTARTS, STALL_WIDTH};
use mbd_runtime::{
    Event, Header, IntegrateError, Integrator, Method, Options, Progress, Sink, Solution,
    Statistics,
};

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

/// What a run hands its sink: the rows, each event with `y` there, and for each contact the
/// largest contact force over the accepted steps between its onset and its separation; every
/// call's time no earlier than the one before.
#[derive(Default)]
struct Log {
    rows: Solution,
    events: Vec<(Event, Vec<f64>)>,
    peaks: Vec<f64>,
    in_contact: bool,
    last_t: f64,
    accepted: usize,
}

impl Log {
    fn after(&mut self, t: f64) {
        assert!(t >= self.last_t, "{t} handed over after {}", self.last_t);
        self.last_t = t;
    }

    /// The speed `v` at each event.
    fn speeds(&self) -> Vec<f64> {
        self.events.iter().map(|(_, y)| y[1]).collect()
    }
}

impl Sink for Log {
    fn begin(&mut self, header: Header<'_>) -> std::io::Result<()> {
        self.rows.begin(header)
    }
    fn row(&mut self, t: f64, y: &[f64], yp: &[f64], out: &[f64]) -> std::io::Result<()> {
        self.after(t);
        self.rows.row(t, y, yp, out)
    }
    fn event(&mut self, e: &Event, y: &[f64], _yp: &[f64], out: &[f64]) -> std::io::Result<()> {
        self.after(e.t);
        self.events.push((*e, y.to_vec()));
        self.in_contact = !e.rising;
        if self.in_contact {
            self.peaks.push(out[0]);
        }
        Ok(())
    }
    fn observes_steps(&self) -> bool {
        true
    }
    fn accepted(&mut self, t: f64, _y: &[f64], _yp: &[f64], out: &[f64]) -> std::io::Result<()> {
        self.after(t);
        self.accepted += 1;
        if self.in_contact
            && let Some(peak) = self.peaks.last_mut()
        {
            *peak = peak.max(out[0]);
        }
        Ok(())
    }
}

const G: f64 = 9.81;
/// ω_c² of the drop's contact spring (ω_c = 1000 rad/s).
const DROP_WC2: f64 = 1e6;

/// The drop's events (module docs), the impact speed and the largest contact force.
fn drop_expected() -> ([f64; 4], f64, f64) {
    let tc = (2.0 / G).sqrt();
    let vc = (2.0 * G).sqrt();
    let w = DROP_WC2.sqrt();
    let phi = (vc / w).atan2(G / DROP_WC2);
    let tau = 2.0 * (PI - phi) / w;
    let peak = G + (G * G + DROP_WC2 * vc * vc).sqrt();
    (
        [tc, tc + tau, 3.0 * tc + tau, 3.0 * tc + 2.0 * tau],
        vc,
        peak,
    )
}

fn drop_options(method: Method, rtol: f64) -> Options {
    Options {
        method,
        ..Options::with_tolerances(rtol, rtol * 1e-2)
    }
}

/// The drop from x = 1 to t = 2 with rows every `dt_out`.
fn drop_run(method: Method, dt_out: f64, rtol: f64) -> (Log, Statistics, Vec<Event>) {
    let model = common::contact(G, 0.0, 0.0, DROP_WC2, 1.0, 0.0);
    let mut integrator = Integrator::new(model, 0.0, drop_options(method, rtol)).expect("new");
    let times: Vec<f64> = (0..=(2.0 / dt_out).round() as usize)
        .map(|k| k as f64 * dt_out)
        .collect();
    let mut log = Log::default();
    integrator.run(&times, &mut log, None).expect("run");
    assert_eq!(log.rows.t, times, "every output row once, in order");
    (log, integrator.stats(), integrator.events().to_vec())
}

/// Measured (t_c error; separation error; largest error of |v| at an event relative to v_c;
/// largest error of the peak force relative): Radau IIA 2.5e-11 s, 1e-13 s, 5.9e-8, 1.9e-4 at
/// rtol 1e-10 and 2.5e-11 s, 1.4e-13 s, 4.7e-7, 1.0e-3 at rtol 1e-8; BDF 3.7e-11 s, 1.2e-11
/// s, 7.8e-9, 2.1e-5 and 1.4e-9 s, 1.5e-9 s, 4.8e-7, 1.6e-6 (Radau IIA's mapped tolerance
/// 0.1 rtol^(2/3) is 2.2e-8 and 4.6e-7). Runs with
/// rows every 0.5 s and every 0.01 s give the same events to the last bit (the first step is
/// set by `‖h y'₀‖`, not by the first output time). The onset is on the free fall's dense
/// output, which Radau IIA reproduces exactly (a quadratic), so its time does not depend on
/// the tolerance; BDF's order-1 start leaves an error δx in x, δx/v_c in the onset. The
/// peak force is taken at step ends only, which fall short of the peak by (ω_c δt)²/2 for
/// one δt from it.
#[test]
fn a_dropped_mass_touches_down_at_the_free_fall_time_and_rebounds_at_its_impact_speed() {
    let (expected, vc, peak) = drop_expected();
    let falls = [false, true, false, true];
    for method in [Method::radau5(), Method::bdf()] {
        let mut onsets = Vec::new();
        for (dt_out, rtol) in [(0.5, 1e-10), (0.01, 1e-10), (0.5, 1e-8)] {
            let (log, stats, events) = drop_run(method, dt_out, rtol);
            let case = format!("{method:?}, dt_out {dt_out}, rtol {rtol}: {events:?}");
            assert_eq!(events.len(), 4, "{case}");
            assert_eq!(stats.events, 4, "{case}");
            assert_eq!(stats.restarts, 4, "{case}");
            assert_eq!(log.events.len(), 4, "the sink has each event: {case}");
            for ((e, t), rising) in events.iter().zip(expected).zip(falls) {
                assert_eq!(e.rising, rising, "{case}");
                // The flight after the first bounce carries the error of the rebound speed δv
                // as 2δv/g: 1.2e-8 s at rtol 1e-10, 2.2e-7 s at 1e-8.
                let bound = match (e.t < 1.0, rtol < 1e-9) {
                    (true, _) => 1e-8,
                    (false, true) => 1e-7,
                    (false, false) => 1e-6,
                };
                assert!((e.t - t).abs() < bound, "{case}: {} against {t}", e.t);
            }
            let bound_v = if rtol < 1e-9 { 2e-7 } else { 2e-6 };
            for v in log.speeds() {
                assert!((v.abs() / vc - 1.0).abs() < bound_v, "{case}: {v}");
            }
            assert_eq!(log.peaks.len(), 2, "{case}");
            for p in &log.peaks {
                assert!((p / peak - 1.0).abs() < 2e-3, "{case}: {p} against {peak}");
            }
            onsets.push(events[0].t);
        }
        // Neither the output interval nor the tolerance moves the onset beyond the event
        // tolerance (1e-10 s) and BDF's start error (1.4e-9 s at rtol 1e-8).
        assert!(
            (onsets[0] - onsets[1]).abs() <= 1e-10,
            "{method:?}: {onsets:?}"
        );
        assert!(
            (onsets[0] - onsets[2]).abs() < 2e-9,
            "{method:?}: {onsets:?}"
        );
    }
}

const GRAZE_D: f64 = 1e-4;
const GRAZE_WC2: f64 = 1e8;

/// Measured (onset error; contact duration error, against τ for the onset speed reached;
/// rebound speed error relative to the onset speed; peak force error relative; x(1) error;
/// the step that found the onset): Radau IIA at rtol 1e-6 7.9e-7 s, 1.7e-11 s, 1.4e-7,
/// 3.4e-3, 1.2e-6, 2.7 µs; at rtol 1e-8 1.7e-8 s, 2.4e-11 s, 9.0e-8, 2.1e-3, 5.7e-8, 0.47 µs
/// (before the Jacobian rule of `Radau::keep_jacobian_after_failure`, Newton failed ten
/// times in a row 0.7 ms before the contact); BDF at rtol 1e-6 −3.7e-5 s, 4.5e-10 s, 7.9e-7,
/// 3.5e-5, 1.6e-6, 6.9 ms; at rtol 1e-8 7.1e-8 s, 4.5e-11 s, 1.6e-7, 2.3e-4, 1.6e-7, 19 ns.
/// The onset of a grazing contact is sensitive: an error δx of the free motion moves it by
/// δx/v_a, 11 s per metre.
/// BDF at rtol 1e-6 found the onset at the end of a 6.9 ms step over the 4.5 ms the free
/// motion spends below zero: both its ends outside the contact, which only the dip search
/// saw, and the restart then integrated.
#[test]
fn a_contact_shorter_than_a_step_is_found_and_acted_on() {
    let w0 = 2.0 * PI;
    let c = 1.0 - GRAZE_D;
    let dip = 2.0 * c.acos() / w0;
    let t_on = (PI - c.acos()) / w0;
    // The contact from an onset at speed v: its duration and largest force (module docs).
    let om2 = w0 * w0 + GRAZE_WC2;
    let xe = w0 * w0 * c / om2;
    let contact = |v: f64| {
        let phi = (v / om2.sqrt()).atan2(-xe);
        let r = (xe * xe + v * v / om2).sqrt();
        (2.0 * (PI - phi) / om2.sqrt(), GRAZE_WC2 * (r - xe))
    };
    for method in [Method::radau5(), Method::bdf()] {
        for rtol in [1e-6, 1e-8] {
            let model = common::contact(0.0, w0 * w0, c, GRAZE_WC2, 1.0 + c, 0.0);
            let options = Options {
                method,
                ..Options::with_tolerances(rtol, rtol * 1e-2)
            };
            let mut integrator = Integrator::new(model, 0.0, options).expect("new");
            let mut log = Log::default();
            let mut steps = Vec::new();
            let mut on_progress = |p: Progress| steps.push((p.t, p.h));
            integrator
                .run(&[0.0, 0.5, 1.0], &mut log, Some(&mut on_progress))
                .expect("run");
            let case = format!("{method:?}, rtol {rtol}: {:?}", integrator.events());
            let [(on, y_on), (off, y_off)] = &log.events[..] else {
                panic!("{case}: one contact expected");
            };
            assert!(!on.rising && off.rising, "{case}");
            let bound = if rtol > 1e-7 { 1e-4 } else { 2e-7 };
            assert!(
                (on.t - t_on).abs() < bound,
                "{case}: onset {} against {t_on}",
                on.t
            );
            let (v_on, v_off) = (y_on[1], y_off[1]);
            let (tau, peak) = contact(-v_on);
            assert!(
                (off.t - on.t - tau).abs() < 1e-8,
                "{case}: contact {} s against {tau} s",
                off.t - on.t
            );
            assert!(
                (v_off / v_on + 1.0).abs() < 1e-5,
                "{case}: {v_on} → {v_off}"
            );
            assert!((log.peaks[0] / peak - 1.0).abs() < 5e-3, "{case}: {log:?}");
            // Rebounded: x(1) is the approach's mirror image, not the free motion's c + 1.
            let t_m = on.t + 0.5 * tau;
            let x1 = c + (w0 * (2.0 * t_m - 1.0)).cos();
            let y1 = log.rows.y.last().expect("row at 1")[0];
            assert!((y1 - x1).abs() < 1e-5, "{case}: x(1) = {y1} against {x1}");
            assert!((y1 - (c + 1.0)).abs() > 3e-4, "{case}: passed through");
            let h_on = steps.iter().find(|(t, _)| *t == on.t).map(|s| s.1);
            if matches!(method, Method::Bdf(_)) && rtol == 1e-6 {
                // The case the module docs describe: a step over the whole dip.
                assert!(
                    h_on.is_some_and(|h| h > dip),
                    "{case}: {h_on:?} against {dip}"
                );
            }
        }
    }
}

impl std::fmt::Debug for Log {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Log")
            .field("events", &self.events)
            .field("peaks", &self.peaks)
            .finish_non_exhaustive()
    }
}

/// Stepping by hand and `advance_to` restart at events as a run does (the same events to
/// within the runs' difference of steps), `t_stop` holds, and after a restart the solution
/// is known on the step that crossed, up to the restart, until the next step.
#[test]
fn steps_and_advance_to_restart_at_events_too() {
    let (expected, _, _) = drop_expected();
    for method in [Method::radau5(), Method::bdf()] {
        let new = |t_stop| {
            let model = common::contact(G, 0.0, 0.0, DROP_WC2, 1.0, 0.0);
            let options = Options {
                t_stop,
                ..drop_options(method, 1e-10)
            };
            Integrator::new(model, 0.0, options).expect("new")
        };
        let mut by_steps = new(None);
        let mut checked = false;
        let mut previous = 0.0;
        while by_steps.step(2.0).expect("step") < 2.0 {
            let t = by_steps.t();
            let before = std::mem::replace(&mut previous, t);
            if !checked && by_steps.events().len() == 1 {
                assert_eq!(t, by_steps.events()[0].t, "restarted at the onset");
                let (mut y, mut yp) = ([0.0; 2], [0.0; 2]);
                by_steps
                    .interpolate(t, &mut y, &mut yp)
                    .expect("at the restart");
                assert!(y[0] <= 0.0 && yp[0] < 0.0, "{y:?} {yp:?}");
                // The step that crossed keeps its interpolant up to the restart: still
                // clear of the contact (x > 0) inside it, unknown before its start.
                by_steps
                    .interpolate(0.5 * (before + t), &mut y, &mut yp)
                    .expect("inside the step that crossed");
                assert!(y[0] > 0.0 && yp[0] < 0.0, "{y:?} {yp:?}");
                let err = by_steps
                    .interpolate(before - 1e-9, &mut y, &mut yp)
                    .unwrap_err();
                assert!(err.to_string().contains("outside the last step"), "{err}");
                checked = true;
            }
        }
        assert!(checked);
        // A t_stop just past the onset: the restart's first step stops there.
        let t_stop = expected[0] + 1e-5;
        let mut stopped = new(Some(t_stop));
        stopped.advance_to(t_stop).expect("advance");
        assert!(
            stopped.t() <= t_stop && stopped.t() > t_stop - 1e-12,
            "{method:?}"
        );
        assert_eq!(stopped.events().len(), 1, "{method:?}");
        let mut advanced = new(Some(2.0));
        advanced.advance_to(2.0).expect("advance");
        let t = advanced.t();
        assert!(t <= 2.0 && t > 2.0 - 1e-12, "{method:?}: t_stop, {t}");
        for integrator in [&by_steps, &advanced] {
            let events = integrator.events();
            assert_eq!(events.len(), 4, "{method:?}: {events:?}");
            assert_eq!(integrator.stats().restarts, 4);
            for (e, t) in events.iter().zip(expected) {
                let bound = if e.t < 1.0 { 1e-8 } else { 1e-7 };
                assert!((e.t - t).abs() < bound, "{method:?}: {} against {t}", e.t);
            }
        }
    }
}

const CHATTER_FROM: f64 = 1e-4;
const CHATTER_TOLERANCE: f64 = 1e-6;

/// −1 before 0.1 ms, then −cos(π (t − 0.1 ms)/δ) with δ half the event tolerance: a root
/// that changes sign again every δ, faster than the tolerance resolves.
fn chatter(_p: &[f64], t: f64, _y: &[f64], _yp: &[f64], out: &mut [f64]) {
    let delta = 0.5 * CHATTER_TOLERANCE;
    out[0] = if t < CHATTER_FROM {
        -1.0
    } else {
        -(PI * (t - CHATTER_FROM) / delta).cos()
    };
}

/// A root that changes sign again as soon as the integration restarts would restart it at
/// times a tolerance apart for ever; the run stops with `EventsStalled` after
/// `MAX_STALLED_RESTARTS` of them in a row (measured: 10 restarts, 11 events for BDF and
/// 18 for Radau IIA, by t = 0.1053 ms and 0.1090 ms).
#[test]
fn restarts_that_do_not_advance_stop_the_run() {
    for method in [Method::radau5(), Method::bdf()] {
        let model = common::oscillator().roots(1, chatter);
        let options = Options {
            method,
            event_tolerance: CHATTER_TOLERANCE,
            ..Options::default()
        };
        let mut integrator = Integrator::new(model, 0.0, options).expect("new");
        let mut sol = Solution::default();
        let err = integrator.run(&[0.0, 1.0], &mut sol, None).unwrap_err();
        let IntegrateError::EventsStalled {
            t,
            root,
            restarts,
            width,
            ..
        } = err
        else {
            panic!("{method:?}: {err}");
        };
        assert_eq!((root, restarts), (0, MAX_STALLED_RESTARTS), "{method:?}");
        assert_eq!(width, STALL_WIDTH * CHATTER_TOLERANCE);
        assert!(
            t > CHATTER_FROM && t < CHATTER_FROM + 1e-5,
            "{method:?}: {t}"
        );
        assert_eq!(
            integrator.stats().restarts,
            MAX_STALLED_RESTARTS,
            "{method:?}"
        );
        assert!(err.to_string().contains("`root 0`"), "{err}");
        // The rows before it are kept.
        assert_eq!(sol.t, [0.0]);
    }
}
