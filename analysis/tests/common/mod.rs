//! What the analysis tests share: a model from its text, interpreted, and consistent rates to
//! start a run from a state of one's choosing. Each test binary includes this module
//! (`mod common;`).

#![allow(dead_code, reason = "each test binary uses a part")]

use mbd_runtime::Model;

/// A model from its text (named `test.mbd` in diagnostics), checked, lowered and interpreted.
pub fn interpreted(text: &str) -> Box<dyn Model> {
    let source = mbd_compiler::Source::new("test.mbd", text);
    let checked = mbd_compiler::check_source(&source)
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&checked).expect("lowered");
    Box::new(mbd_runtime::Assembled::new(i.layout, i.kernels).expect("assembled"))
}

/// The rates y' that make `model` consistent at (t, y): the models' residuals are affine in y'
/// (a multibody DAE's M(q) v̇ and q̇ − v, a loop's ẋ), F(t, y, y') = F(t, y, 0) + E y' with
/// E = ∂F/∂y', so y' solves E y' = −F(t, y, 0). E is singular (the algebraic unknowns have
/// no rate, and a quaternion's inertia has none along the quaternion), so y' is its
/// minimum-norm least-squares solution over the columns E has, by the pseudo-inverse. Whether
/// that makes (y, y') consistent (a y that breaks an algebraic row or a constraint has no such
/// y') is for the integrator's check of its initial values to say ([`mbd_runtime::Options`]'s
/// `check_initial`, on by default).
pub fn consistent_rates(model: &impl Model, t: f64, y: &[f64]) -> Vec<f64> {
    let n = model.n_unknowns();
    let zero = vec![0.0; n];
    let mut r = vec![0.0; n];
    model.residual(t, y, &zero, &mut r);
    // E in the pattern: from the model's parts, or (∂F/∂y + ∂F/∂y') − ∂F/∂y.
    let p = model.pattern();
    let (mut a, mut rates) = (vec![0.0; p.nnz()], vec![0.0; p.nnz()]);
    if !model.jacobian_parts(t, y, &zero, &mut a, &mut rates) {
        model.jacobian(t, y, &zero, 0.0, &mut a);
        model.jacobian(t, y, &zero, 1.0, &mut rates);
        for (e, a) in rates.iter_mut().zip(&a) {
            *e -= a;
        }
    }
    let mut e = faer::Mat::<f64>::zeros(n, n);
    for col in 0..n {
        for k in p.col_range(col) {
            e[(p.row_idx()[k], col)] = rates[k];
        }
    }
    let cols: Vec<usize> = (0..n)
        .filter(|&j| (0..n).any(|i| e[(i, j)] != 0.0))
        .collect();
    let sub = faer::Mat::<f64>::from_fn(n, cols.len(), |i, c| e[(i, cols[c])]);
    let rhs = faer::Mat::<f64>::from_fn(n, 1, |i, _| -r[i]);
    let x = sub.svd().expect("an SVD of E").pseudoinverse() * &rhs;
    let mut yp = vec![0.0; n];
    for (c, &j) in cols.iter().enumerate() {
        yp[j] = x[(c, 0)];
    }
    yp
}
