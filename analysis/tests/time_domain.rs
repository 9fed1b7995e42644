//! The linear analyses against the nonlinear model integrated in time (issue 22's validation):
//! the synchronous response [`response`] against the steady orbit a run settles into, each
//! expected value with its derivation and what limits the agreement beside it.
//!
//! The steady orbit is measured by the Fourier coefficients of one output over whole
//! revolutions at the end of a run: sampled N times per revolution at t_k over R revolutions,
//!
//! ```text
//! a = (2/NR) Σ y(t_k) cos Ωt_k,   b = (2/NR) Σ y(t_k) sin Ωt_k,   ŷ = a − i b,
//! ```
//!
//! so that y ≈ a cos Ωt + b sin Ωt = Re(ŷ e^{iΩt}) = |ŷ| cos(Ωt + arg ŷ), the convention of
//! [`response`] (t = 0 where each unbalance points at its `phase`, as in the run). Over whole
//! revolutions uniform samples make the harmonics of Ω and a constant orthogonal to cos and sin
//! exactly; what is left of the transient (a decaying oscillation at a mode's frequency) leaks
//! into ŷ in proportion to its amplitude there.

mod common;

use mbd_analysis::unbalance::{load, response};
use mbd_analysis::{Complex, OperatingPoint, Reduction, modes};
use mbd_runtime::{
    CoRotating, Integrator, Method, Model, Options, RadauOptions, Solution, Tolerance,
};

/// A model from its text, interpreted.
fn model(text: &str) -> Box<dyn Model> {
    common::interpreted(text)
}

/// The model of `text` at `speed` rpm (its param `speed`).
fn at_speed(text: &str, rpm: f64) -> Box<dyn Model> {
    let mut m = model(text);
    m.set_params(&[("speed", rpm)]).unwrap();
    m
}

/// The linear synchronous response ŷ of every output of `text` at `rpm`, and the slowest
/// decay rate −Re λ of its modes that are not free motions (1/s).
fn linear(text: &str, rpm: f64) -> (Vec<Complex>, f64) {
    let mut m = at_speed(text, rpm);
    assert!(m.switch_unbalances(false));
    let mut op = OperatingPoint::find(m).unwrap();
    let r = Reduction::new(&op).unwrap();
    let q = load(&mut op).unwrap();
    let y = response(&op, &q).unwrap();
    let slowest = modes(&op, &r)
        .unwrap()
        .iter()
        .filter(|m| !m.free)
        .map(|m| -m.eigenvalue.re)
        .fold(f64::INFINITY, f64::min);
    (y, slowest)
}

/// The steady synchronous amplitude ŷ (module docs) of output `output` of `text` at `rpm`,
/// integrated from its initial values (at rest but for the spin, unbalances on) with Radau
/// IIA in co-rotating unknowns to `settle` s, then sampled 64 times per revolution over
/// `revolutions`. Positions are held to `atol`, velocities to `atol` times the spin rate
/// (a velocity error δv in a motion at Ω moves its position by δv/Ω).
fn steady(text: &str, rpm: f64, output: usize, settle: f64, revolutions: usize) -> Complex {
    let omega = rpm * std::f64::consts::PI / 30.0;
    let m = CoRotating::described(at_speed(text, rpm), None).unwrap();
    let atol = 1e-12;
    let options = Options {
        method: Method::Radau5(RadauOptions::default()),
        atol: Tolerance::with_rates(&m, atol, atol * omega),
        ..Options::with_tolerances(1e-8, atol)
    };
    let per = 64;
    let period = 2.0 * std::f64::consts::PI / omega;
    let times: Vec<f64> = (0..per * revolutions)
        .map(|k| settle + k as f64 * period / per as f64)
        .collect();
    let mut solution = Solution::new();
    let mut integrator = Integrator::new(m, 0.0, options).unwrap();
    integrator.run(&times, &mut solution, None).unwrap();
    let y = solution.output(output);
    let n = y.len() as f64;
    let (mut a, mut b) = (0.0, 0.0);
    for (t, y) in solution.t.iter().zip(&y) {
        a += 2.0 / n * y * (omega * t).cos();
        b += 2.0 / n * y * (omega * t).sin();
    }
    Complex::new(a, -b)
}

