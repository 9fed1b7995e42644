//! The unbalance response against closed forms, derived beside each expected value.

mod common;

use mbd_analysis::unbalance::{load, peaks, response};
use mbd_analysis::{Complex, Input, OperatingPoint, Reduction, StateSpace};
use mbd_runtime::Model;

/// A model from its text, interpreted.
fn model(text: &str) -> Box<dyn Model> {
    common::interpreted(text)
}

// A rigid rotor (m = 10 kg) on two isotropic supports (k = 1e6 N/m, c = 200 N s/m each, at
// x = ±0.2 m), an unbalance U = 1e-4 kg m at its centre of mass, no gravity. The unbalance's
// force U Ω² turns with the rotor; at the centre it drives the cylindrical mode alone (no
// moment), so the centre's orbit is a circle of radius
//
// ```text
// |y| = U Ω² / |2k − m Ω² + 2i c Ω|,
// ```
//
// peaking near Ω = √(2k/m) = 447.2 rad/s (4270.6 rpm); its phase lags the force by
// atan2(2cΩ, 2k − mΩ²): arg ŷ = −that for the unbalance along y at t = 0.
use common::UNBALANCED_ROTOR as ROTOR;

#[test]
fn a_rigid_rotors_synchronous_orbit_is_the_single_mass_response() {
    let (m, k, c, u) = (10.0f64, 1e6f64, 200.0f64, 1e-4f64);
    let mut speeds = Vec::new();
    let mut amplitudes = Vec::new();
    for rpm in (20..=60).map(|i| 100.0 * i as f64) {
        let mut model = model(ROTOR);
        model.set_params(&[("speed", rpm)]).unwrap();
        assert!(model.switch_unbalances(false));
        let mut op = OperatingPoint::find(model).unwrap();
        let q = load(&mut op).unwrap();
        let y = response(&op, &q).unwrap();
        let omega = rpm * std::f64::consts::PI / 30.0;
        let denominator = mbd_analysis::Complex::new(2.0 * k - m * omega * omega, 2.0 * c * omega);
        let expected = u * omega * omega / denominator.norm();
        assert!(
            (y[0].norm() - expected).abs() < 1e-9 * expected,
            "at {rpm} rpm: {} against {expected}",
            y[0].norm()
        );
        // A circle: z lags y by a quarter turn.
        assert!((y[1].norm() - expected).abs() < 1e-9 * expected);
        let lag = (y[1] / y[0]).arg();
        assert!((lag + std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{lag}");
        // The phase: the response lags the force (along y at t = 0).
        let phase = -(2.0 * c * omega).atan2(2.0 * k - m * omega * omega);
        assert!(
            (y[0].arg() - phase).abs() < 1e-9,
            "{} against {phase}",
            y[0].arg()
        );
        speeds.push(rpm);
        amplitudes.push(y[0].norm());
    }
    // The peak and its amplification factor: for light damping ζ = c/√(2km)·… the half-power
    // width gives AF ≈ 1/(2ζ) with ζ = 2c/(2√(2k m)) = 0.0447, AF ≈ 11.2 (the grid of 100 rpm
    // resolves the width of about 380 rpm only roughly: within 10 %).
    let found = peaks(&speeds, &amplitudes, Some((2500.0, 3500.0)));
    assert_eq!(found.len(), 1, "{found:?}");
    let peak = &found[0];
    let zeta = 2.0 * c / (2.0 * (2.0 * k * m).sqrt());
    let natural = (2.0 * k / m).sqrt() * 30.0 / std::f64::consts::PI;
    // The peak of the displacement response of an unbalance lies at ω_n/√(1 − 2ζ²).
    let at = natural / (1.0 - 2.0 * zeta * zeta).sqrt();
    assert!(
        (peak.speed - at).abs() < 0.01 * at,
        "{} against {at}",
        peak.speed
    );
    let af = peak.amplification.unwrap();
    assert!(
        (af - 1.0 / (2.0 * zeta)).abs() < 0.1 / (2.0 * zeta),
        "AF {af}"
    );
    // Above the operating range: the margin required is min(26, 10 + 17(1 − 1/(AF − 1.5)))
    // and the actual one (N_c − 3500)/3500.
    let required: f64 = (10.0 + 17.0 * (1.0 - 1.0 / (af - 1.5))).min(26.0);
    assert!((peak.required_margin.unwrap() - required).abs() < 1e-12);
    assert!((peak.actual_margin.unwrap() - 100.0 * (peak.speed - 3500.0) / 3500.0).abs() < 1e-9);
}

/// `response` solves the linearised DAE at iΩ directly; the state space of the reduction
/// gives the same response as C (iΩI − A_r)⁻¹ B u + D u, with the load's cos and sin parts
/// as its two inputs and u = [1, −i] (module docs of `unbalance`). The two share only the
/// Jacobians and the output differences, so their agreement (to the differences' 1e-10 and
/// the two LUs' round-off) checks the reduction's elimination of the multipliers and control
/// signals and the direct solve against each other. On the pump at 3000 rpm: every output
/// responding more than 1e-6 of the largest, to 1e-7 of it.
#[test]
fn the_direct_response_is_the_state_spaces() {
    let mut pump = model(common::PUMP);
    pump.set_params(&[("speed_rpm", 3000.0)]).unwrap();
    assert!(pump.switch_unbalances(false));
    let mut op = OperatingPoint::find(pump).unwrap();
    let r = Reduction::new(&op).unwrap();
    let q = load(&mut op).unwrap();
    let direct = response(&op, &q).unwrap();
    let inputs = [
        Input::Load {
            vector: q.iter().map(|z| z.re).collect(),
            name: "cos".into(),
        },
        Input::Load {
            vector: q.iter().map(|z| -z.im).collect(),
            name: "sin".into(),
        },
    ];
    let ss = StateSpace::new(&op, &r, &inputs).unwrap();
    let reduced = ss
        .frequency_response(op.spin, &[Complex::new(1.0, 0.0), Complex::new(0.0, -1.0)])
        .unwrap();
    let largest = direct.iter().map(|z| z.norm()).fold(0.0, f64::max);
    assert!(largest > 0.0);
    let mut compared = 0;
    for (i, (a, b)) in direct.iter().zip(&reduced).enumerate() {
        if a.norm().max(b.norm()) > 1e-6 * largest {
            compared += 1;
            assert!(
                (a - b).norm() < 1e-7 * largest,
                "output {} ({}): {a} directly, {b} from the state space",
                i,
                ss.outputs[i]
            );
        }
    }
    assert!(compared >= 4, "{compared} outputs respond");
}
