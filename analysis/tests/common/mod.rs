//! What the analysis tests share: a model from its text, interpreted, and consistent rates to
//! start a run from a state of one's choosing. Each test binary includes this module
//! (`mod common;`).

#![allow(dead_code, unused_macros, reason = "each test binary uses a part")]

use mbd_runtime::Model;

/// The maglev pump's model text (`generated/models/maglev_pump.mbd`): 3000 rpm on the fixed
/// deck at its defaults.
pub const PUMP: &str = include_str!("../../../generated/models/maglev_pump.mbd");

/// The pump at its text's defaults, interpreted, its unbalances off (the linear analyses'
/// model: unbalances are their inputs, not part of the equilibrium).
pub fn pump_without_unbalances() -> Box<dyn Model> {
    let mut m = interpreted(PUMP);
    assert!(m.switch_unbalances(false));
    m
}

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

/// Inside `impl Model for Wrapper`, every method of [`Model`] but `residual`, `jacobian` and
/// `jacobian_parts`, forwarded to the field `$inner`: the rest of a test's wrapper that changes
/// a model's equations and nothing else (unknowns, outputs, params, description).
macro_rules! forward_all_but_equations {
    ($inner:ident) => {
        fn n_unknowns(&self) -> usize {
            self.$inner.n_unknowns()
        }
        fn pattern(&self) -> &mbd_runtime::CscPattern {
            self.$inner.pattern()
        }
        fn differential(&self) -> &[bool] {
            self.$inner.differential()
        }
        fn norm_groups(&self) -> Vec<std::ops::Range<usize>> {
            self.$inner.norm_groups()
        }
        fn kinematic_pairs(&self) -> Vec<(usize, usize)> {
            self.$inner.kinematic_pairs()
        }
        fn frame_names(&self) -> Vec<String> {
            self.$inner.frame_names()
        }
        fn frame_motion(&self, t: f64, motion: &mut [f64]) {
            self.$inner.frame_motion(t, motion)
        }
        fn initial(&self, t0: f64) -> Result<(Vec<f64>, Vec<f64>), mbd_runtime::ModelError> {
            self.$inner.initial(t0)
        }
        fn n_outputs(&self) -> usize {
            self.$inner.n_outputs()
        }
        fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
            self.$inner.outputs(t, y, yp, out)
        }
        fn unknown_names(&self) -> Vec<String> {
            self.$inner.unknown_names()
        }
        fn output_names(&self) -> Vec<String> {
            self.$inner.output_names()
        }
        fn param_names(&self) -> Vec<String> {
            self.$inner.param_names()
        }
        fn set_param(&mut self, name: &str, value: f64) -> Result<(), mbd_runtime::ParamError> {
            self.$inner.set_param(name, value)
        }
        fn set_params(&mut self, values: &[(&str, f64)]) -> Result<(), mbd_runtime::ParamError> {
            self.$inner.set_params(values)
        }
        fn culprit(&self, t: f64, y: &[f64], yp: &[f64]) -> Option<String> {
            self.$inner.culprit(t, y, yp)
        }
        fn switch_unbalances(&mut self, on: bool) -> bool {
            self.$inner.switch_unbalances(on)
        }
        fn description(&self) -> Option<&mbd_runtime::Description> {
            self.$inner.description()
        }
    };
}

#[allow(unused_imports, reason = "each test binary uses a part")]
pub(crate) use forward_all_but_equations;

/// A rigid rotor (m = 10 kg, I_p = 0.05, I_d = 0.1 kg m²) on two undamped isotropic supports
/// (k = 1e6 N/m at x = ±0.2 m), spinning at its param `speed` (rpm), no gravity: the closed
/// forms' rotor (each test derives what it expects of it beside the test).
pub const RIGID_ROTOR: &str = "
model rigid_rotor
param speed = 0 { unit = \"rpm\" }
gravity [0, 0, 0]
body rotor { mass = 10, inertia = diag(0.05, 0.1, 0.1), angular_velocity = [speed*2*pi/60, 0, 0] }
mount front = bushing(rotor @ [0.2, 0, 0], ground @ [0.2, 0, 0]) { stiffness = [1e6, 1e6, 1e6] }
mount back = bushing(rotor @ [-0.2, 0, 0], ground @ [-0.2, 0, 0]) { stiffness = [1e6, 1e6, 1e6] }
output y = position(rotor).y
";

/// A rigid rotor (m = 10 kg, I_p = 0.05, I_d = 0.1 kg m²) on two damped isotropic supports
/// (k = 1e6 N/m, c = 200 N s/m each, at x = ±0.2 m) with an unbalance U = 1e-4 kg m at its
/// centre of mass, spinning at its param `speed` (rpm), no gravity; outputs its centre's y and
/// z. The unbalance tests' rotor (each derives what it expects of it beside the test).
pub const UNBALANCED_ROTOR: &str = "
model unbalanced
param speed = 3000 { unit = \"rpm\" }
gravity [0, 0, 0]
body rotor { mass = 10, inertia = diag(0.05, 0.1, 0.1), angular_velocity = [speed*2*pi/60, 0, 0] }
mount front = bushing(rotor @ [0.2, 0, 0], ground @ [0.2, 0, 0]) { stiffness = [1e6, 1e6, 1e6], damping = [200, 200, 200] }
mount back = bushing(rotor @ [-0.2, 0, 0], ground @ [-0.2, 0, 0]) { stiffness = [1e6, 1e6, 1e6], damping = [200, 200, 200] }
unbalance u on rotor { amount = 1e-4, axis = [1, 0, 0] }
output y = position(rotor).y
output z = position(rotor).z
";