/// The relative difference |ŷ_t − ŷ_l|/|ŷ_l| of a measured and a linear amplitude: it bounds
/// both the amplitudes' relative difference and (for small values) the phase difference in
/// radians.
fn difference(measured: Complex, linear: Complex) -> f64 {
    (measured - linear).norm() / linear.norm()
}

// The rigid rotor of `tests/unbalance.rs`: 10 kg on two isotropic supports (k = 1e6 N/m,
// c = 200 N s/m each, at x = ±0.2 m), an unbalance U = 1e-4 kg m at its centre, no gravity.
// Linear: a circle of radius U Ω²/|2k − mΩ² + 2icΩ| (1.13e-4 m at the peak near 4270 rpm,
// 9.7e-6 m at 3000 rpm, 2.2e-5 m at 6000 rpm).
use common::UNBALANCED_ROTOR as ROTOR;

/// The rigid rotor's steady orbit from a run is its linear synchronous response, in amplitude
/// and phase, to 1 % (issue 22's criterion; measured: |ŷ_run − ŷ_lin|/|ŷ_lin| = 6e-8..9e-8 at
/// 3000, 4270 and 6000 rpm, so the assert asks for 1e-4).
///
/// The run starts at rest at the spin; the force's step excites the cylindrical mode
/// (σ = 2c/(2m) = 20 /s) and the conical one (σ = 2ca²/(2I_d) = 80 /s): after
/// 1.2 s the transient is e^{−24} ≈ 4e-11 of its start, below the integrator's tolerance.
/// What limits the agreement: the integrator's error (rtol 1e-8, atol 1e-12 m against an
/// orbit of 1e-5 m), and the model's nonlinearity: the bushings are linear springs between
/// markers, and the orbit translates the rotor without tilting it, so what is nonlinear is of
/// the order of (orbit/length)² ≈ (1e-4/0.2)² = 2.5e-7.
#[test]
fn a_rigid_rotors_steady_orbit_is_its_linear_unbalance_response() {
    for rpm in [3000.0, 4270.0, 6000.0] {
        let (linear, slowest) = linear(ROTOR, rpm);
        // σ = 20 /s, the cylindrical mode's 2c/(2m).
        assert!((slowest - 20.0).abs() < 1e-6 * 20.0, "{slowest}");
        for (output, expected) in linear.iter().enumerate() {
            let measured = steady(ROTOR, rpm, output, 1.2, 10);
            let d = difference(measured, *expected);
            eprintln!(
                "rigid rotor at {rpm} rpm, output {output}: |ŷ| {:.6e} m arg {:.6} rad (run) \
                 against {:.6e} m arg {:.6} rad (linear): difference {d:.2e}",
                measured.norm(),
                measured.arg(),
                expected.norm(),
                expected.arg()
            );
            assert!(d < 1e-4, "at {rpm} rpm, output {output}: {d}");
        }
    }
}

