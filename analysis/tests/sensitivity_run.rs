//! The sensitivity function [`sensitivity`] against a sine injected at a bearing's control
//! input in a time-domain run of the nonlinear model (issue 22's validation: "the sensitivity
//! function against a sine injected at the control input in a time-domain run at a few
//! frequencies"), on the SDOF bearing and on one radial axis of the maglev pump.
//!
//! # The injection
//!
//! Every bearing has an algebraic unknown, its control signal u (the amplifier's input), whose
//! row is u − y_c = 0 (y_c the controller's output). `sensitivity` defines the injection there:
//! a disturbance d makes the row u − y_c − d = 0, so that in the linearised DAE the input's
//! column −∂F/∂d is the unit vector of u's row, and S = u/d is read back from u. [`Injected`]
//! does exactly that in the nonlinear model: it subtracts d(t) = A sin ωt from the residual of
//! u's row (nothing else changes, and since d depends on t alone, neither does the Jacobian).
//! In steady state the linear model gives
//!
//! ```text
//! u(t) = u₀ + Im(S(iω) A e^{iωt}) = u₀ + A (Re S sin ωt + Im S cos ωt),
//! ```
//!
//! u₀ the operating point's control signal (the weight the loop carries). u is sampled N = 64
//! times per period at t_k over R = 20 whole periods after the run has settled, and
//!
//! ```text
//! a = (2/NR) Σ u(t_k) cos ωt_k = A Im S,   b = (2/NR) Σ u(t_k) sin ωt_k = A Re S,
//! S_run = (b + i a)/A,
//! ```
//!
//! exactly, for uniform samples over whole periods: the constant u₀ and the harmonics of ω that
//! the nonlinearity makes are orthogonal to cos ωt and sin ωt over them (the convention of
//! `time_domain.rs`). The run starts at the operating point ([`OperatingPoint::find`], its ỹ in
//! co-rotating unknowns: the run's model is the same [`CoRotating`] wrapper of the model, made
//! from its initial values as the operating point's is) with d(0) = 0. (The pump's operating
//! point holds its rotor at speed with a drive torque of 2.2e-6 N m against the drag of its
//! shaft's material damping; the run has no drive, so its rates start at the consistent ones,
//! [`common::consistent_rates`]: the spin slows at about τ/I_p = 2.2e-6/0.066 = 3.4e-5 rad/s²,
//! and over a run of 4 s changes by less than 1e-6 of its 314 rad/s.)
//!
//! # What limits the agreement
//!
//! - The transient: the sine's start excites every mode, Σ c_m e^{λ_m t}. The run settles
//!   until the slowest mode (σ_min, the slowest decay rate of the linear modes but the free
//!   spin's) is down to a `leftover` of its start, for ln(1/leftover)/σ_min: on the SDOF bearing
//!   (σ_min = 17.86 /s, a real controller mode) to 1e-8, 1.03 s; on the pump (2.69 /s, the
//!   casing's 8.24 Hz mode on its mounts) to 1e-4, 3.4 s, every other mode being down to 1e-8
//!   or less by then (the next, 11.42 Hz, decays at 6.08 /s). What is left of a mode leaks into
//!   the coefficients over whole periods only in proportion to 2/(|λ_m − iω| R T), T = 2π/ω:
//!   0.027 for the pump's casing mode at 20 Hz, the nearest case, 0.015 for the SDOF's real mode
//!   at 10 Hz. The estimates from the window's two halves are printed alongside the whole's; with
//!   the SDOF's run settled to 1e-4 only (0.52 s), its first half was off by 1.7e-7 at 10 Hz, the
//!   second by 5e-10.
//! - The model's nonlinearity. The SDOF bearing has Table 1's linear law (Eq. 11, f = k_i i +
//!   k_x x) on a prismatic joint: the model is linear, and nothing of this kind is left. The
//!   pump's bearings have the nonlinear law of Eq. 10, f = k (I₀ + i)²/(δ₀ − x)² less
//!   k (I₀ − i)²/(δ₀ + x)²: about the operating point (the weight's current, the sag) its quadratic terms
//!   make a constant and the second harmonic, and the fundamental is changed at second order in
//!   the amplitude, by about (δi/I₀)² + (δx/δ₀)². At A = 1 mV the front bearing's current swings
//!   by at most A_a |S| A ≈ 4 × 2.4 × 1e-3 = 0.0096 A against I₀ = 3.35 A: (δi/I₀)² ≈ 8e-6.
//!   Measured at the peak, the difference from S was 6.8e-7 at 1 mV, 1.02e-5 at 4 mV and 1.63e-4
//!   at 16 mV: sixteen times for four times the amplitude, the nonlinearity's second order.
//! - The integrator: Radau IIA maps the tolerances as RADAU5 does (rtol' = 0.1 rtol^{2/3},
//!   atol' = atol rtol'/rtol), so that the absolute tolerance decides for the small motions
//!   here: positions of 1e-16 m (the SDOF bearing's) and 1e-14 m (the pump's) against gaps
//!   that swing by nanometres to a tenth of a micrometre, rates 1000 times those (motions at about 1000 rad/s). On the SDOF
//!   bearing, rtol 1e-9 with atol 1e-13 left differences of 1e-7 to 3e-6, rtol 1e-8 with atol
//!   1e-15 6e-9 to 3e-8; and since atol' grows as rtol^{−1/3}, a tighter rtol alone loosens
//!   them (rtol 1e-11 with atol 1e-13: 1.5e-5 at 250 Hz).
//!
//! Measured (|S_run − S|/|S|, which bounds the relative error of the amplitude and, in radians,
//! of the phase): the SDOF bearing's 2.8e-10 at 10 Hz, 1.6e-9 at 40 Hz, 9.8e-10 at its peak
//! (76.97 Hz, |S| = 1.907) and 1.9e-9 at 250 Hz; the pump's front vertical axis 2.6e-8 at 20 Hz,
//! 6.8e-7 at its peak (141.59 Hz, |S| = 2.396) and 2.0e-7 at 300 Hz. Asked: 1e-7 on the SDOF
//! bearing (a linear model: what is left is the integrator's) and 1e-5 on the pump (the
//! nonlinearity's estimate, with a margin over what it measures), both well inside the issue's
//! 1e-3. A sign of the injection other than `sensitivity`'s would measure −S, a difference
//! of 2.
//!
//! In a debug build: the SDOF test 1 s; the pump's 6 s (20 Hz: 3726 steps), 18 s (the peak:
//! 16837 steps, 15 s of them integrating 3.55 s) and 18 s (300 Hz: 19782 steps).

