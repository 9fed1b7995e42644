//! Bad numbers from a model never panic the integrator: random models with exploding,
//! vanishing, NaN or infinite residuals and wrong Jacobians always end in `Ok` or a
//! structured error.

mod common;

use common::Simple;
use mbd_runtime::{Integrator, Options, Solution, SolverChoice};
use proptest::prelude::*;

/// `y₀' = a y₀ + b y₁²`, `0 = s (y₁ − y₀) + bad(t)`: `a` may make it explode, `s` scales
/// the algebraic row by up to 10^±300, and past `t_bad` the residual turns into `p[4]`
/// (NaN, ±∞ or a huge number); the Jacobian is multiplied by `jf` (possibly wrong).
fn model(a: f64, b: f64, s: f64, t_bad: f64, bad: f64, jf: f64) -> Simple {
    fn res(p: &[f64], t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) {
        r[0] = yp[0] - p[0] * y[0] - p[1] * y[1] * y[1];
        r[1] = p[2] * (y[1] - y[0]);
        if t > p[3] {
            r[1] += p[4];
        }
    }
    fn jac(
        p: &[f64],
        _t: f64,
        y: &[f64],
        _yp: &[f64],
        cj: f64,
        set: &mut dyn FnMut(usize, usize, f64),
    ) {
        let jf = p[5];
        set(0, 0, jf * (cj - p[0]));
        set(0, 1, jf * (-2.0 * p[1] * y[1]));
        set(1, 0, jf * (-p[2]));
        set(1, 1, jf * p[2]);
    }
    // y(0) = (1, 1) is consistent: y1 = y0; y0'(0) = a + b.
    Simple::new(&["y0", "y1"], res, jac, vec![1.0, 1.0], vec![a + b, 0.0])
        .algebraic(&[1])
        .params(
            &["a", "b", "s", "t_bad", "bad", "jf"],
            &[a, b, s, t_bad, bad, jf],
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn no_model_numbers_panic_the_integrator(
        a in -50.0f64..50.0,
        b in -5.0f64..5.0,
        s_exp in -300i32..300,
        t_bad in 0.0f64..2.0,
        bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, 0.0]),
        jf in prop::sample::select(vec![1.0, -1.0, 1e-10, 1e10, 0.0]),
        sparse in any::<bool>(),
        rtol_exp in -10i32..-2,
    ) {
        let s = 10f64.powi(s_exp);
        let options = Options {
            max_steps: 2000,
            solver: if sparse { SolverChoice::Sparse } else { SolverChoice::Dense },
            ..Options::with_tolerances(10f64.powi(rtol_exp), 1e-8)
        };
        let mut sol = Solution::new();
        let result = Integrator::new(model(a, b, s, t_bad, bad, jf), 0.0, options)
            .and_then(|mut i| i.run(&common::linspace(0.0, 2.0, 20), &mut sol, None));
        if let Err(e) = &result {
            // Every error renders to a message.
            prop_assert!(!e.to_string().is_empty());
        }
        // Rows handed over are finite numbers or the run stopped before them.
        for y in &sol.y {
            prop_assert!(y.iter().all(|v| v.is_finite()), "{y:?}");
        }
    }
}
