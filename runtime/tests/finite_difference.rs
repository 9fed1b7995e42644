//! The finite-difference adapter against hand-derived Jacobians at random points (property
//! tests), with column grouping on a banded pattern; and a run with it.

mod common;

use common::chain::Chain;
use mbd_runtime::{FiniteDifference, Integrator, Model, Options, Solution};
use proptest::prelude::*;

/// Max over entries of |fd − exact| / (1 + max |exact| in its row): forward differences
/// are accurate relative to the size of the residual, i.e. of the row.
fn compare<M: Model>(
    exact: &M,
    fd: &FiniteDifference<M>,
    t: f64,
    y: &[f64],
    yp: &[f64],
    cj: f64,
) -> f64 {
    let p = exact.pattern();
    let mut a = vec![0.0; p.nnz()];
    exact.jacobian(t, y, yp, cj, &mut a);
    let q = fd.pattern();
    let mut b = vec![0.0; q.nnz()];
    fd.jacobian(t, y, yp, cj, &mut b);
    let mut row_max = vec![0.0f64; p.n_rows()];
    for col in 0..p.n_cols() {
        for k in p.col_range(col) {
            let row = p.row_idx()[k];
            row_max[row] = row_max[row].max(a[k].abs());
        }
    }
    let mut worst = 0.0f64;
    for col in 0..p.n_cols() {
        for k in p.col_range(col) {
            let row = p.row_idx()[k];
            let kb = q.find(row, col).expect("fd pattern covers the exact one");
            worst = worst.max((a[k] - b[kb]).abs() / (1.0 + row_max[row]));
        }
    }
    worst
}

proptest! {
    #[test]
    fn pendulum_fd_matches_the_symbolic_jacobian(
        q in prop::collection::vec(-2.0f64..2.0, 6),
        qp in prop::collection::vec(-2.0f64..2.0, 6),
        cj in 0.1f64..1e4,
    ) {
        let fd = FiniteDifference::dense(common::pendulum());
        let err = compare(&common::pendulum(), &fd, 0.3, &q, &qp, cj);
        // Forward differences: error ~ √ε · (second derivative) · scale ≈ 1e-7 relative.
        prop_assert!(err < 1e-6, "error {err:e}");
    }

    #[test]
    fn chain_fd_with_grouped_columns_matches(
        y in prop::collection::vec(-1.0f64..1.0, 40),
        cj in 0.1f64..1e3,
    ) {
        let fd = FiniteDifference::new(Chain::new(20));
        // The chain's pattern has bandwidth 3 on each side (interleaved x, v): at most 7
        // column groups instead of 40 residual evaluations.
        prop_assert!(fd.n_groups() <= 7, "{} groups", fd.n_groups());
        let yp = vec![0.0; 40];
        let err = compare(&Chain::new(20), &fd, 0.1, &y, &yp, cj);
        prop_assert!(err < 1e-6, "error {err:e}");
    }
}

#[test]
fn integrating_with_the_fd_jacobian_gives_the_same_solution() {
    let times = common::linspace(0.0, 2.0, 10);
    let opts = Options::with_tolerances(1e-8, 1e-10);
    let mut exact = Solution::new();
    Integrator::new(common::pendulum(), 0.0, opts.clone())
        .unwrap()
        .run(&times, &mut exact, None)
        .unwrap();
    let mut fd = Solution::new();
    Integrator::new(FiniteDifference::dense(common::pendulum()), 0.0, opts)
        .unwrap()
        .run(&times, &mut fd, None)
        .unwrap();
    for (a, b) in exact.y.iter().zip(&fd.y) {
        for i in 0..4 {
            // Both runs are within their global error (~1e-7, see pendulum.rs) of the truth.
            assert!((a[i] - b[i]).abs() < 1e-6, "{a:?} vs {b:?}");
        }
    }
}
