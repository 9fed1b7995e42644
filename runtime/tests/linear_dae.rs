//! Convergence of the BDF integrator on a linear index-1 DAE with a closed-form solution:
//! at every forced maximum order, the global error falls as the tolerance falls.

mod common;

use mbd_runtime::{Integrator, Options, Solution};

/// Max-norm global error over 50 output times in (0, 10] against the closed form.
fn global_error(rtol: f64, max_order: usize) -> (f64, usize) {
    let mut options = Options::with_tolerances(rtol, rtol);
    options.max_order = max_order;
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
