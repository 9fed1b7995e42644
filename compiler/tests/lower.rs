//! Lowered models against independent references: the symbolic Jacobian against finite
//! differences of the residual, consistent initial values, and mechanisms with known motion
//! (a compound pendulum, a mass on a prismatic joint and a spring, a free asymmetric top).

#![allow(
    clippy::needless_range_loop,
    reason = "matrix formulas read best with explicit indices"
)]

use mbd_runtime::{Integrator, Model, Options, Solution, check_jacobian};

/// A model interpreted from its tapes.
type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

fn interpreter(text: &str) -> Interpreter {
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new("test.mbd", text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&model).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

/// A compound pendulum: its centre of mass L from a pivot on the global y axis.
const PENDULUM: &str = "model pendulum
param L = 0.5
body bob { mass = 2, inertia = diag(0.01, 0.02, 0.03), position = [L, 0, 0] }
joint pivot = revolute(ground, bob @ [-L, 0, 0], axis = [0, 1, 0])
output x = position(bob).x
output z = position(bob).z
";

/// A mass on a prismatic joint along x with a linear spring to the origin.
const OSCILLATOR: &str = "model oscillator
param k = 400
body b { mass = 4, inertia = diag(0.1, 0.2, 0.3), position = [0.1, 0, 0] }
joint slide = prismatic(ground, b, axis = [1, 0, 0])
force spring on b = [-k * position(b).x, 0, 0]
output x = position(b).x
";

/// A torque-free asymmetric body spun close to its intermediate axis.
const TOP: &str = "model top
gravity [0, 0, 0]
body b { mass = 1, inertia = diag(1, 2, 3), angular_velocity = [0.01, 2, 0.01] }
output w = angular_velocity(b)
output y_axis = position(b @ [0, 1, 0]) - position(b)
";

/// Everything at once: a frame in prescribed motion, every joint kind, forces and torques that
/// depend on the motion, tilted bodies.
const MECHANISM: &str = "model mechanism
param w = 3
frame hub { orientation = rot_z(w * t), origin = [0.1 * sin(t), 0, 0] }
body a { mass = 1, inertia = [[0.1, 0.01, 0], [0.01, 0.2, 0], [0, 0, 0.3]], position = [0.3, 0, 0], orientation = rot_x(0.2) }
body b { mass = 2, inertia = diag(0.2, 0.2, 0.1), position = [0.6, 0, 0], velocity = [0, 0.1, 0] }
body c { mass = 0.5, inertia = diag(0.01, 0.01, 0.01), position = [0.6, 0, -0.3] }
body d { mass = 0.7, inertia = diag(0.02, 0.03, 0.01), position = [1, 1, 1] }
joint j1 = revolute(hub @ [0.1, 0, 0], a @ [-0.2, 0, 0], axis = [0, 0, 1])
joint j2 = spherical(a @ [0.15, 0, 0], b @ [-0.15, 0, 0])
joint j3 = prismatic(b, c, axis = [0, 0, 1])
joint j4 = fixed(hub, d)
force push on c @ [0, 0.05, 0] = [-10 * position(c).z, 2 * sin(t), 0] - 0.5 * velocity(c)
torque spin on a = [0, 0, 0.1 * cos(t)] - 0.01 * angular_velocity(b)
output c_z = position(c).z
";

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

#[test]
fn jacobians_equal_central_differences_at_random_states() {
    for (name, text) in [
        ("pendulum", PENDULUM),
        ("oscillator", OSCILLATOR),
        ("top", TOP),
        ("mechanism", MECHANISM),
    ] {
        let m = interpreter(text);
        let n = m.n_unknowns();
        let mut rng = mbd_runtime::Lcg(7);
        for trial in 0..3 {
            let y: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let yp: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let (t, cj) = (0.3 + trial as f64, 10.0 * (1.5 + rng.next()));
            let check = check_jacobian(&m, t, &y, &yp, cj, &vec![1e-3; n], 1e-9);
            assert!(
                check.missing.is_empty(),
                "{name}: missing from the pattern: {:?}",
                check.missing
            );
            // Column-scaled error of the symbolic Jacobian against extrapolated differences.
            assert!(
                check.error <= 1e-6,
                "{name}: Jacobian differs from differences by {:e} at {:?}",
                check.error,
                check.at
            );
        }
    }
}

#[test]
fn initial_values_satisfy_the_residual_at_round_off() {
    for (name, text) in [
        ("pendulum", PENDULUM),
        ("oscillator", OSCILLATOR),
        ("top", TOP),
        ("mechanism", MECHANISM),
    ] {
        let m = interpreter(text);
        let (y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut r = vec![0.0; m.n_unknowns()];
        m.residual(0.0, &y, &yp, &mut r);
        assert!(
            max_abs(&r) < 1e-10,
            "{name}: |F(t0, y0, y0')| = {:e}",
            max_abs(&r)
        );
    }
}

fn simulate(m: Interpreter, times: &[f64], rtol: f64) -> Solution {
    let mut integrator = Integrator::new(m, 0.0, Options::with_tolerances(rtol, rtol * 1e-2))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut solution = Solution::new();
    integrator
        .run(times, &mut solution, None)
        .unwrap_or_else(|e| panic!("{e}"));
    solution
}

#[test]
fn compound_pendulum_matches_its_angle_equation() {
    // The bob's centre of mass is L = 0.5 m from the pivot; with φ the angle below the
    // horizontal, (I_yy + m L²) φ'' = m g L cos φ, φ(0) = φ'(0) = 0. Reference: RK4 in φ with
    // 1e-5 s steps (global error ~1e-14), checked against the mbd model's x = L cos φ,
    // z = −L sin φ.
    let (m, l, i_yy, g) = (2.0, 0.5, 0.02, 9.81);
    let accel = |phi: f64| m * g * l * phi.cos() / (i_yy + m * l * l);
    let times: Vec<f64> = (0..=20).map(|k| 0.1 * k as f64).collect();
    let mut reference = Vec::new();
    let (mut phi, mut omega, mut t) = (0.0_f64, 0.0_f64, 0.0);
    let h = 1e-5;
    for &target in &times {
        while t < target - 1e-12 {
            let (k1p, k1w) = (omega, accel(phi));
            let (k2p, k2w) = (omega + 0.5 * h * k1w, accel(phi + 0.5 * h * k1p));
            let (k3p, k3w) = (omega + 0.5 * h * k2w, accel(phi + 0.5 * h * k2p));
            let (k4p, k4w) = (omega + h * k3w, accel(phi + h * k3p));
            phi += h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
            omega += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
            t += h;
        }
        reference.push((l * phi.cos(), -l * phi.sin()));
    }
    let solution = simulate(interpreter(PENDULUM), &times, 1e-8);
    for (k, (x, z)) in reference.iter().enumerate() {
        let out = &solution.outputs[k];
        assert!(
            (out[0] - x).abs() < 2e-5 && (out[1] - z).abs() < 2e-5,
            "t = {}: ({}, {}) vs ({x}, {z})",
            times[k],
            out[0],
            out[1]
        );
    }
}

#[test]
fn mass_on_a_prismatic_joint_is_a_harmonic_oscillator() {
    // m x'' = −k x, x(0) = 0.1, x'(0) = 0: x = 0.1 cos(√(k/m) t), k = 400, m = 4, ω = 10 rad/s.
    let times: Vec<f64> = (0..=30).map(|k| 0.1 * k as f64).collect();
    let solution = simulate(interpreter(OSCILLATOR), &times, 1e-8);
    for (k, &t) in times.iter().enumerate() {
        let exact = 0.1 * (10.0 * t).cos();
        assert!(
            (solution.outputs[k][0] - exact).abs() < 1e-5,
            "t = {t}: {} vs {exact}",
            solution.outputs[k][0]
        );
    }
}

/// K(k) by the arithmetic-geometric mean: K = π / (2 AGM(1, √(1 − k²))).
fn elliptic_k(k2: f64) -> f64 {
    let (mut a, mut b) = (1.0_f64, (1.0 - k2).sqrt());
    for _ in 0..40 {
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

#[test]
fn free_top_flips_with_the_analytic_period_and_conserves_energy_and_momentum_over_1000_turns() {
    // Torque-free body, I = diag(1, 2, 3), ω'(0) = (0.01, 2, 0.01) (body = global at t = 0).
    let inertia = [1.0, 2.0, 3.0];
    let w0 = [0.01, 2.0, 0.01];
    let energy = 0.5 * (0..3).map(|i| inertia[i] * w0[i] * w0[i]).sum::<f64>();
    let l2: f64 = (0..3).map(|i| (inertia[i] * w0[i]).powi(2)).sum();
    // Landau & Lifshitz §37 (here L² > 2 E I2, their case): ω2 ∝ sn(ν t, k), period 4 K(k) / ν,
    // ν = √((I3 − I2)(L² − 2 E I1)/(I1 I2 I3)), k² = (I2 − I1)(2 E I3 − L²) / ((I3 − I2)(L² − 2 E I1)).
    let (i1, i2, i3) = (inertia[0], inertia[1], inertia[2]);
    assert!(l2 > 2.0 * energy * i2 && l2 < 2.0 * energy * i3);
    let nu = ((i3 - i2) * (l2 - 2.0 * energy * i1) / (i1 * i2 * i3)).sqrt();
    let k2 = (i2 - i1) * (2.0 * energy * i3 - l2) / ((i3 - i2) * (l2 - 2.0 * energy * i1));
    let period = 4.0 * elliptic_k(k2) / nu;
    let t_end = 2.5 * period;
    let times: Vec<f64> = (0..=(t_end / 0.01) as usize)
        .map(|k| 0.01 * k as f64)
        .collect();
    let solution = simulate(interpreter(TOP), &times, 1e-9);
    let (mut crossings, mut previous) = (Vec::new(), None::<(f64, f64)>);
    for (k, &t) in times.iter().enumerate() {
        let out = &solution.outputs[k];
        let w = [out[0], out[1], out[2]];
        let y_axis = [out[3], out[4], out[5]];
        // ω2 in the body frame: the global ω along the body's y axis.
        let w2 = (0..3).map(|i| w[i] * y_axis[i]).sum::<f64>();
        if let Some((tp, wp)) = previous
            && wp > 0.0
            && w2 <= 0.0
        {
            crossings.push(tp + (t - tp) * wp / (wp - w2));
        }
        previous = Some((t, w2));
    }
    assert!(
        crossings.len() >= 2,
        "ω2 changed sign {} times",
        crossings.len()
    );
    let measured = crossings[1] - crossings[0];
    assert!(
        (measured - period).abs() < 1e-3 * period,
        "flip period {measured} vs analytic {period}"
    );
    // Energy and angular momentum over 1000 revolutions (|ω| = 2 rad/s), from the state.
    let revolutions = 1000.0 * 2.0 * std::f64::consts::PI / 2.0;
    let times: Vec<f64> = (0..=revolutions as usize).map(|k| k as f64).collect();
    let top = interpreter(TOP);
    let description = top.description().expect("described");
    let b = description
        .bodies
        .iter()
        .find(|b| b.name == "b")
        .expect("body `b`");
    let (l0, dl0) = (b.unknowns.orientation().start, b.unknowns.rates().start);
    let solution = simulate(top, &times, 1e-9);
    let mut worst_e = 0.0_f64;
    let mut worst_l = 0.0_f64;
    let l_global0 = [inertia[0] * w0[0], inertia[1] * w0[1], inertia[2] * w0[2]];
    for y in &solution.y {
        let l = [y[l0], y[l0 + 1], y[l0 + 2], y[l0 + 3]];
        let ld = [y[dl0], y[dl0 + 1], y[dl0 + 2], y[dl0 + 3]];
        // ω' = 2 G λ̇ (the paper's G).
        let g = [
            [-l[1], l[0], l[3], -l[2]],
            [-l[2], -l[3], l[0], l[1]],
            [-l[3], l[2], -l[1], l[0]],
        ];
        let wb: Vec<f64> = (0..3)
            .map(|i| 2.0 * (0..4).map(|k| g[i][k] * ld[k]).sum::<f64>())
            .collect();
        let e: f64 = 0.5 * (0..3).map(|i| inertia[i] * wb[i] * wb[i]).sum::<f64>();
        worst_e = worst_e.max((e - energy).abs() / energy);
        // L = A I ω', A(λ) = (2λ0² − 1) I + 2(e eᵀ + λ0 ẽ).
        let (l0v, ev) = (l[0], [l[1], l[2], l[3]]);
        let lb: Vec<f64> = (0..3).map(|i| inertia[i] * wb[i]).collect();
        let a = |i: usize, j: usize| {
            let skew = [
                [0.0, -ev[2], ev[1]],
                [ev[2], 0.0, -ev[0]],
                [-ev[1], ev[0], 0.0],
            ];
            (if i == j { 2.0 * l0v * l0v - 1.0 } else { 0.0 })
                + 2.0 * (ev[i] * ev[j] + l0v * skew[i][j])
        };
        for i in 0..3 {
            let li: f64 = (0..3).map(|j| a(i, j) * lb[j]).sum();
            worst_l = worst_l.max((li - l_global0[i]).abs() / l2.sqrt());
        }
    }
    assert!(worst_e < 1e-5, "energy drift {worst_e:e}");
    assert!(worst_l < 1e-5, "angular momentum drift {worst_l:e}");
}

#[test]
fn symbolic_velocity_forces_equal_the_closed_form_up_to_the_quaternion_direction() {
    // With ẇ = 0, no gravity and no multipliers, the body's dynamic rows are Q = (V − ½Vᵀ) w.
    // Closed form (Nikravesh): Q_λ = 8 Ġᵀ J G λ̇ with Ġ = G(λ̇); Q_r = 0. The two may differ
    // by a multiple of λ, which the normalisation constraint's multiplier absorbs.
    let m = interpreter(
        "model q\ngravity [0, 0, 0]\nbody b { mass = 3, inertia = [[2, 0.1, 0.2], [0.1, 3, 0.3], [0.2, 0.3, 4]] }\n",
    );
    let j = [[2.0, 0.1, 0.2], [0.1, 3.0, 0.3], [0.2, 0.3, 4.0]];
    let g_of = |l: [f64; 4]| {
        [
            [-l[1], l[0], l[3], -l[2]],
            [-l[2], -l[3], l[0], l[1]],
            [-l[3], l[2], -l[1], l[0]],
        ]
    };
    let mut rng = mbd_runtime::Lcg(11);
    for _ in 0..5 {
        let mut l = [rng.next(), rng.next(), rng.next(), rng.next()];
        let n = l.iter().map(|x| x * x).sum::<f64>().sqrt();
        l.iter_mut().for_each(|x| *x /= n);
        let ld = [rng.next(), rng.next(), rng.next(), rng.next()];
        let mut y = vec![0.0; m.n_unknowns()];
        y[3..7].copy_from_slice(&l);
        y[10..14].copy_from_slice(&ld);
        let yp = vec![0.0; m.n_unknowns()];
        let mut r = vec![0.0; m.n_unknowns()];
        m.residual(0.0, &y, &yp, &mut r);
        let (g, gd) = (g_of(l), g_of(ld));
        let glam: Vec<f64> = (0..3)
            .map(|i| (0..4).map(|k| g[i][k] * ld[k]).sum())
            .collect();
        let jg: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|k| j[i][k] * glam[k]).sum())
            .collect();
        let closed: Vec<f64> = (0..4)
            .map(|k| 8.0 * (0..3).map(|i| gd[i][k] * jg[i]).sum::<f64>())
            .collect();
        assert!(
            max_abs(&r[7..10]) < 1e-14,
            "no translational velocity force"
        );
        let diff: Vec<f64> = (0..4).map(|k| r[10 + k] - closed[k]).collect();
        let along: f64 = (0..4).map(|k| diff[k] * l[k]).sum();
        let off: Vec<f64> = (0..4).map(|k| diff[k] - along * l[k]).collect();
        assert!(
            max_abs(&off) < 1e-12 * max_abs(&closed).max(1.0),
            "Q − closed form = {diff:?} is not along λ = {l:?}"
        );
    }
}
