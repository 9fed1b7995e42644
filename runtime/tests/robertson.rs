//! Robertson's chemical kinetics as an index-1 DAE against published reference values, and
//! against the counters of SUNDIALS IDA's own `idaRoberts_dns` example.

mod common;

use mbd_runtime::{Integrator, Options, Solution, Tolerance};

fn solve(times: &[f64], rtol: f64, atol: Tolerance) -> (Solution, mbd_runtime::Statistics) {
    let mut options = Options {
        rtol,
        atol,
        ..Options::default()
    };
    options.max_steps = 100_000;
    let mut integrator = Integrator::new(common::robertson(), 0.0, options).unwrap();
    let mut sol = Solution::new();
    integrator.run(times, &mut sol, None).unwrap();
    (sol, integrator.stats())
}

/// Mazzia & Magherini, *Test Set for IVP Solvers* (release 2.4), problem ROBER, reference
/// solution at t = 1e11.
const REF_1E11: [f64; 3] = [
    0.208_334_014_970_125_5e-7,
    0.833_336_077_033_471_3e-13,
    0.999_999_979_166_505,
];

#[test]
fn matches_the_reference_at_t_40() {
    let (sol, stats) = solve(
        &[0.4, 4.0, 40.0],
        1e-10,
        Tolerance::Vector(vec![1e-14, 1e-18, 1e-14]),
    );
    let y = &sol.y[2];
    println!("t = 40: {y:?}, {stats:?}");
    // Relative errors: the reference has 13 digits; a run at rtol 1e-10 gives about 8.
    for (i, (yi, reference)) in y.iter().zip(common::ROBERTSON_40).enumerate() {
        let rel = (yi - reference).abs() / reference;
        assert!(rel < 1e-7, "y{} = {yi} vs {reference}: rel {rel:e}", i + 1);
    }
    // The algebraic equation holds at round-off at the output time.
    assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-13);
}

#[test]
fn matches_the_reference_at_t_1e11() {
    let (sol, stats) = solve(&[1e11], 1e-10, Tolerance::Vector(vec![1e-20, 1e-24, 1e-14]));
    let y = &sol.y[0];
    println!("t = 1e11: {y:?}, {stats:?}");
    for i in 0..3 {
        let rel = (y[i] - REF_1E11[i]).abs() / REF_1E11[i];
        assert!(
            rel < 1e-5,
            "y{} = {:e} vs {:e}: rel {rel:e}",
            i + 1,
            y[i],
            REF_1E11[i]
        );
    }
}

/// IDA's `idaRoberts_dns` example (rtol 1e-4, atol (1e-8, 1e-6, 1e-6), outputs at
/// 0.4·10^k up to 4e10) prints y at each output to 5 digits and ends with 362 steps,
/// 537 residual evaluations, 60 Jacobian evaluations, 15 error test failures and 5 Newton
/// convergence failures (examples/ida/serial/idaRoberts_dns.out in SUNDIALS). Our rows must
/// agree with its printed digits to the tolerance, and our work within a small factor.
#[test]
fn agrees_with_ida_on_its_own_example() {
    let times: Vec<f64> = (0..12).map(|k| 0.4 * 10f64.powi(k)).collect();
    let (sol, stats) = solve(&times, 1e-4, Tolerance::Vector(vec![1e-8, 1e-6, 1e-6]));
    // (t, y1, y2, y3) as printed by idaRoberts_dns.
    let ida = [
        (4.0e-1, 9.8517e-01, 3.3864e-05, 1.4794e-02),
        (4.0e+0, 9.0553e-01, 2.2406e-05, 9.4452e-02),
        (4.0e+1, 7.1579e-01, 9.1838e-06, 2.8420e-01),
        (4.0e+2, 4.5044e-01, 3.2218e-06, 5.4956e-01),
        (4.0e+3, 1.8320e-01, 8.9444e-07, 8.1680e-01),
        (4.0e+4, 3.8992e-02, 1.6221e-07, 9.6101e-01),
        (4.0e+5, 4.9369e-03, 1.9842e-08, 9.9506e-01),
        (4.0e+6, 5.1674e-04, 2.0684e-09, 9.9948e-01),
        (4.0e+7, 5.2009e-05, 2.0805e-10, 9.9995e-01),
        (4.0e+8, 5.2012e-06, 2.0805e-11, 9.9999e-01),
        (4.0e+9, 5.1850e-07, 2.0740e-12, 1.0000e+00),
        (4.0e+10, 4.8641e-08, 1.9456e-13, 1.0000e+00),
    ];
    println!("stats at IDA's settings: {stats:?}");
    for (row, (t, y1, y2, y3)) in ida.iter().enumerate() {
        let y = &sol.y[row];
        println!("{t:e} {:.4e} {:.4e} {:.4e}", y[0], y[1], y[2]);
        assert_eq!(sol.t[row], *t);
        // Both codes run at rtol 1e-4 and differ in their error by up to ~10 rtol.
        assert!(
            (y[0] - y1).abs() <= 2e-3 * y1 + 1e-7,
            "t {t}: y1 {} vs {y1}",
            y[0]
        );
        assert!(
            (y[1] - y2).abs() <= 2e-3 * y2 + 1e-7,
            "t {t}: y2 {} vs {y2}",
            y[1]
        );
        assert!(
            (y[2] - y3).abs() <= 2e-3 * y3 + 1e-7,
            "t {t}: y3 {} vs {y3}",
            y[2]
        );
    }
    assert!(stats.steps < 2 * 362, "{stats:?}");
    assert!(stats.jacobian_evaluations < 3 * 60, "{stats:?}");
    // Pinned: any change to the step, order or Newton rules shows up here. IDA itself takes
    // 362 steps, 537 residuals, 60 Jacobians, 15 error test and 5 Newton failures.
    insta::assert_debug_snapshot!("robertson_ida_settings_stats", stats);
}