/// A flexible rotor: the Jeffcott rotor of `tests/closed_forms.rs` with a steel shaft (1 m,
/// 20 mm, four elements: 2.45 kg against the 10 kg disk at its middle) on damped mounts at its
/// ends (k = 1e5 N/m, c = 1000 N s/m each) instead of pin joints, a light Rayleigh damping of
/// the steel (1e-5 s, so that no torsional or bending mode rings on undamped), and an
/// unbalance of 1e-5 kg m on the disk. The shaft's central stiffness 48EI/L³ = 7.9e4 N/m in
/// series with the mounts' 2e5 N/m puts the first bending mode near √(5.7e4/11) ≈ 72 rad/s
/// (about 690 rpm), the mounts moving about a quarter of the disk's orbit.
const FLEXIBLE: &str = "
model flexible
param speed = 600 { unit = \"rpm\" }
gravity [0, 0, 0]
material steel { E = 2.1e11, G = 8.1e10, rho = 7800 }
shaft rotor {
  material = steel
  start    = [0, 0, 0]
  axis     = [1, 0, 0]
  section { length = 0.5, diameter = 0.02, elements = 2 }
  section { length = 0.5, diameter = 0.02, elements = 2 }
  disk wheel @ 0.5 { mass = 10, ip = 0.02, id = 0.01 }
  damping = 1e-5
  spin    = speed * 2*pi/60
}
mount left = bushing(rotor @ 0, ground @ [0, 0, 0]) { stiffness = [1e5, 1e5, 1e5], damping = [1000, 1000, 1000] }
mount right = bushing(rotor @ 1, ground @ [1, 0, 0]) { stiffness = [1e5, 1e5, 1e5], damping = [1000, 1000, 1000] }
unbalance u on wheel { amount = 1e-5 }
output wheel_y = position(wheel).y
output wheel_z = position(wheel).z
";

/// The flexible rotor's steady orbit from a run is its linear unbalance response to 1 %, below,
/// near and above its first bending mode. The run lasts 12/σ (σ the slowest decay rate of the
/// linear model's modes, e^{−12} ≈ 6e-6 of the start transient left) and is measured over its
/// last ten revolutions (measured: σ = 6.25 /s, runs of 1.9 s, differences 0.8e-6..1.9e-6 at
/// 400, 690 and 1200 rpm, so the assert asks for 1e-4, inside issue 22's 1 %). What limits the agreement: the transient left and the integrator's
/// tolerance (rtol 1e-8, atol 1e-12 m against orbits of 1e-6..1e-5 m); the model's own
/// nonlinearity (the beams' and mounts' finite rotations, the unbalance's force from the
/// node's current spin rate, which its whirl modulates) is of the order of the orbit's slope
/// squared, (1e-5/0.5)² = 4e-10.
#[test]
fn a_flexible_rotors_steady_orbit_is_its_linear_unbalance_response() {
    for rpm in [400.0, 690.0, 1200.0] {
        let (linear, slowest) = linear(FLEXIBLE, rpm);
        let settle = 12.0 / slowest;
        eprintln!("flexible rotor at {rpm} rpm: slowest decay {slowest:.3} /s, run {settle:.2} s");
        for (output, expected) in linear.iter().enumerate() {
            let measured = steady(FLEXIBLE, rpm, output, settle, 10);
            let d = difference(measured, *expected);
            eprintln!(
                "flexible rotor at {rpm} rpm, output {output}: |ŷ| {:.6e} m arg {:.6} rad (run) \
                 against {:.6e} m arg {:.6} rad (linear): difference {d:.2e}",
                measured.norm(),
                measured.arg(),
                expected.norm(),
                expected.arg()
            );
            assert!(d < 1e-4, "at {rpm} rpm, output {output}: {d}");
        }
    }
}

/// The maglev pump (`generated/models/maglev_pump.mbd`), interpreted, at its text's defaults:
/// 3000 rpm on the fixed deck.
fn pump() -> Box<dyn Model> {
    model(common::PUMP)
}

/// `y` less its least-squares line over `t`.
fn detrended(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sty, mut stt) = (0.0, 0.0);
    for (t, y) in t.iter().zip(y) {
        sty += (t - mt) * (y - my);
        stt += (t - mt) * (t - mt);
    }
    let slope = sty / stt;
    t.iter()
        .zip(y)
        .map(|(t, y)| y - my - slope * (t - mt))
        .collect()
}

/// The Hann-windowed spectrum of `y` sampled every `dt` at frequency `f` (Hz), scaled so that
/// a line A cos(2πf t + φ) gives A e^{iφ} at its frequency: Y(f) = 2 Σ w_k y_k e^{−2πi f t_k}
/// / Σ w_k, with w_k = sin²(πk/(N − 1)). The window's sidelobes fall as 1/Δf³, so the start
/// transient's slow modes (millimetres at 8–19 Hz) do not leak into the 1× line (micrometres
/// at 50 Hz); its main lobe is 4/T wide (T the window), which sets the resolution.
fn spectrum(t: &[f64], y: &[f64], f: f64) -> Complex {
    let n = y.len();
    let (mut sum, mut weights) = (Complex::new(0.0, 0.0), 0.0);
    for (k, (t, y)) in t.iter().zip(y).enumerate() {
        let w = (std::f64::consts::PI * k as f64 / (n - 1) as f64)
            .sin()
            .powi(2);
        let phase = -2.0 * std::f64::consts::PI * f * t;
        sum += Complex::new(phase.cos(), phase.sin()) * (w * y);
        weights += w;
    }
    sum * (2.0 / weights)
}

