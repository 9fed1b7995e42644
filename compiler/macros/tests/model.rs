//! The proc-macro compiles a model in place; the result is a working `Model`.

use mbd_runtime::Model;

mbd_macros::model!("tests/double_pendulum.mbd");

#[test]
fn the_macro_builds_a_model_with_consistent_initial_values() {
    let mut params = double_pendulum::Params::default();
    assert!(
        params.set("m2", f64::NAN).is_err(),
        "non-finite values are refused"
    );
    assert!(
        params.set("nope", 1.0).is_err(),
        "unknown names are refused"
    );
    params.set("m2", 0.7).expect("a known param");
    let model = double_pendulum::model(&params).expect("pattern");
    let (y, yp) = model.initial(0.0).expect("initial values");
    let mut r = vec![0.0; model.n_unknowns()];
    model.residual(0.0, &y, &yp, &mut r);
    assert!(r.iter().all(|x| x.abs() < 1e-10), "{r:?}");
    assert_eq!(model.output_names(), ["tip_x", "tip_z"]);
}