mod common;

use mbd_analysis::sensitivity::sensitivity;
use mbd_analysis::{Complex, OperatingPoint, Reduction, modes};
use mbd_runtime::{CoRotating, Integrator, Method, Model, Options, Solution, Tolerance};

/// A model with the disturbance d(t) = `amplitude` sin(`omega` t) injected at the row `row` of a
/// bearing's control signal (module docs): the row u − y_c becomes u − y_c − d. Everything
/// else is the wrapped model's.
struct Injected<M: Model> {
    inner: M,
    row: usize,
    amplitude: f64,
    omega: f64,
}

impl<M: Model> Model for Injected<M> {
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        self.inner.residual(t, y, yp, r);
        r[self.row] -= self.amplitude * (self.omega * t).sin();
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], cj: f64, values: &mut [f64]) {
        self.inner.jacobian(t, y, yp, cj, values)
    }
    fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        jy: &mut [f64],
        jp: &mut [f64],
    ) -> bool {
        self.inner.jacobian_parts(t, y, yp, jy, jp)
    }
    common::forward_all_but_equations!(inner);
}

/// The text of reference model `name` (`generated/models/NAME.mbd`).
fn reference(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../generated/models/{name}.mbd",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The SDOF bearing (`sdof_amb.mbd`) without its shaker: the three-tone force of Eq. 21 is a
/// load the linear S leaves out, and in the run it would add its tones to u.
fn sdof() -> String {
    let text = reference("sdof_amb");
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("force shaker on rotor"))
        .collect();
    assert_eq!(kept.len() + 1, text.lines().count(), "the shaker's line");
    kept.join("\n")
}

/// A model from its text, interpreted, its unbalances off (they are no part of S).
fn model(text: &str) -> Box<dyn Model> {
    let mut m = common::interpreted(text);
    m.switch_unbalances(false);
    m
}