/// The pump's time-domain run shows its linear unbalance response.
///
/// The pump starts from its initial values at 3000 rpm with its unbalances on. Over the window
/// 0.25..4.25 s, the Hann spectrum of `casing_z` and `front_z` (the front AMB's gap in z) at
/// the 1× line Y(50 Hz) is `response`'s ŷ to 1 % (measured: casing_z 2.6094e-6 m against
/// 2.6094e-6 m, difference 1.6e-4; front_z 3.5563e-6 against 3.5553e-6 m, 3.9e-4); a Hann
/// window's line response is flat to 1e-3 within 0.05 bins, so what is left is the slow modes'
/// sidelobes, the transient's and the integrator's error (rtol 1e-6, atol 1e-9 m). (The
/// casing-on-mount modes, 8.24 to 27.47 Hz, do not show in this run: the switch-on leaves no
/// transient above 1e-7 m in these outputs; `pump_modes.rs` knocks the casing and fits its
/// ring-down to them.)
///
/// 4.25 s simulated with Radau IIA in co-rotating unknowns: 4204 steps, 13 s of integration
/// and 38 s in all in a debug build.
#[test]
fn the_pumps_run_shows_its_linear_unbalance_response() {
    let rpm = 3000.0;
    let (start, end, dt): (f64, f64, f64) = (0.25, 4.25, 1e-3);
    // The linear side.
    let mut m = pump();
    assert!(m.switch_unbalances(false));
    let mut op = OperatingPoint::find(m).unwrap();
    let r = Reduction::new(&op).unwrap();
    let found = modes(&op, &r).unwrap();
    let q = load(&mut op).unwrap();
    let linear = response(&op, &q).unwrap();
    let names = op.model.inner().output_names();
    let index = |name: &str| names.iter().position(|n| n == name).unwrap();
    for mode in found.iter().filter(|m| !m.free && m.hz() < 60.0) {
        eprintln!(
            "mode {:.3} Hz, ζ {:.4}, {}",
            mode.hz(),
            mode.damping_ratio,
            mode.dominant
        );
    }
    // The run.
    let m = CoRotating::described(pump(), None).unwrap();
    let atol = 1e-9;
    let options = Options {
        method: Method::Radau5(RadauOptions {
            jacobian_reuse: 0.1,
            keep_step: [0.9, 2.0],
            costs: None,
        }),
        atol: Tolerance::with_rates(&m, atol, atol * 52.0),
        ..Options::with_tolerances(1e-6, atol)
    };
    let n = ((end - start) / dt).round() as usize;
    let times: Vec<f64> = (0..n).map(|k| start + k as f64 * dt).collect();
    let mut solution = Solution::new();
    let begun = std::time::Instant::now();
    let mut integrator = Integrator::new(m, 0.0, options).unwrap();
    integrator.run(&times, &mut solution, None).unwrap();
    eprintln!(
        "{:.1} s simulated in {:.1} s, {} steps",
        end,
        begun.elapsed().as_secs_f64(),
        integrator.stats().steps
    );
    for name in ["casing_z", "front_z"] {
        let i = index(name);
        // Less its mean and its trend (the sag and the PID's slow real modes): their Hann
        // sidelobes would stand as ripples a bin apart above the weaker modes' lines.
        let y = detrended(&solution.t, &solution.output(i));
        let line = spectrum(&solution.t, &y, rpm / 60.0);
        let d = difference(line, linear[i]);
        eprintln!(
            "{name}: 1x line {:.4e} arg {:.4} (run) against {:.4e} arg {:.4} (linear): \
             difference {d:.2e}",
            line.norm(),
            line.arg(),
            linear[i].norm(),
            linear[i].arg()
        );
        assert!(d < 0.01, "{name}: {d}");
    }
}
