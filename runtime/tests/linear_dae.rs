//! Convergence of the BDF integrator on a linear index-1 DAE with a closed-form solution:
//! at every forced maximum order, the global error falls as the tolerance falls.

mod common;

use mbd_runtime::{BdfOptions, Integrator, Method, Options, Solution};

/// Max-norm global error over 50 output times in (0, 10] against the closed form.
fn global_error(rtol: f64, max_order: usize) -> (f64, usize) {
    let mut options = Options::with_tolerances(rtol, rtol);
    options.method = Method::Bdf(BdfOptions {
        max_order,
        ..BdfOptions::default()
    });
    let mut integrator = Integrator::new(common::oscillator(), 0.0, options).unwrap();
    let mut sol = Solution::new();
    let times = common::linspace(0.0, 10.0, 50);
    integrator.run(&times, &mut sol, None).unwrap();
    let mut err = 0.0f64;
    for (t, y) in sol.t.iter().zip(&sol.y) {
        let exact = common::oscillator_exact(*t);
        for i in 0..3 {
            err = err.max((y[i] - exact[i]).abs());
        }
    }
    (err, integrator.stats().steps)
}

#[test]
fn global_error_tracks_the_tolerance_at_every_order() {
    let rtols = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];
    println!("max order | rtol | global error | steps");
    for order in 1..=5 {
        let mut errors = Vec::new();
        for &rtol in &rtols {
            let (err, steps) = global_error(rtol, order);
            println!("{order} | {rtol:.0e} | {err:.2e} | {steps}");
            errors.push(err);
        }
        // The error must fall with the tolerance: over the six decades it falls by at least
        // 10^(6 k/(k+1)) / 30 (local error control gives a global error ~ rtol^(k/(k+1)) for
        // order k; the 30 leaves room for the varying constants).
        let k = order as f64;
        let expected_fall = 10f64.powf(6.0 * k / (k + 1.0)) / 30.0;
        let fall = errors[0] / errors[6];
        assert!(
            fall >= expected_fall,
            "order {order}: error fell by {fall:.1e}, expected at least {expected_fall:.1e}: {errors:?}"
        );
        // And it never grows by much from one decade to the next.
        for w in errors.windows(2) {
            assert!(w[1] < 1.5 * w[0], "order {order}: {errors:?}");
        }
        // Higher orders reach the tolerance itself (within a factor): at rtol 1e-9 the
        // order-5 error is well below 1e-6.
        if order >= 3 {
            assert!(errors[6] < 1e-6, "order {order}: {errors:?}");
        }
    }
}

/// A linear index-2 DAE: `y₁' = y₂`, `0 = y₁ − sin t`. Differentiating the constraint once
/// gives `y₁' = cos t`, so `y₂ = cos t` is an index-2 algebraic unknown (out of the error
/// test); `y₁ = sin t`. Start: `y = (0, 1)`, `y' = (1, 0)`.
fn index2() -> common::Simple {
    fn res(_: &[f64], t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r[0] = yp[0] - y[1];
        r[1] = y[0] - t.sin();
    }
    fn jac(
        _: &[f64],
        _t: f64,
        _y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        set(0, 0, cj);
        set(0, 1, -1.0);
        set(1, 0, 1.0);
    }
    common::Simple::new(&["y1", "y2"], res, jac, vec![0.0, 1.0], vec![1.0, 0.0]).algebraic(&[1])
}

#[test]
fn index_two_linear_dae_converges_in_both_unknowns() {
    println!("max order | rtol | error y1 | error y2 | steps");
    for order in 1..=5 {
        let mut errors = Vec::new();
        let rtols = [1e-3, 1e-5, 1e-7, 1e-9];
        for rtol in rtols {
            let mut options = Options::with_tolerances(rtol, rtol);
            // The tables in the crate README are with polishing.
            options.method = Method::Bdf(BdfOptions {
                max_order: order,
                polish_algebraic: true,
                ..BdfOptions::default()
            });
            let mut integrator = Integrator::new(index2(), 0.0, options).unwrap();
            let mut sol = Solution::new();
            integrator
                .run(&common::linspace(0.0, 5.0, 25), &mut sol, None)
                .unwrap();
            let (mut e1, mut e2) = (0.0f64, 0.0f64);
            for (t, y) in sol.t.iter().zip(&sol.y) {
                e1 = e1.max((y[0] - t.sin()).abs());
                e2 = e2.max((y[1] - t.cos()).abs());
            }
            println!(
                "{order} | {rtol:.0e} | {e1:.2e} | {e2:.2e} | {}",
                integrator.stats().steps
            );
            errors.push((e1, e2));
        }
        // y1 is fixed by the constraint at the step points; between them (the output times)
        // it is interpolated, so its error is the interpolation (local) error: below rtol
        // (measured 0.25–0.35 rtol at order 1).
        for (e, rtol) in errors.iter().zip(rtols) {
            assert!(e.0 < rtol, "order {order}, rtol {rtol:e}: {errors:?}");
        }
        // y2 = y1' is the BDF derivative of an exact y1: its error falls with the step, i.e.
        // with the tolerance: over six decades of rtol by at least 10.
        assert!(
            errors[3].1 * 10.0 < errors[0].1,
            "order {order}: {errors:?}"
        );
    }
}
