//! Touchdown bearings against closed forms: a rotor dropped across the clearance (the time to
//! contact, the resting penetration), a free impact (the Hunt–Crossley peak penetration and
//! rebound), the energy a drop loses against the work of the contact's damping and friction,
//! and the spin-down of a rotor rubbing in its bearing.
//!
//! The models are interpreted; each is integrated step by step, and what a test integrates
//! over time (the dissipated work) is taken by Gauss–Legendre quadrature on each step's dense
//! output, so that no output interval limits the accuracy.

use mbd_runtime::{Integrator, Method, Model, Options, RadauOptions};

type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

fn interpreter(text: &str) -> Interpreter {
    let checked = mbd_compiler::check_source(&mbd_compiler::Source::new("test.mbd", text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&checked).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

const G: f64 = 9.81;
const CLEARANCE: f64 = 2e-4;
const STIFFNESS: f64 = 1e9;
const MASS: f64 = 10.0;

/// The Hunt–Crossley α v₀ of restitution `e`, solved here independently of the compiler's
/// (by Newton's method from the large-x side): x − ln(1 + x) = −e x − ln(1 − e x).
fn hunt_crossley_x(e: f64) -> f64 {
    let f = |x: f64| x - (1.0 + x).ln() + e * x + (1.0 - e * x).ln();
    let df = |x: f64| 1.0 - 1.0 / (1.0 + x) + e - e / (1.0 - e * x);
    let mut x = 0.9 / e;
    for _ in 0..100 {
        let step = f(x) / df(x);
        x -= step;
        if step.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

/// The rebound speed of an impact at `v0` with damping `alpha` (s/m): the v_r in (0, 1/α)
/// with −α v_r − ln(1 − α v_r) = α v₀ − ln(1 + α v₀), by bisection.
fn rebound(alpha: f64, v0: f64) -> f64 {
    let target = alpha * v0 - (alpha * v0).ln_1p();
    let (mut lo, mut hi) = (0.0, 1.0 / alpha);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if -alpha * mid - (-alpha * mid).ln_1p() < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn options(rtol: f64, atol: f64) -> Options {
    Options {
        method: Method::Radau5(RadauOptions::default()),
        event_tolerance: 1e-12,
        ..Options::with_tolerances(rtol, atol)
    }
}

/// A model's output column by name.
fn column(m: &Interpreter, name: &str) -> usize {
    m.output_names()
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no output {name}"))
}

/// Gauss–Legendre nodes and weights on [−1, 1], 5 points (exact for degree 9).
const GAUSS: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Integrates to `t_end` step by step, calling `each(t, y, yp, outputs, weight)` at the
/// Gauss points of every step (the weight includes the step's half-width), and returns the
/// integrator.
fn integrate(
    model: Interpreter,
    options: Options,
    t_end: f64,
    mut each: impl FnMut(f64, &[f64], &[f64], &[f64], f64),
) -> Integrator<Interpreter> {
    let n = model.n_unknowns();
    let mut integrator = Integrator::new(model, 0.0, options).expect("integrator");
    let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
    let mut out = vec![0.0; integrator.model().n_outputs()];
    let mut last = 0.0;
    while integrator.t() < t_end {
        let t = integrator.step(t_end).expect("step");
        let (a, b) = (last, t);
        for (x, w) in GAUSS {
            let s = 0.5 * (a + b) + 0.5 * (b - a) * x;
            integrator
                .interpolate(s, &mut y, &mut yp)
                .expect("interpolate");
            integrator.model().outputs(s, &y, &yp, &mut out);
            each(s, &y, &yp, &out, 0.5 * (b - a) * w);
        }
        last = t;
    }
    integrator
}

/// A rotor on a vertical slide, released at the bearing's centre: it falls freely for
/// √(2c/g) (the clearance c = 0.2 mm: 6.3855 ms), first touches the ring there at
/// √(2 g c) = 62.64 mm/s, bounces, and comes to rest on it where k δⁿ = m g:
/// δ = (m g / k)^(1/n) = (98.1 N / 1e9 N/m^1.5)^(2/3) = 21.27 µm.
#[test]
fn a_dropped_rotor_touches_down_after_the_free_fall_time_and_rests_at_the_static_penetration() {
    let v0 = (2.0 * G * CLEARANCE).sqrt();
    let text = format!(
        "model drop
body rotor {{ mass = {MASS}, inertia = diag(0.02, 0.01, 0.01) }}
joint slide = prismatic(ground, rotor, axis = [0, 0, 1])
touchdown ring = annular(rotor, ground, axis = [1, 0, 0]) {{
  clearance = {CLEARANCE}, stiffness = {STIFFNESS}, exponent = 1.5
  restitution = 0.5, impact_speed = {v0}
}}"
    );
    let fall = (2.0 * CLEARANCE / G).sqrt();
    let mut onsets = Vec::new();
    for (rtol, atol) in [(1e-8, 1e-12), (1e-10, 1e-14)] {
        let integrator = integrate(
            interpreter(&text),
            options(rtol, atol),
            0.3,
            |_, _, _, _, _| {},
        );
        let events = integrator.events();
        let first = events.first().expect("the drop touches down");
        assert!(first.rising, "the first event is an onset");
        assert!(
            (first.t - fall).abs() < 1e-9,
            "touch-down at {} s, free fall {fall} s",
            first.t
        );
        onsets.push(first.t);
        eprintln!("rtol {rtol}: touch-down - free fall {:e} s", first.t - fall);
        // It bounces: onsets and separations alternate, ending in contact.
        assert!(events.len() >= 3, "{} events", events.len());
        for pair in events.windows(2) {
            assert_ne!(pair[0].rising, pair[1].rising, "{events:?}");
        }
        assert!(events.last().is_some_and(|e| e.rising));
        let m = integrator.model();
        let mut out = vec![0.0; m.n_outputs()];
        let (y, n) = (integrator.y().to_vec(), m.n_unknowns());
        m.outputs(0.3, &y, &vec![0.0; n], &mut out);
        let rest = (MASS * G / STIFFNESS).powf(1.0 / 1.5);
        let delta = out[column(m, "ring.penetration")];
        assert!(
            (delta - rest).abs() < 1e-6 * rest,
            "resting penetration {delta}, (mg/k)^(1/n) = {rest}"
        );
        eprintln!(
            "rtol {rtol}: resting penetration error {:e}",
            delta / rest - 1.0
        );
        let force = out[column(m, "ring.normal_force")];
        assert!(
            (force - MASS * G).abs() < 1e-5 * MASS * G,
            "{force} N at rest"
        );
    }
    // The onset does not depend on the tolerances beyond the event tolerance and the
    // integration error.
    assert!((onsets[0] - onsets[1]).abs() < 1e-9, "{onsets:?}");
}

/// A free impact (no gravity): the rotor crosses the clearance at v₀ and hits the ring. With
/// F = k δⁿ (1 + α δ̇), m v dv/(1 + α v) = −k δⁿ dδ integrates to the peak penetration
/// δ_max^(n+1) = (n + 1) m/(k α²) (α v₀ − ln(1 + α v₀)), and the rebound speed v_r solves
/// −α v_r − ln(1 − α v_r) = α v₀ − ln(1 + α v₀) (Hunt and Crossley 1975). At the model's
/// `impact_speed` that is v_r = e v₀; at twice the speed the rebound is slower than e v₀.
#[test]
fn a_free_impact_has_the_hunt_crossley_peak_penetration_and_rebound() {
    let (e, v_ref, n) = (0.6, 0.05, 1.5);
    let alpha = hunt_crossley_x(e) / v_ref;
    for v0 in [v_ref, 2.0 * v_ref] {
        let text = format!(
            "model impact
gravity [0, 0, 0]
body rotor {{ mass = {MASS}, inertia = diag(0.02, 0.01, 0.01), velocity = [0, 0, {}] }}
joint slide = prismatic(ground, rotor, axis = [0, 0, 1])
touchdown ring = annular(rotor, ground, axis = [1, 0, 0]) {{
  clearance = {CLEARANCE}, stiffness = {STIFFNESS}, exponent = {n}
  restitution = {e}, impact_speed = {v_ref}
}}",
            -v0
        );
        let model = interpreter(&text);
        let at = column(&model, "ring.penetration");
        let mut peak = f64::NEG_INFINITY;
        let t_end = 2.0 * CLEARANCE / v0 + 0.01;
        let integrator = integrate(model, options(1e-10, 1e-14), t_end, |_, _, _, out, _| {
            peak = peak.max(out[at]);
        });
        let events = integrator.events();
        assert_eq!(events.len(), 2, "one onset, one separation: {events:?}");
        assert!((events[0].t - CLEARANCE / v0).abs() < 1e-10);
        let expected_peak = ((n + 1.0) * MASS / (STIFFNESS * alpha * alpha)
            * (alpha * v0 - (alpha * v0).ln_1p()))
        .powf(1.0 / (n + 1.0));
        // The Gauss points sample the peak's neighbourhood within a few µs: its curvature
        // bounds what they miss to below 1e-6 of it.
        assert!(
            (peak - expected_peak).abs() < 2e-6 * expected_peak,
            "peak penetration {peak}, Hunt-Crossley {expected_peak} at v0 = {v0}"
        );
        eprintln!(
            "v0 {v0}: peak penetration error {:e}",
            peak / expected_peak - 1.0
        );
        // After the separation the rotor flies freely: its velocity is the rebound.
        let d = integrator.model().description().expect("described");
        let vz = d.bodies[0].unknowns.velocity().start + 2;
        let v_r = integrator.y()[vz];
        let expected = rebound(alpha, v0);
        eprintln!("v0 {v0}: rebound {v_r}, error {:e}", v_r / expected - 1.0);
        assert!(
            (v_r - expected).abs() < 1e-7 * expected,
            "rebound {v_r} m/s, Hunt-Crossley {expected} m/s at v0 = {v0}"
        );
        if v0 == v_ref {
            assert!((v_r / v0 - e).abs() < 1e-6, "restitution {}", v_r / v0);
        } else {
            assert!(
                v_r / v0 < e - 0.01,
                "a faster impact rebounds less: {}",
                v_r / v0
            );
        }
    }
}

/// A spinning rotor of isotropic inertia (so that its kinetic energy is ½ m v² + ½ I |ω|²
/// whatever its orientation) dropped into a ring with friction: the kinetic and potential
/// energy it loses equals the work of the contact's damping and friction plus the elastic
/// energy k δ^(n+1)/(n+1) stored at the end (to 2e-9 of it; held to 1e-6). The dissipation is integrated from the model's
/// outputs: damping power (F_n − k δⁿ) δ̇ and friction power −F_f v_s, with δ̇ and the slip
/// v_s = t·v + Ω r from the rotor's velocity (the stator is ground, the bearing's transverse
/// axes are the global y and z).
#[test]
fn a_drop_loses_the_work_of_the_contact_damping_and_friction() {
    let (inertia, spin, radius, mu, n) = (0.01, 100.0, 0.02, 0.15, 1.5);
    let v0 = (2.0 * G * CLEARANCE).sqrt();
    let text = format!(
        "model rub
body rotor {{
  mass = {MASS}, inertia = diag({inertia}, {inertia}, {inertia})
  velocity = [0, 0.01, 0], angular_velocity = [{spin}, 0, 0]
}}
touchdown ring = annular(rotor, ground, axis = [1, 0, 0]) {{
  clearance = {CLEARANCE}, stiffness = {STIFFNESS}, exponent = {n}
  restitution = 0.5, impact_speed = {v0}, friction = {mu}, radius = {radius}
}}
output w = angular_velocity(rotor)"
    );
    let model = interpreter(&text);
    let d = model.description().expect("described").clone();
    let body = &d.bodies[0].unknowns;
    let (pos, vel) = (body.position().start, body.velocity().start);
    let c = |name: &str| column(&model, name);
    let (fn_at, ff_at, spin_at, pen_at) = (
        c("ring.normal_force"),
        c("ring.friction_force"),
        c("ring.spin"),
        c("ring.penetration"),
    );
    let w_at = c("w.x");
    let energy = |y: &[f64], out: &[f64]| {
        let v2: f64 = (0..3).map(|k| y[vel + k].powi(2)).sum();
        let w2: f64 = (0..3).map(|k| out[w_at + k].powi(2)).sum();
        0.5 * MASS * v2 + 0.5 * inertia * w2 + MASS * G * y[pos + 2]
    };
    let (mut damping, mut friction) = (0.0, 0.0);
    let mut first: Option<f64> = None;
    let t_end = 0.1;
    let integrator = integrate(model, options(1e-9, 1e-13), t_end, |_, y, _, out, w| {
        let (ry, rz) = (y[pos + 1], y[pos + 2]);
        let (vy, vz) = (y[vel + 1], y[vel + 2]);
        let e = (ry * ry + rz * rz).sqrt();
        if first.is_none() {
            first = Some(energy(y, out));
        }
        let delta = out[pen_at];
        let rate = (ry * vy + rz * vz) / e;
        let elastic = STIFFNESS * delta.max(0.0).powf(n);
        damping += w * (out[fn_at] - elastic) * rate;
        let slip = (-rz * vy + ry * vz) / e + out[spin_at] * radius;
        friction -= w * out[ff_at] * slip;
    });
    let m = integrator.model();
    let (y, np) = (integrator.y().to_vec(), m.n_unknowns());
    let mut out = vec![0.0; m.n_outputs()];
    m.outputs(t_end, &y, &vec![0.0; np], &mut out);
    let y0 = {
        let (y0, _) = m.initial(0.0).expect("initial values");
        y0
    };
    let mut out0 = vec![0.0; m.n_outputs()];
    m.outputs(0.0, &y0, &vec![0.0; np], &mut out0);
    let lost = energy(&y0, &out0) - energy(&y, &out);
    let stored = STIFFNESS * out[pen_at].max(0.0).powf(n + 1.0) / (n + 1.0);
    let work = damping + friction + stored;
    eprintln!(
        "lost {lost} J, damping {damping} J, friction {friction} J, stored {stored} J: error {:e}",
        work / lost - 1.0
    );
    assert!(!integrator.events().is_empty(), "it touched down");
    assert!(friction > 0.1 * lost, "friction {friction} J of {lost} J");
    assert!(damping > 0.0, "damping {damping} J");
    assert!(
        (lost - work).abs() < 1e-6 * lost,
        "lost {lost} J, damping {damping} J + friction {friction} J + stored {stored} J = {work} J"
    );
}

/// A rotor spinning at Ω₀ in a ring, held to a vertical slide through a carrier (so that the
/// normal force is the weight of both, F_n = (m_c + m_r) g, and the friction cannot move
/// it sideways), slows at dΩ/dt = −μ F_n r / I_p: Coulomb friction at the slip Ω r, far
/// above the regularisation's slip speed (v_s/v_ε = 2000: the law's μ F_n within 1e-7).
/// Free in the ring, the rotor climbs its wall until the friction and the normal force
/// balance its weight, at tan φ = μ from the bottom, where F_n = m g cos φ: it slows at
/// μ m g r cos φ / I_p.
#[test]
fn a_rubbing_rotor_spins_down_at_the_coulomb_rate() {
    let (ip, spin, radius, mu): (f64, f64, f64, f64) = (0.01, 100.0, 0.02, 0.1);
    let (carrier, rotor) = (4.0, 6.0);
    // Each starts at rest where it stays: at the penetration (F_n/k)^(2/3) of its normal
    // force, the free rotor at the angle φ up the wall (toward −y: spinning about +x, its
    // surface at the bottom slides toward +y, so the friction pushes it to −y). A swing about
    // that angle would last: Coulomb friction at a slip far above v_ε does not damp it, and
    // its centripetal force would add to the normal force.
    let phi = mu.atan();
    let depth = |force: f64| CLEARANCE + (force / STIFFNESS).powf(1.0 / 1.5);
    let z_slide = -depth((carrier + rotor) * G);
    let r_free = depth(MASS * G * phi.cos());
    let (y_free, z_free) = (-r_free * phi.sin(), -r_free * phi.cos());
    let slide = format!(
        "model spin_down
body carrier {{ mass = {carrier}, inertia = diag(0.01, 0.01, 0.01), position = [0, 0, {z_slide}] }}
body rotor {{
  mass = {rotor}, inertia = diag({ip}, 0.02, 0.02), position = [0, 0, {z_slide}]
  angular_velocity = [{spin}, 0, 0]
}}
joint slide = prismatic(ground, carrier, axis = [0, 0, 1])
joint axle = revolute(carrier, rotor, axis = [1, 0, 0])
touchdown ring = annular(rotor, ground, axis = [1, 0, 0]) {{
  clearance = {CLEARANCE}, stiffness = {STIFFNESS}, restitution = 0.3, impact_speed = 0.01
  friction = {mu}, radius = {radius}, slip_speed = 1e-3
}}"
    );
    let free = format!(
        "model spin_down
body rotor {{
  mass = {MASS}, inertia = diag({ip}, 0.02, 0.02), position = [0, {y_free}, {z_free}]
  angular_velocity = [{spin}, 0, 0]
}}
touchdown ring = annular(rotor, ground, axis = [1, 0, 0]) {{
  clearance = {CLEARANCE}, stiffness = {STIFFNESS}, restitution = 0.3, impact_speed = 0.01
  friction = {mu}, radius = {radius}, slip_speed = 1e-3
}}"
    );
    for (text, expected, climbs) in [
        (slide, -mu * (carrier + rotor) * G * radius / ip, false),
        (free, -mu * MASS * G * phi.cos() * radius / ip, true),
    ] {
        let model = interpreter(&text);
        let spin_at = column(&model, "ring.spin");
        let (y_at, z_at) = (column(&model, "ring.y"), column(&model, "ring.z"));
        // Least squares of the spin against time over [0.2, 0.4] s.
        let (mut s, mut st, mut stt, mut sw, mut stw) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut angle = 0.0;
        let integrator = integrate(model, options(1e-9, 1e-13), 0.4, |t, _, _, out, w| {
            if t > 0.2 {
                let spin = out[spin_at];
                s += w;
                st += w * t;
                stt += w * t * t;
                sw += w * spin;
                stw += w * t * spin;
                angle = (-out[y_at]).atan2(-out[z_at]);
            }
        });
        let slope = (s * stw - st * sw) / (s * stt - st * st);
        eprintln!(
            "spin-down {slope} rad/s^2, error {:e}, angle {angle}",
            slope / expected - 1.0
        );
        assert!(
            (slope - expected).abs() < 1e-6 * expected.abs(),
            "spin-down {slope} rad/s^2, Coulomb {expected} rad/s^2"
        );
        assert!(integrator.t() >= 0.4);
        if climbs {
            assert!(
                (angle - phi).abs() < 1e-6,
                "it rests {angle} rad up the wall, atan(mu) = {phi}"
            );
        }
    }
}
