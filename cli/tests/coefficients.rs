//! `mbd bearing-coefficients` end to end: Table 1 at 50 Hz (derived in
//! compiler/src/analysis.rs and tests/reference/sdof_amb.toml: k_b = 5.7725e6 N/m,
//! c_b = 1.3578e4 N s/m), params, and errors.

use std::process::Command;

fn mbd(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mbd"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("mbd runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn table_1_at_50_hz_by_name_and_by_file() {
    for model in ["sdof_amb", "generated/models/sdof_amb.mbd"] {
        let (ok, out, err) = mbd(&["bearing-coefficients", model, "--freq", "50"]);
        assert!(ok, "{err}");
        let row = out
            .lines()
            .find(|l| l.starts_with("amb "))
            .expect("a row for amb");
        let cols: Vec<f64> = row
            .split_whitespace()
            .skip(1)
            .map(|c| c.parse().expect("a number"))
            .collect();
        assert_eq!(cols[0], 50.0);
        assert!((cols[1] / 5.7725e6 - 1.0).abs() < 1e-4, "k_b {}", cols[1]);
        assert!((cols[2] / 1.3578e4 - 1.0).abs() < 1e-4, "c_b {}", cols[2]);
    }
}

#[test]
fn params_change_the_coefficients_and_several_frequencies_give_several_rows() {
    // c_b grows with K_d: k_i A_s A_a K_d/(1 + T_d² ω²) is its derivative part.
    let (_, base, _) = mbd(&["bearing-coefficients", "sdof_amb", "--freq", "50"]);
    let (ok, more, err) = mbd(&[
        "bearing-coefficients",
        "sdof_amb",
        "--freq",
        "50",
        "--set",
        "Kd=0.002",
    ]);
    assert!(ok, "{err}");
    let damping = |out: &str| -> f64 {
        out.lines()
            .nth(1)
            .and_then(|l| l.split_whitespace().nth(3))
            .and_then(|c| c.parse().ok())
            .expect("c_b")
    };
    let w = 2.0 * std::f64::consts::PI * 50.0;
    let expected = 133.0 * 3.33e4 * 4.0 * 0.001 / (1.0 + (0.0016 * w).powi(2));
    assert!(((damping(&more) - damping(&base)) / expected - 1.0).abs() < 1e-5);
    let (ok, out, _) = mbd(&[
        "bearing-coefficients",
        "maglev_pump",
        "--freq",
        "10,50",
        "--bearing",
        "amb_back_z",
    ]);
    assert!(ok);
    assert_eq!(
        out.lines().filter(|l| l.starts_with("amb_back_z")).count(),
        2
    );
}

#[test]
fn unknown_bearings_params_and_models_are_clear_errors() {
    let (ok, out, err) = mbd(&[
        "bearing-coefficients",
        "sdof_amb",
        "--freq",
        "50",
        "--bearing",
        "x",
    ]);
    assert!(!ok && out.is_empty());
    assert!(err.contains("no bearing `x` (bearings: amb)"), "{err}");
    let (ok, _, err) = mbd(&[
        "bearing-coefficients",
        "sdof_amb",
        "--freq",
        "50",
        "--set",
        "Kq=1",
    ]);
    assert!(!ok && err.contains("no param `Kq`"), "{err}");
    let (ok, _, err) = mbd(&["bearing-coefficients", "nothing", "--freq", "50"]);
    assert!(!ok && err.contains("compiled models are"), "{err}");
    let (ok, _, err) = mbd(&["bearing-coefficients", "sdof_amb", "--freq", "-3"]);
    assert!(!ok && err.contains("frequency"), "{err}");
}
