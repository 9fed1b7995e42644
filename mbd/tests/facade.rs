//! A crate that depends on `mbd` compiles a model with `mbd::model!` and integrates it; the
//! compiled model is the interpreter's model of the same file.

use mbd::{Integrator, Model, Options, Solution};

mbd::model!("../compiler/macros/tests/double_pendulum.mbd");

#[test]
fn a_model_compiled_through_the_facade_is_the_interpreted_model_and_integrates() {
    let compiled = double_pendulum::model(&double_pendulum::Params::default()).expect("pattern");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../compiler/macros/tests/double_pendulum.mbd"
    );
    let text = std::fs::read_to_string(path).expect("the model file");
    let checked = mbd_compiler::check_source(&mbd_compiler::Source::new("double_pendulum", text))
        .unwrap_or_else(|_| panic!("the model checks"));
    let i = mbd_compiler::interpretable(&checked).expect("lowers");
    let interpreted = mbd::runtime::Assembled::new(i.layout, i.kernels).expect("a valid layout");
    // At a state away from the initial one, both residuals agree to round-off.
    let n = compiled.n_unknowns();
    let (y0, _) = compiled.initial(0.0).expect("initial values");
    let y: Vec<f64> = y0
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.01 * (i as f64).sin())
        .collect();
    let yp: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64).cos()).collect();
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    compiled.residual(0.3, &y, &yp, &mut a);
    interpreted.residual(0.3, &y, &yp, &mut b);
    for (x, z) in a.iter().zip(&b) {
        assert!((x - z).abs() <= 1e-12 * (1.0 + z.abs()), "{x} against {z}");
    }
    let mut integrator =
        Integrator::new(compiled, 0.0, Options::with_tolerances(1e-8, 1e-10)).expect("starts");
    let mut solution = Solution::default();
    integrator
        .run(&[0.5, 1.0], &mut solution, None)
        .expect("the run completes");
    assert_eq!(solution.output_names, ["tip_x", "tip_z"]);
    // The links are 0.4 m long: the tip stays within 0.8 m of the shoulder.
    for out in &solution.outputs {
        assert!(out[0].hypot(out[1]) <= 0.8 + 1e-9, "{out:?}");
    }
}
