//! The planar pendulum in GGL index-2 form against a high-accuracy reference of the same
//! pendulum integrated in its angle coordinate; constraints and energy along the way, and
//! the constraints at round-off at the step points (`BdfOptions::polish_algebraic`).

mod common;

use common::{G, L, THETA0};
use mbd_runtime::{Integrator, Options, Solution};

#[test]
fn matches_the_angle_reference_with_constraints_and_energy_kept() {
    let n_out = 50;
    let dt = 0.1;
    let reference = common::pendulum_angle(1e-4, dt, n_out);
    let coarse = common::pendulum_angle(2e-4, dt, n_out);
    let ref_err = reference
        .iter()
        .zip(&coarse)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // RK4 halving the step divides the error by 16: the reference is good to ref_err / 15.
    assert!(ref_err < 1e-11, "reference not converged: {ref_err:e}");

    let rtol = 1e-8;
    let options = Options {
        method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
            polish_algebraic: true,
            ..Default::default()
        }),
        ..Options::with_tolerances(rtol, 1e-10)
    };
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
    // (measured 3.9e-7 in 848 steps; 9.6e-8 in 1572 steps without polishing, whose noisier
    // corrector solutions make the error estimates, and so the steps, smaller).
    assert!(max_pos_err < 1e-6, "position error {max_pos_err:e}");
    // Energy drift bounded by the tolerance: relative drift below 100·rtol (measured 12·rtol).
    assert!(max_energy < 100.0 * rtol, "energy drift {max_energy:e}");
    // Interpolated outputs keep both constraints to the local error level (measured 1.4e-9;
    // only the step points are polished to round-off).
    assert!(max_phi < 1e-7, "constraint residual {max_phi:e}");
}

/// Largest |Φ| = |x² + y² − L²|/2 and |Φ_q w| = |x u + y v| at the accepted steps up to
/// `t_end`.
fn step_point_constraints(options: Options, t_end: f64) -> (f64, f64) {
    let mut integrator = Integrator::new(common::pendulum(), 0.0, options).unwrap();
    let (mut pos, mut vel) = (0.0f64, 0.0f64);
    while integrator.t() < t_end {
        integrator.step(t_end).unwrap();
        let q = integrator.y();
        pos = pos.max((0.5 * (q[0] * q[0] + q[1] * q[1] - L * L)).abs());
        vel = vel.max((q[0] * q[2] + q[1] * q[3]).abs());
    }
    println!("{:?}", integrator.stats());
    (pos, vel)
}

#[test]
fn constraints_are_at_round_off_at_every_step_point() {
    // Largest speed, at the bottom: energy conservation gives w² = 2 g L (1 − cos θ₀).
    let w_max = (2.0 * G * L * (1.0 - THETA0.cos())).sqrt();
    // Bound. Polishing ends when the last Newton correction is at round-off: its WRMS norm
    // at most 10 ε ‖y‖, so each of the 6 components is within √6 · 10 ε of its own scale
    // (|q| = L, |w| ≤ w_max). Then
    //   |Φ| ≤ |Φ_q| |δq| + rounding of (x² + y² − L²)/2 ≤ √2 · √6 · 10 ε L² + 2 ε L²
    //       ≈ 37 ε L²,
    //   |Φ_q w| ≤ |w| |δq| + |q| |δw| + rounding ≤ 2 · √6 · 10 ε L w_max + 2 ε L w_max
    //       ≈ 51 ε L w_max.
    // Asserted: 50 ε L² (1.1e-14) and 60 ε L w_max (4.0e-14). Measured: |Φ| ≤ 3.3e-16 and
    // |Φ_q w| ≤ 1.1e-15 at both tolerances. Without polishing they are 1.8e-7 / 1.9e-6
    // (rtol 1e-6) and 2.6e-11 / 1.4e-10 (rtol 1e-10): see the next test.
    for rtol in [1e-6, 1e-10] {
        let options = Options {
            method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
                polish_algebraic: true,
                ..Default::default()
            }),
            ..Options::with_tolerances(rtol, 1e-2 * rtol)
        };
        let (pos, vel) = step_point_constraints(options, 5.0);
        println!("rtol {rtol:e}: |Φ| ≤ {pos:e}, |Φ_q w| ≤ {vel:e}");
        let eps = f64::EPSILON;
        assert!(pos <= 50.0 * eps * L * L, "rtol {rtol:e}: |Φ| = {pos:e}");
        assert!(
            vel <= 60.0 * eps * L * w_max,
            "rtol {rtol:e}: |Φ_q w| = {vel:e}"
        );
    }
}

/// Without polishing the constraints at the step points are Newton-converged algebraic
/// equations, met only to the Newton tolerance: this is what `polish_algebraic` removes
/// (and shows that the round-off test above can fail).
#[test]
fn without_polishing_constraints_are_at_the_newton_tolerance() {
    let rtol = 1e-10;
    let options = Options {
        method: mbd_runtime::Method::Bdf(mbd_runtime::BdfOptions {
            polish_algebraic: false,
            ..Default::default()
        }),
        ..Options::with_tolerances(rtol, 1e-12)
    };
    let (worst_pos, worst_vel) = step_point_constraints(options, 2.0);
    println!("step points: |Φ| ≤ {worst_pos:e}, |Φ_q w| ≤ {worst_vel:e}");
    // The Newton stopping test leaves a remaining correction of at most 0.33 in the weighted
    // norm, i.e. a fraction of the tolerance (rtol·|x| + atol ≈ 1e-10 here). Measured:
    // |Φ| ≈ 1.3e-11, |Φ_q w| ≈ 1.4e-10 (the velocity scale √(gL) ≈ 3 m/s).
    assert!(worst_pos < 0.5 * rtol * L, "|Φ| = {worst_pos:e}");
    assert!(
        worst_vel < 5.0 * rtol * (G * L).sqrt(),
        "|Φ_q w| = {worst_vel:e}"
    );
    // Far above round-off (100 ε L² = 2.2e-14).
    assert!(
        worst_pos > 100.0 * f64::EPSILON * L * L,
        "|Φ| = {worst_pos:e}"
    );
}
