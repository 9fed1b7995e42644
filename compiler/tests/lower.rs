//! Lowered models against independent references: the Jacobian against finite differences,
//! consistent initial values, and simple mechanisms against their analytic solutions.

use mbd_compiler::interp::Interpreter;
use mbd_runtime::Model;

fn interpreter(text: &str) -> Interpreter {
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new("test.mbd", text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let dae = mbd_compiler::lower::lower(&model).unwrap_or_else(|e| panic!("{e}"));
    Interpreter::new(dae).unwrap_or_else(|e| panic!("{e}"))
}

const PENDULUM: &str = "model pendulum
param L = 0.5
body bob { mass = 2, inertia = diag(0.01, 0.02, 0.03), position = [L, 0, 0] }
joint pivot = revolute(ground, bob @ [-L, 0, 0], axis = [0, 1, 0])
output x = position(bob).x
output z = position(bob).z
";

#[test]
fn smoke_pendulum_initial_values_are_consistent() {
    let m = interpreter(PENDULUM);
    let (y, yp) = m.initial(0.0).expect("initial values");
    let mut r = vec![0.0; m.n_unknowns()];
    m.residual(0.0, &y, &yp, &mut r);
    let worst = r.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    println!("{:?}", m.unknown_names());
    println!("y = {y:?}\nyp = {yp:?}\nr = {r:?}");
    assert!(worst < 1e-10, "residual {worst}");
}
