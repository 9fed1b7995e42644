//! The faults and limits of a magnetic bearing's loop (its fields `power_loss`,
//! `coil_time_constant`, `max_current`, `sensor_failure`) in runs of a levitated rotor on one
//! axis, through the interpreter, against closed forms: the free fall after a power loss, the
//! coil currents' exponential decay, the force of a saturated coil pair, the controller's
//! free response after the sensor's signal is lost; the faults' root functions located where
//! they switch, and a fault time moved by a param set at run time.

use mbd_runtime::{Integrator, Model, Options, Solution};

/// A model interpreted from its tapes.
type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

fn interpreter(text: &str) -> Interpreter {
    let checked = mbd_compiler::check_source(&mbd_compiler::Source::new("faults.mbd", text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&checked).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

const G: f64 = 9.81;
const MASS: f64 = 50.0;
/// The nominal air gap δ₀, m.
const GAP: f64 = 0.5e-3;
/// The bias current I₀, A.
const BIAS: f64 = 5.0;
/// k_i = μ₀AN² I₀/δ₀² (Eq. 12), N/A.
const KI: f64 = 133.0;

/// μ₀AN² = k_i δ₀²/I₀.
fn mu0_a_n2() -> f64 {
    KI * GAP * GAP / BIAS
}

/// The static current that carries the weight, i₀ = −m g/k_i (F(0, 0) = −k_i i₀ = m g).
fn static_current() -> f64 {
    -MASS * G / KI
}

/// A 50 kg rotor on a vertical slide under gravity, levitated by one axis of a bearing with
/// the paper's PID loop (Eq. 13), its static current carrying the weight; `law` is "" (the
/// nonlinear law) or "law = linear, ", `faults` the bearing's extra fields, `extra` more
/// items. A param `t_fault` (0.02 s) is there for the faults to use.
fn levitated(law: &str, faults: &str, extra: &str) -> String {
    format!(
        "model levitated
param t_fault = 0.02 {{ unit = \"s\" }}
body rotor {{ mass = {MASS}, inertia = diag(1, 1, 1) }}
joint slide = prismatic(ground, rotor, axis = [0, 0, 1])
transfer pid = 0.25 + 5/(1 + 1.5915*s) + 0.001*s/(1 + 0.0016*s)
bearing amb = magnetic(rotor, ground, axis = [0, 0, 1]) {{
  sensor = 3.33e4, controller = pid, amplifier = 4
  {law}mu0_a_n2 = {mu}, bias_current = {BIAS}, air_gap = {GAP}, static_current = {i0}
  {faults}
}}
{extra}
output z = position(rotor).z
output vz = velocity(rotor).z
output i = current(amb)
output f = force(amb)
output g = gap(amb)
",
        mu = mu0_a_n2(),
        i0 = static_current(),
    )
}

/// Runs `m` to each of `times` with tight tolerances: the solution and the events found.
fn run(m: Interpreter, times: &[f64]) -> (Solution, Vec<mbd_runtime::Event>, Vec<String>) {
    let roots = m.root_names();
    let mut integrator = Integrator::new(m, 0.0, Options::with_tolerances(1e-10, 1e-13))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut solution = Solution::new();
    integrator
        .run(times, &mut solution, None)
        .unwrap_or_else(|e| panic!("{e}"));
    (solution, integrator.events().to_vec(), roots)
}

fn column(solution: &Solution, name: &str) -> Vec<f64> {
    let k = solution
        .output_names
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no output {name}"));
    solution.output(k)
}

/// The index of the output time `at` in `t`.
fn index_of(t: &[f64], at: f64) -> usize {
    t.iter()
        .position(|&x| x == at)
        .expect("T is an output time")
}

/// The current, force and gap outputs `i`, `f`, `g` and the index of the fault's time `at`,
/// where the loop carries a control current (so that what decays from it is seen).
fn at_fault(solution: &Solution, t: &[f64], at: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, usize) {
    let (i, f, x) = (
        column(solution, "i"),
        column(solution, "f"),
        column(solution, "g"),
    );
    let k_at = index_of(t, at);
    assert!(
        i[k_at].abs() > 1e-3,
        "a control current at the fault: {}",
        i[k_at]
    );
    (i, f, x, k_at)
}

/// Output times every 0.1 ms to `end`, with `at` among them.
fn times(end: f64, at: f64) -> Vec<f64> {
    let mut t: Vec<f64> = (0..=(end / 1e-4).round() as usize)
        .map(|k| k as f64 * 1e-4)
        .collect();
    t.push(at);
    t.sort_by(f64::total_cmp);
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    t
}

/// The event of root `name`, which must have been found once.
fn event(events: &[mbd_runtime::Event], roots: &[String], name: &str) -> mbd_runtime::Event {
    let k = roots
        .iter()
        .position(|r| r == name)
        .unwrap_or_else(|| panic!("no root {name} in {roots:?}"));
    let found: Vec<_> = events.iter().filter(|e| e.root == k).collect();
    assert_eq!(found.len(), 1, "{name}: events {events:?}");
    *found[0]
}

/// A push on the rotor that ends at 15 ms: two periods of 50 N at 100 Hz... and a half.
const PUSH: &str = "force push on rotor = [0, 0, 50 * sin(2*pi*100*t) * step(0.015 - t)]";

/// With τ = 0 the coil currents fall to zero at the power loss, and so does the force: from
/// then the rotor falls freely, z(t) = z(T) + v(T)(t − T) − g(t − T)²/2, until it would
/// leave the gap (δ₀ = 0.5 mm, some 10 ms of fall; 8 ms are checked). Before, it hangs at its
/// equilibrium (the static current carries the weight at z = 0) until a push sets it moving.
#[test]
fn after_a_power_loss_without_coil_lag_the_rotor_falls_freely() {
    let at = 0.02;
    let t = times(0.028, at);
    let (solution, events, roots) = run(
        interpreter(&levitated("", "power_loss = t_fault", PUSH)),
        &t,
    );
    let (z, vz, i, f) = (
        column(&solution, "z"),
        column(&solution, "vz"),
        column(&solution, "i"),
        column(&solution, "f"),
    );
    let k_at = index_of(&t, at);
    assert!(
        z[0] == 0.0 && (f[0] - MASS * G).abs() < 1e-9,
        "{} {}",
        z[0],
        f[0]
    );
    assert!(
        vz[k_at].abs() > 1e-4,
        "the rotor still moves at the fault: {}",
        vz[k_at]
    );
    let mut worst = 0.0_f64;
    for k in k_at + 1..t.len() {
        let s = t[k] - at;
        let free = z[k_at] + vz[k_at] * s - G * s * s / 2.0;
        worst = worst.max((z[k] - free).abs());
        assert!(
            (z[k] - free).abs() < 1e-9,
            "z({}) = {:e}, free fall {free:e}",
            t[k],
            z[k]
        );
        assert_eq!((i[k], f[k]), (0.0, 0.0), "no current, no force at {}", t[k]);
    }
    eprintln!(
        "free fall to {:e} m, off the closed form by {worst:e} m",
        z[t.len() - 1]
    );
    let fault = event(&events, &roots, "amb.power_loss");
    assert!((fault.t - at).abs() < 1e-9 && fault.rising, "{fault:?}");
}

/// With τ > 0 the coil currents are held at their values at the power loss and decay as
/// e^{−(t − T)/τ}, whatever the controller commands (it keeps commanding as the rotor sinks):
/// `current(amb)` is i(T) e^{−(t − T)/τ}, and the force is Eq. 10 at the coil currents
/// s(t)(I₀ ∓ (i₀ + i(T))) and the gap x(t), F = s² k [(I₀ − i₀ − i(T))²/(δ₀ − x)² −
/// (I₀ + i₀ + i(T))²/(δ₀ + x)²] with s = e^{−(t − T)/τ} and k = μ₀AN²/4.
#[test]
fn after_a_power_loss_the_coil_currents_decay_from_their_values_then() {
    let (at, tau) = (0.02, 2e-3);
    let t = times(0.028, at);
    let faults = format!("power_loss = t_fault, coil_time_constant = {tau}");
    let (solution, _, _) = run(interpreter(&levitated("", &faults, PUSH)), &t);
    let (i, f, x, k_at) = at_fault(&solution, &t, at);
    let k = mu0_a_n2() / 4.0;
    let i0 = static_current();
    let (plus, minus) = (BIAS - i0 - i[k_at], BIAS + i0 + i[k_at]);
    let (mut current_error, mut force_error) = (0.0_f64, 0.0_f64);
    for j in k_at + 1..t.len() {
        let s = (-(t[j] - at) / tau).exp();
        current_error = current_error.max((i[j] - i[k_at] * s).abs() / i[k_at].abs());
        let expected = s
            * s
            * k
            * (plus.powi(2) / (GAP - x[j]).powi(2) - minus.powi(2) / (GAP + x[j]).powi(2));
        force_error = force_error.max((f[j] - expected).abs() / (MASS * G));
    }
    eprintln!("decay: current off by {current_error:e}, force by {force_error:e} of the weight");
    // The hold takes the command's value at the restart at T from the dense output of the
    // step that crossed T, where an algebraic unknown is as good as that step's interpolant
    // (2e-6 of it here, the PID's derivative path changing within the step), not exact.
    assert!(current_error < 1e-5, "{current_error:e}");
    assert!(force_error < 1e-5, "{force_error:e}");
}

/// The linear law's amplifier limits i₀ + i_c to ±I_max: with I_max = 5 A and i₀ = −3.69 A
/// its largest lift is k_i I_max = 665 N, against the weight of 490.5 N. A step load of
/// 300 N down at 5 ms needs more: the current sits at its limit, `current(amb)` at
/// −I_max − i₀ and never beyond, the force at k_x x + k_i I_max, and the rotor sinks, its
/// gap's acceleration that of the limited force: m ẍ = k_x x + k_i I_max − m g − 300. The
/// limit's root `amb.saturation-` (I_max + i₀ + i_c) is found where the current reaches it.
#[test]
fn a_current_limited_linear_bearing_gives_at_most_its_limits_force() {
    let (max, kx) = (5.0, 8.9e5);
    let load = "force load on rotor = [0, 0, -300 * step(t - 0.005)]";
    let fields = format!("max_current = {max}");
    let text = levitated(
        &format!("law = linear, kx = {kx}, ki = {KI}, "),
        &fields,
        load,
    )
    .replace(
        &format!(
            "mu0_a_n2 = {}, bias_current = {BIAS}, air_gap = {GAP}, ",
            mu0_a_n2()
        ),
        "",
    );
    let t = times(0.012, 0.005);
    let (solution, events, roots) = run(interpreter(&text), &t);
    let (i, f, x) = (
        column(&solution, "i"),
        column(&solution, "f"),
        column(&solution, "g"),
    );
    let i0 = static_current();
    let floor = -max - i0;
    let lowest = i.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        i.iter().all(|&c| (c + i0).abs() <= max * (1.0 + 1e-15)),
        "beyond the limit: {lowest} (floor {floor})"
    );
    let limited: Vec<usize> = (0..t.len()).filter(|&k| i[k] == floor).collect();
    assert!(limited.len() > 20, "at the limit {} times", limited.len());
    for &k in &limited {
        let expected = kx * x[k] + KI * max;
        assert!(
            (f[k] - expected).abs() < 1e-9 * expected,
            "f({}) = {}, the limit's {expected}",
            t[k],
            f[k]
        );
    }
    let start = event(&events, &roots, "amb.saturation-");
    assert!(
        !start.rising && start.t > 0.005 && start.t < t[limited[0]],
        "{start:?}"
    );
    // Once at the limit the gap follows m ẍ = k_x x + k_i I_max − m g − 300, x(t₀) and ẋ(t₀)
    // from the run: its solution x = a cosh(ω (t − t₀)) + (ẋ₀/ω) sinh(ω (t − t₀)) + x_p,
    // ω² = k_x/m, x_p = −(k_i I_max − m g − 300)/k_x.
    let v = column(&solution, "vz");
    let k0 = limited[0];
    let omega = (kx / MASS).sqrt();
    let xp = -(KI * max - MASS * G - 300.0) / kx;
    let mut worst = 0.0_f64;
    for &k in &limited {
        let s = t[k] - t[k0];
        let expected = (x[k0] - xp) * (omega * s).cosh() + v[k0] / omega * (omega * s).sinh() + xp;
        worst = worst.max((x[k] - expected).abs());
    }
    eprintln!(
        "at the limit {} samples, the sinking off the closed form by {worst:e} m",
        limited.len()
    );
    assert!(worst < 1e-10, "{worst:e}");
}

/// The nonlinear law's unidirectional amplifier keeps each coil's current in [0, I_max]: with
/// I_max = 2 I₀ = 10 A the coil on the +axis side (I₀ − i₀ − i_c) reaches its limit exactly
/// where the other (I₀ + i₀ + i_c) reaches zero, i₀ + i_c = −I₀. A step load of 300 N down
/// at 5 ms needs more lift than k I_max²/δ₀² = 665 N at the centre: the loop saturates,
/// `current(amb)` = (0 − I_max)/2 − i₀ (the pair's differential current less the static
/// one) and never below, the force is that of the one coil at I_max, F = k I_max²/(δ₀ − x)²
/// (k = μ₀AN²/4), and the rotor sinks as m ẍ = F(x) − m g − 300, which a fine RK4 integrates
/// from the run's state where the saturation starts. Its roots `amb.saturation+` and
/// `amb.cutoff-` fall there.
#[test]
fn a_saturated_coil_pair_gives_the_force_of_its_limit() {
    let max = 2.0 * BIAS;
    let load = "force load on rotor = [0, 0, -300 * step(t - 0.005)]";
    let text = levitated("", &format!("max_current = {max}"), load);
    let t = times(0.012, 0.005);
    let (solution, events, roots) = run(interpreter(&text), &t);
    let (i, f, x, v) = (
        column(&solution, "i"),
        column(&solution, "f"),
        column(&solution, "g"),
        column(&solution, "vz"),
    );
    let i0 = static_current();
    let floor = -max / 2.0 - i0;
    assert!(i.iter().all(|&c| c >= floor), "below the limits' current");
    let k = mu0_a_n2() / 4.0;
    let lift = |x: f64| k * max * max / (GAP - x).powi(2);
    // Until the rotor has sunk 80 % of the gap.
    let limited: Vec<usize> = (0..t.len())
        .filter(|&j| i[j] == floor && x[j] > -0.8 * GAP)
        .collect();
    assert!(limited.len() > 10, "at the limit {} times", limited.len());
    for &j in &limited {
        assert!(
            (f[j] - lift(x[j])).abs() < 1e-12 * lift(x[j]),
            "f({}) = {}, the limit's {}",
            t[j],
            f[j],
            lift(x[j])
        );
    }
    for name in ["amb.saturation+", "amb.cutoff-"] {
        let e = event(&events, &roots, name);
        assert!(
            !e.rising && e.t > 0.005 && e.t < t[limited[0]],
            "{name}: {e:?}"
        );
    }
    let accel = |x: f64| (lift(x) - MASS * G - 300.0) / MASS;
    let (mut y, mut w) = (x[limited[0]], v[limited[0]]);
    let mut worst = 0.0_f64;
    for pair in limited.windows(2) {
        let steps = 1000;
        let h = (t[pair[1]] - t[pair[0]]) / steps as f64;
        for _ in 0..steps {
            let (k1x, k1v) = (w, accel(y));
            let (k2x, k2v) = (w + h / 2.0 * k1v, accel(y + h / 2.0 * k1x));
            let (k3x, k3v) = (w + h / 2.0 * k2v, accel(y + h / 2.0 * k2x));
            let (k4x, k4v) = (w + h * k3v, accel(y + h * k3x));
            y += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            w += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        worst = worst.max((x[pair[1]] - y).abs());
    }
    eprintln!(
        "saturated {} samples to x = {:e} m, off RK4 by {worst:e} m",
        limited.len(),
        x[limited[limited.len() - 1]]
    );
    assert!(worst < 1e-10, "{worst:e}");
}

/// After the sensor fails the controller's input is zero, so its output, the control
/// signal u, is the PID's free response from its states then: y_c = C e^{A(t − T)} x_c(T),
/// a sum a e^{−(t − T)/T_i} + b e^{−(t − T)/T_d} over the poles of (1 + T_i s)(1 + T_d s)
/// (T_i = 1.5915 s, T_d = 1.6 ms; the proportional path's feedthrough of the lost signal is
/// gone at once). a and b are fitted to the run's u over 10 ms after the failure, which they
/// must then match everywhere. Before it the loop holds the pushed rotor, and `gap(amb)`
/// still reads the rotor's displacement after it.
#[test]
fn after_a_sensor_failure_the_controller_runs_free_of_its_input() {
    let at = 0.02;
    let t = times(0.03, at);
    let text = levitated("", "sensor_failure = t_fault", PUSH);
    let (solution, events, roots) = run(interpreter(&text), &t);
    let control = solution
        .unknown_names
        .iter()
        .position(|n| n == "amb.control")
        .expect("the control signal");
    let u = solution.unknown(control);
    let (x, z) = (column(&solution, "g"), column(&solution, "z"));
    assert!(
        x.iter().zip(&z).all(|(a, b)| a == b),
        "the gap is the rotor's z"
    );
    let after: Vec<usize> = (0..t.len()).filter(|&k| t[k] > at).collect();
    let basis = |k: usize| {
        let s = t[k] - at;
        [(-s / 1.5915).exp(), (-s / 0.0016).exp()]
    };
    // Least squares: [Σ e1², Σ e1 e2; Σ e1 e2, Σ e2²] [a; b] = [Σ e1 u; Σ e2 u].
    let (mut m11, mut m12, mut m22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &k in &after {
        let [e1, e2] = basis(k);
        (m11, m12, m22) = (m11 + e1 * e1, m12 + e1 * e2, m22 + e2 * e2);
        (r1, r2) = (r1 + e1 * u[k], r2 + e2 * u[k]);
    }
    let det = m11 * m22 - m12 * m12;
    let (a, b) = ((r1 * m22 - r2 * m12) / det, (m11 * r2 - m12 * r1) / det);
    let size = after.iter().fold(0.0_f64, |m, &k| m.max(u[k].abs()));
    let worst = after.iter().fold(0.0_f64, |m, &k| {
        let [e1, e2] = basis(k);
        m.max((u[k] - a * e1 - b * e2).abs())
    });
    eprintln!("free response a = {a:e}, b = {b:e}: off by {worst:e} of {size:e}");
    assert!(b.abs() > 1e-3 * size, "the fast pole is excited: b = {b:e}");
    // To 1e-6 of its size, some 2e-7 found: u jumps at the failure (the proportional path's
    // feedthrough), and the integrators step over it (they locate the root but do not yet
    // restart there), so the steps' history carries the jump for a few milliseconds (at
    // rtol 1e-11 the error only halves).
    assert!(worst < 1e-6 * size, "{worst:e} of {size:e}");
    let e = event(&events, &roots, "amb.sensor_failure");
    assert!((e.t - at).abs() < 1e-9 && e.rising, "{e:?}");
}

/// A fault's time may be a param: set at run time (the command line's `--set t_fault=..`,
/// the library's `set_params`) it moves the fault, here the power loss from 20 ms to 10 ms:
/// the rotor hangs at rest until then and falls freely from rest after,
/// z = −g (t − T)²/2.
#[test]
fn a_param_set_at_run_time_moves_the_fault() {
    let mut m = interpreter(&levitated("", "power_loss = t_fault", ""));
    let d = m.description().expect("described");
    assert_eq!(d.bearings[0].faults.power_loss, Some(0.02));
    m.set_params(&[("t_fault", 0.01)]).expect("a fault time");
    let at = 0.01;
    let t = times(0.016, at);
    let (solution, events, roots) = run(m, &t);
    let z = column(&solution, "z");
    for k in 0..t.len() {
        let s = (t[k] - at).max(0.0);
        assert!(
            (z[k] + G * s * s / 2.0).abs() < 1e-12,
            "z({}) = {:e}",
            t[k],
            z[k]
        );
    }
    let e = event(&events, &roots, "amb.power_loss");
    assert!((e.t - at).abs() < 1e-9, "{e:?}");
}

/// A fault's value set at run time meets its field's rule: a negative coil time constant is
/// refused, naming the bearing, its line and the rule (the description keeps the defaults).
#[test]
fn a_fault_value_set_at_run_time_meets_its_rule() {
    let text = levitated("", "power_loss = t_fault, coil_time_constant = tau", "")
        .replace("model levitated\n", "model levitated\nparam tau = 1e-3\n");
    let mut m = interpreter(&text);
    let err = m.set_params(&[("tau", -1e-3)]).expect_err("refused");
    let text = err.to_string();
    assert!(
        text.contains("bearing `amb` (line")
            && text.contains("`coil_time_constant` must be zero or positive, but it is -0.001"),
        "{text}"
    );
    let d = m.description().expect("described");
    assert_eq!(d.bearings[0].faults.coil_time_constant, 1e-3);
    m.set_params(&[("tau", 0.0)]).expect("zero is fine");
}

/// The compiled reference model of a failing bearing (`generated/models/amb_faults.mbd`)
/// runs through its faults: the blow at 10–12 ms saturates the loop (the +axis coil's
/// command at its 14 A, its current slewing there at the voltage limit) and it recovers, the
/// rotor levitated again before the power loss at 50 ms, `current(amb)` never beyond the
/// limit's (0 − 14)/2 − i₀; then the rotor drops onto its touchdown bearing, where it comes
/// to rest on the stop at −c less the contact's sag under the weight, (m g/k)^(1/1.5) (the
/// magnet's force is e^{−10} of its own by then). After the power loss no limit switches.
#[test]
fn the_failing_bearing_model_runs_through_its_faults() {
    let path = format!(
        "{}/../generated/models/amb_faults.mbd",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-4).collect();
    let (solution, events, roots) = run(interpreter(&text), &t);
    let (z, i) = (column(&solution, "z"), column(&solution, "i"));
    let floor = -14.0 / 2.0 - static_current();
    assert!(i.iter().all(|&c| c >= floor), "beyond the current limit");
    let found: Vec<(&str, f64, bool)> = events
        .iter()
        .map(|e| (roots[e.root].as_str(), e.t, e.rising))
        .collect();
    eprintln!("events {found:?}");
    let during = |name: &str, rising: bool| {
        found
            .iter()
            .any(|&(n, at, r)| n == name && r == rising && at > 0.01 && at < 0.02)
    };
    assert!(during("amb.saturation+", false) && during("amb.saturation+", true));
    assert!(during("amb.voltage_up+", false) && during("amb.voltage_up+", true));
    assert!(
        !found
            .iter()
            .any(|&(n, at, _)| n.starts_with("amb.") && at > 0.05 + 1e-9),
        "no limit switches after the power loss"
    );
    let at = |time: f64| z[(time / 1e-4).round() as usize];
    // Levitated again, within a tenth of the clearance (the PID's integral path, at
    // T_i = 1.6 s, takes its time to centre it).
    assert!(at(0.049).abs() < 2.5e-5, "z(49 ms) = {:e}", at(0.049));
    let sag = (MASS * G / 1e9).powf(1.0 / 1.5);
    assert!((at(0.1) + 0.25e-3 + sag).abs() < 1e-7, "{}", at(0.1));
    let landed = found
        .iter()
        .find(|(name, _, _)| *name == "landing.contact-")
        .expect("a landing");
    assert!(landed.1 > 0.05 && landed.1 < 0.07, "{landed:?}");
}

/// The voltage limit makes each coil's current an unknown, L di/dt = V − R i, driven by a
/// current loop V = clamp(L ω_c (i* − i) + R i, ±V_max) toward the command i*. A linear-law
/// axis (k_i = 10 N/A, k_x = 0, i_c = 1e4 x: a 1e5 N/m spring) holds a 1 kg rotor against
/// 10 N at x₀ = 0.1 mm, i* = 1 A; with L = 10 mH, R = 1 Ω, ω_c = 1e4 rad/s the loop asks
/// 100 V per ampere of error, far beyond V_max = 5 V:
/// - at the start the coil's current rises from 0 at the limit, i = (V_max/R)(1 − e^{−R t/L}),
///   until the loop asks less than V_max (i ≈ 0.96 A, after some 2.7 ms, where
///   `amb.voltage_up`, V_max − V, rises through zero);
/// - when the sensor fails at 10 ms the command drops to 0 and the current falls at the other
///   limit, i = −V_max/R + (i(T) + V_max/R) e^{−R (t − T)/L}, from where `amb.voltage_down`
///   falls through zero to where it rises again (i ≈ 5/99 A), `current(amb)` reading i
///   throughout.
#[test]
fn a_voltage_limit_slews_the_coil_current_at_its_rate() {
    let text = "model slew
body rotor { mass = 1, inertia = diag(1, 1, 1), position = [1e-4, 0, 0] }
joint slide = prismatic(ground, rotor, axis = [1, 0, 0])
bearing amb = magnetic(rotor, ground, axis = [1, 0, 0]) {
  sensor = 1e4, ki = 10, kx = 0
  max_voltage = 5, coil_inductance = 0.01, coil_resistance = 1, current_bandwidth = 1e4
  sensor_failure = 0.01
}
force load on rotor = [10, 0, 0]
output i = current(amb)
";
    let (v, r, l) = (5.0, 1.0, 0.01);
    let at = 0.01;
    let t = times(0.014, at);
    let (solution, events, roots) = run(interpreter(text), &t);
    let i = column(&solution, "i");
    let coil = solution
        .unknown_names
        .iter()
        .position(|n| n == "amb.coil")
        .expect("the coil's current");
    assert_eq!(
        solution.unknown(coil),
        i,
        "the coil's unknown is i − i₀, i₀ = 0"
    );
    // Each limit's root is positive inside it: it rises where the current leaves the limit.
    // (At the failure the roots cross a few times within 1e-14 s: the integrators step over
    // the command's jump there, and the root functions' values between the step's samples
    // are the dense output's.)
    let crossing = |name: &str, rising: bool, after: f64| {
        events
            .iter()
            .find(|e| roots[e.root] == name && e.rising == rising && e.t > after)
            .unwrap_or_else(|| panic!("{name}: {events:?}"))
            .t
    };
    let risen = crossing("amb.voltage_up", true, 0.0);
    assert!(risen > 1e-3 && risen < 3e-3, "{risen}");
    let falling = crossing("amb.voltage_down", false, 0.0);
    assert!((falling - at).abs() < 1e-9, "{falling}");
    let fallen = crossing("amb.voltage_down", true, at + 1e-9);
    let k_at = index_of(&t, at);
    let (mut worst, mut samples) = (0.0_f64, 0);
    for k in 1..t.len() {
        let expected = if t[k] < risen {
            v / r * (1.0 - (-r * t[k] / l).exp())
        } else if t[k] > at && t[k] < fallen {
            -v / r + (i[k_at] + v / r) * (-r * (t[k] - at) / l).exp()
        } else {
            continue;
        };
        samples += 1;
        worst = worst.max((i[k] - expected).abs());
    }
    eprintln!("slewing at {samples} samples, off the closed forms by {worst:e} A");
    assert!(samples > 25, "{samples}");
    assert!(worst < 1e-9, "{worst:e}");
}

/// With a voltage limit the coil currents are unknowns of their own, and a power loss holds
/// them: from T their rates are zero and the coils carry s(t) I±(T), so that `current(amb)`
/// is its value at T times e^{−(t − T)/τ} and the force Eq. 10 at those currents, as without
/// the limit (the hold then is the coils' own). Before, the pushed rotor's loop drives them
/// through L = 20 mH, R = 2 Ω at ω_c = 6000 rad/s within ±100 V.
#[test]
fn a_power_loss_holds_the_coil_currents_of_a_voltage_limited_amplifier() {
    let (at, tau) = (0.02, 2e-3);
    let faults = format!(
        "power_loss = t_fault, coil_time_constant = {tau}
  max_voltage = 100, coil_inductance = 0.02, coil_resistance = 2, current_bandwidth = 6000"
    );
    let t = times(0.028, at);
    let (solution, _, _) = run(interpreter(&levitated("", &faults, PUSH)), &t);
    let unknown = |name: &str| {
        let k = solution.unknown_names.iter().position(|n| n == name);
        solution.unknown(k.unwrap_or_else(|| panic!("no {name}")))
    };
    assert!(
        !solution.unknown_names.iter().any(|n| n == "amb.hold"),
        "the coils hold themselves"
    );
    let (plus, minus) = (unknown("amb.coil+"), unknown("amb.coil-"));
    let (i, f, x, k_at) = at_fault(&solution, &t, at);
    let i0 = static_current();
    let (big_plus, big_minus) = (BIAS - i0 + plus[k_at], BIAS + i0 + minus[k_at]);
    // Before the fault the coils carry the differential current: (I₋ − I₊)/2 − i₀ = i.
    assert!(((minus[k_at] - plus[k_at]) / 2.0 - i[k_at]).abs() < 1e-12);
    let k = mu0_a_n2() / 4.0;
    let (mut held, mut current_error, mut force_error) = (0.0_f64, 0.0_f64, 0.0_f64);
    for j in k_at + 1..t.len() {
        let s = (-(t[j] - at) / tau).exp();
        held = held.max(
            (plus[j] - plus[k_at])
                .abs()
                .max((minus[j] - minus[k_at]).abs()),
        );
        current_error = current_error.max((i[j] - i[k_at] * s).abs() / i[k_at].abs());
        let expected = s
            * s
            * k
            * (big_plus.powi(2) / (GAP - x[j]).powi(2) - big_minus.powi(2) / (GAP + x[j]).powi(2));
        force_error = force_error.max((f[j] - expected).abs() / (MASS * G));
    }
    eprintln!(
        "held coils: moved {held:e} A; current off by {current_error:e}, force by {force_error:e}"
    );
    assert!(held < 1e-10, "{held:e}");
    assert!(current_error < 1e-8, "{current_error:e}");
    assert!(force_error < 1e-9, "{force_error:e}");
}
