//! The planar pendulum in GGL index-2 form against a high-accuracy reference of the same
//! pendulum integrated in its angle coordinate; constraints and energy along the way.

mod common;

use mbd_runtime::{Integrator, Options, Solution};

const G: f64 = 9.81;
const L: f64 = 1.0;
const THETA0: f64 = 1.0;

/// θ'' = −(g/L) sin θ, θ(0) = θ₀, θ'(0) = 0, by classical RK4 with step `h`; returns θ at
/// the multiples of `dt_out` up to `t_end`. With h = 1e-4 the RK4 global error is
/// O(h⁴) ≈ 1e-13 (checked below against h = 2e-4).
fn angle_reference(h: f64, dt_out: f64, n_out: usize) -> Vec<f64> {
    let f = |th: f64, om: f64| (om, -G / L * th.sin());
    let (mut th, mut om) = (THETA0, 0.0);
    let steps_per_out = (dt_out / h).round() as usize;
    let mut out = Vec::new();
    for _ in 0..n_out {
        for _ in 0..steps_per_out {
            let (k1a, k1b) = f(th, om);
            let (k2a, k2b) = f(th + 0.5 * h * k1a, om + 0.5 * h * k1b);
            let (k3a, k3b) = f(th + 0.5 * h * k2a, om + 0.5 * h * k2b);
            let (k4a, k4b) = f(th + h * k3a, om + h * k3b);
            th += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            om += h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b);
        }
        out.push(th);
    }
    out
}

#[test]
fn matches_the_angle_reference_with_constraints_and_energy_kept() {
    let n_out = 50;
    let dt = 0.1;
    let reference = angle_reference(1e-4, dt, n_out);
    let coarse = angle_reference(2e-4, dt, n_out);
    let ref_err = reference
        .iter()
        .zip(&coarse)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // RK4 halving the step divides the error by 16: the reference is good to ref_err / 15.
    assert!(ref_err < 1e-11, "reference not converged: {ref_err:e}");

    let rtol = 1e-8;
    let options = Options::with_tolerances(rtol, 1e-10);
    let mut integrator = Integrator::new(common::pendulum(), 0.0, options).unwrap();
    let times: Vec<f64> = (1..=n_out).map(|i| i as f64 * dt).collect();
    let mut sol = Solution::new();
    integrator.run(&times, &mut sol, None).unwrap();
    println!("{:?}", integrator.stats());
    insta::assert_debug_snapshot!("pendulum_rtol1e-8_stats", integrator.stats());

    // Energy at rest: E0 = m g y0 = −m g L cos θ0.
    let e0 = -G * L * THETA0.cos();
    let scale = G * L; // m g L, the energy scale of the swing
    let mut max_pos_err = 0.0f64;
    let mut max_energy = 0.0f64;
    let mut max_phi = 0.0f64;
    for (i, (y, out)) in sol.y.iter().zip(&sol.outputs).enumerate() {
        let th = reference[i];
        let (x, yy) = (L * th.sin(), -L * th.cos());
        max_pos_err = max_pos_err.max((y[0] - x).abs()).max((y[1] - yy).abs());
        max_energy = max_energy.max((out[0] - e0).abs() / scale);
        max_phi = max_phi.max(out[1].abs()).max(out[2].abs());
    }
    println!(
        "position error {max_pos_err:e}, energy drift {max_energy:e}, constraints {max_phi:e}"
    );
    // Over 5 s (about 2.5 swings) at rtol 1e-8 the global error stays within 1e-6 L
    // (measured 9.6e-8).
    assert!(max_pos_err < 1e-6, "position error {max_pos_err:e}");
    // Energy drift bounded by the tolerance: relative drift below 100·rtol (measured 13·rtol).
    assert!(max_energy < 100.0 * rtol, "energy drift {max_energy:e}");
    // Interpolated outputs keep both constraints to the local error level.
    assert!(max_phi < 1e-7, "constraint residual {max_phi:e}");
}

#[test]
fn constraints_hold_at_every_step_point() {
    let rtol = 1e-10;
    let options = Options::with_tolerances(rtol, 1e-12);
    let mut integrator = Integrator::new(common::pendulum(), 0.0, options).unwrap();
    let mut worst_pos = 0.0f64;
    let mut worst_vel = 0.0f64;
    while integrator.t() < 2.0 {
        integrator.step(2.0).unwrap();
        let q = integrator.y();
        worst_pos = worst_pos.max((0.5 * (q[0] * q[0] + q[1] * q[1] - L * L)).abs());
        worst_vel = worst_vel.max((q[0] * q[2] + q[1] * q[3]).abs());
    }
    println!("step points: |Φ| ≤ {worst_pos:e}, |Φ_q w| ≤ {worst_vel:e}");
    // At the accepted step points the constraints are Newton-converged algebraic equations.
    // They are not at round-off: the Newton stopping test leaves a remaining correction of at
    // most 0.33 in the weighted norm, i.e. a fraction of the tolerance
    // (rtol·|x| + atol ≈ 1e-10 here). Measured: |Φ| ≈ 1.3e-11, |Φ_q w| ≈ 1.4e-10
    // (the velocity scale √(gL) ≈ 3 m/s).
    assert!(worst_pos < 0.5 * rtol * L, "|Φ| = {worst_pos:e}");
    assert!(
        worst_vel < 5.0 * rtol * (G * L).sqrt(),
        "|Φ_q w| = {worst_vel:e}"
    );
}
