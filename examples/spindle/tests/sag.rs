//! The spindle at rest hangs in its bearings with the static sag of the closed loop.

use mbd_runtime::{Integrator, Model, Options, Solution};
use spindle::spindle;

/// Each radial bearing carries half the weight (they sit symmetrically about the centre of
/// mass). At steady state the loop's gain is G_c(0) = Kp + Ki (the derivative path is zero),
/// so the bearing's net stiffness is k_i A_s A_a (Kp + Ki) − k_x and the rotor sags by
/// (m g / 2) / (k_i A_s A_a (Kp + Ki) − k_x) = 39.24 / (133 · 3.33e4 · 4 · 5.25 − 8.9e5)
/// = 4.2598e-7 m. The slowest closed-loop pole is near −(1/Ti)(1 + Ki/Kp) ≈ −13 /s, so 3 s
/// settle it to e⁻³⁹.
#[test]
fn the_spindle_at_rest_sags_by_the_closed_loop_static_stiffness() {
    let mut model = spindle::model(&spindle::Params::default()).expect("the pattern builds");
    model.set_param("speed_rpm", 0.0).expect("a param");
    model.set_param("unbalance", 0.0).expect("a param");
    let mut integrator =
        Integrator::new(model, 0.0, Options::with_tolerances(1e-8, 1e-12)).expect("initialises");
    let mut solution = Solution::default();
    integrator
        .run(&[3.0], &mut solution, None)
        .expect("the run completes");
    let gap = |name: &str| {
        let k = solution
            .output_names
            .iter()
            .position(|n| n == name)
            .expect("an output");
        solution.outputs[0][k]
    };
    let (m, g) = (8.0, 9.81);
    let stiffness = 133.0 * 3.33e4 * 4.0 * (0.25 + 5.0) - 8.9e5;
    let sag = m * g / 2.0 / stiffness;
    for name in ["front_z", "back_z"] {
        let z = gap(name);
        assert!(
            (z + sag).abs() <= 1e-4 * sag,
            "{name}: {z:e} against −{sag:e}"
        );
    }
    for name in ["front_y", "back_y", "axial"] {
        assert!(gap(name).abs() <= 1e-4 * sag, "{name}: {:e}", gap(name));
    }
}