/// What one frequency gives: S from the run and from [`sensitivity`].
struct Measured {
    run: Complex,
    linear: Complex,
    /// S_run from the first and the second half of the window.
    halves: [Complex; 2],
}

impl Measured {
    /// |S_run − S|/|S|: it bounds the relative difference of the amplitudes and (in radians)
    /// that of the phases.
    fn difference(&self) -> f64 {
        (self.run - self.linear).norm() / self.linear.norm()
    }
}

/// A bearing's loop in a model, and its linear side.
struct Loop {
    /// The model's text.
    text: String,
    /// The bearing's name.
    bearing: String,
    /// The model's operating point and its reduction.
    op: OperatingPoint<Box<dyn Model>>,
    reduction: Reduction,
    /// The row (and unknown) of the bearing's control signal.
    row: usize,
    /// The slowest decay rate of the modes that are not free motions, 1/s.
    slowest: f64,
    /// The peak of |S| on `mbd sensitivity`'s default grid (400 frequencies from 1 to 2000 Hz,
    /// on a log scale) and its frequency, Hz.
    peak: (f64, f64),
}

/// How long a run settles and how it is integrated (module docs).
struct Run {
    /// What is left of the slowest mode's transient when the measurement starts: the run
    /// settles for ln(1/`leftover`)/σ_min.
    leftover: f64,
    /// Radau IIA's relative tolerance.
    rtol: f64,
    /// Its absolute tolerance of positions (of rates, 1000 times it).
    atol: f64,
}

impl Loop {
    /// The loop of bearing `bearing` of the model `text`, linearised at its operating point.
    fn new(text: String, bearing: &str) -> Loop {
        let op = OperatingPoint::find(model(&text)).unwrap();
        let reduction = Reduction::new(&op).unwrap();
        let d = op.model.description().unwrap();
        let id = d.bearing(bearing).unwrap();
        let row = d.bearings[id.index()].control;
        assert_eq!(op.model.unknown_names()[row], format!("{bearing}.control"));
        let slowest = modes(&op, &reduction)
            .unwrap()
            .iter()
            .filter(|m| !m.free)
            .map(|m| -m.eigenvalue.re)
            .fold(f64::INFINITY, f64::min);
        let grid: Vec<f64> = (0..400)
            .map(|i| (i as f64 * 2000f64.ln() / 399.0).exp())
            .collect();
        let peak = sensitivity(&op, &reduction, id, &grid).unwrap().peak;
        eprintln!(
            "{bearing}: slowest decay {slowest:.4} /s, peak |S| {:.4} at {:.3} Hz",
            peak.0, peak.1
        );
        Loop {
            text,
            bearing: bearing.into(),
            op,
            reduction,
            row,
            slowest,
            peak,
        }
    }

    /// S at `hz` from a run with A = `amplitude` injected at the bearing (module docs), started
    /// at the operating point and measured once the slowest mode is down to `run.leftover`.
    fn measure(&self, hz: f64, amplitude: f64, run: &Run) -> Measured {
        let (op, row) = (&self.op, self.row);
        let id = op
            .model
            .description()
            .unwrap()
            .bearing(&self.bearing)
            .unwrap();
        let linear = sensitivity(op, &self.reduction, id, &[hz]).unwrap().values[0];
        let omega = std::f64::consts::TAU * hz;
        let injected = Injected {
            inner: model(&self.text),
            row,
            amplitude,
            omega,
        };
        // The operating point's co-rotating unknowns: the same spins, from the initial values.
        let model = CoRotating::described(injected, None).unwrap();
        assert_eq!(model.unknown_names(), op.model.unknown_names());
        let options = Options {
            method: Method::radau5(),
            atol: Tolerance::with_rates(&model, run.atol, run.atol * 1e3),
            max_steps: 5_000_000,
            ..Options::with_tolerances(run.rtol, run.atol)
        };
        let (per, periods) = (64, 20);
        let settled = ((1.0 / run.leftover).ln() / self.slowest * hz).ceil() as usize;
        let times: Vec<f64> = (0..per * periods)
            .map(|k| (settled * per + k) as f64 / (per as f64 * hz))
            .collect();
        let rates = common::consistent_rates(&model, 0.0, &op.y);
        let begun = std::time::Instant::now();
        let mut integrator =
            Integrator::with_initial_values(model, 0.0, &op.y, &rates, options).unwrap();
        let mut solution = Solution::new();
        integrator.run(&times, &mut solution, None).unwrap();
        let coefficient = |samples: std::ops::Range<usize>| {
            let n = samples.len() as f64;
            let (mut a, mut b) = (0.0, 0.0);
            for k in samples {
                let (t, u) = (solution.t[k], solution.y[k][row]);
                a += 2.0 / n * u * (omega * t).cos();
                b += 2.0 / n * u * (omega * t).sin();
            }
            Complex::new(b, a) / amplitude
        };
        let half = per * periods / 2;
        let measured = Measured {
            run: coefficient(0..2 * half),
            linear,
            halves: [coefficient(0..half), coefficient(half..2 * half)],
        };
        let relative = |s: Complex| (s - linear).norm() / linear.norm();
        eprintln!(
            "{} at {hz:.4} Hz, A = {amplitude:e}: S {:.9} arg {:+.9} (run, settled {:.2} s) \
             against {:.9} arg {:+.9} (linear): amplitude {:+.1e}, phase {:+.1e} rad, \
             difference {:.2e} (halves {:.2e}, {:.2e}); {} steps, {:.1} s",
            self.bearing,
            measured.run.norm(),
            measured.run.arg(),
            times[0],
            linear.norm(),
            linear.arg(),
            measured.run.norm() / linear.norm() - 1.0,
            (measured.run / linear).arg(),
            measured.difference(),
            relative(measured.halves[0]),
            relative(measured.halves[1]),
            integrator.stats().steps,
            begun.elapsed().as_secs_f64()
        );
        measured
    }
}

/// The SDOF bearing's S from a run is `sensitivity`'s at 10 and 40 Hz (below its peak), at its
/// peak (77 Hz, |S| = 1.907, ISO zone A) and at 250 Hz (above it), to 1e-7 (module docs; the
/// model is linear, so A = 1 mV is as good as any).
#[test]
fn the_sdof_bearings_sensitivity_is_what_a_run_with_a_sine_at_its_control_input_shows() {
    let lp = Loop::new(sdof(), "amb");
    // A real mode of the controller, the slowest.
    assert!((lp.slowest - 17.86).abs() < 0.01, "{}", lp.slowest);
    let run = Run {
        leftover: 1e-8,
        rtol: 1e-10,
        atol: 1e-16,
    };
    for hz in [10.0, 40.0, lp.peak.1, 250.0] {
        let m = lp.measure(hz, 1e-3, &run);
        assert!(m.difference() < 1e-7, "{hz} Hz: {}", m.difference());
    }
}

/// The pump's front vertical bearing axis at 3000 rpm (its text's defaults, the fixed deck, the
/// unbalances off): S at `hz` from a run with A = 1 mV against `sensitivity`'s, to 1e-5 (module
/// docs), at its peak for `None`.
fn pump_at(hz: Option<f64>) {
    let lp = Loop::new(reference("maglev_pump"), "amb_front_z");
    // The casing's first mode on its mounts, 8.24 Hz, ζ = 0.052.
    assert!((lp.slowest - 2.69).abs() < 0.01, "{}", lp.slowest);
    let run = Run {
        leftover: 1e-4,
        rtol: 1e-9,
        atol: 1e-14,
    };
    let hz = hz.unwrap_or(lp.peak.1);
    let m = lp.measure(hz, 1e-3, &run);
    assert!(m.difference() < 1e-5, "{hz} Hz: {}", m.difference());
}
/// Below the pump's peak: 20 Hz, above its casing's modes (|S| = 0.349).
#[test]
fn the_pumps_sensitivity_below_its_peak_is_what_a_run_shows() {
    pump_at(Some(20.0));
}

/// At the peak of the pump's front vertical loop, 141.6 Hz (|S| = 2.396).
#[test]
fn the_pumps_sensitivity_at_its_peak_is_what_a_run_shows() {
    pump_at(None);
}

/// Above the peak: 300 Hz (|S| = 1.110).
#[test]
fn the_pumps_sensitivity_above_its_peak_is_what_a_run_shows() {
    pump_at(Some(300.0));
}
