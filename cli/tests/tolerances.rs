//! Tolerances near round-off (issue 21, item 5): a spinning Jeffcott rotor runs at rtol 1e-9,
//! atol 1e-14 with both methods and agrees with looser runs, and a relative tolerance below what
//! double precision can reach is refused up front with the reason.

use std::path::Path;

#[path = "common/scratch.rs"]
mod scratch;
use scratch::{Scratch, mbd};

/// A Jeffcott rotor: a 10 kg disk at the middle of a steel shaft (4 elements) pinned at both
/// ends, spinning at 150 rad/s (below its critical speed, about 184 rad/s, so `mbd simulate`
/// integrates it in the model's own, inertial unknowns), an unbalance on the disk and a
/// damper at it. The pins are spherical joints: index-2 multipliers.
const JEFFCOTT: &str = "model jeffcott
param speed = 150 { unit = \"rad/s\" }
material steel { E = 2.1e11, nu = 0.3, rho = 7850 }
gravity [0, 0, 0]
shaft rotor {
  material = steel
  section { length = 0.6, diameter = 0.02, elements = 4 }
  disk wheel @ 0.3 { mass = 10, ip = 0.05, id = 0.025 }
  spin = speed
  damping = 2e-5
}
joint left = spherical(ground, rotor @ 0)
joint right = spherical(ground @ [0.6, 0, 0], rotor @ 0.6)
mount damper = bushing(wheel, ground @ [0.3, 0, 0]) { stiffness = [0, 0, 0], damping = [0, 200, 200] }
unbalance u on wheel { amount = 1e-4 }
output y = position(wheel).y
output z = position(wheel).z
";

/// The disk's `(y, z)` rows of a run of the Jeffcott rotor over 20 ms (a row every ms) by
/// `method` at `rtol`, `atol`.
fn whirl(dir: &Path, method: &str, rtol: &str, atol: &str) -> Vec<[f64; 2]> {
    let out = format!("{method}_{rtol}.csv");
    let (code, stdout, stderr) = mbd(
        dir,
        &[
            "simulate",
            "jeffcott.mbd",
            "--t-end",
            "0.02",
            "--dt-out",
            "1e-3",
            "--method",
            method,
            "--rtol",
            rtol,
            "--atol",
            atol,
            "--out",
            &out,
        ],
    );
    assert_eq!(
        code, 0,
        "{method} at rtol {rtol}, atol {atol}:\n{stdout}\n{stderr}"
    );
    let text = std::fs::read_to_string(dir.join(&out)).expect("the CSV file");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,y,z"));
    let rows: Vec<[f64; 2]> = lines
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            [v[1], v[2]]
        })
        .collect();
    assert_eq!(rows.len(), 21, "{text}");
    rows
}

/// The largest difference between two runs' rows.
fn largest_difference(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| [(p[0] - q[0]).abs(), (p[1] - q[1]).abs()])
        .fold(0.0, f64::max)
}

/// The bug: at rtol 1e-9, atol 1e-14 (Radau IIA works with atol' = 1e-12) the multipliers of
/// the pins and the axial velocities of the shaft's light nodes carry more round-off than
/// their absolute tolerance asks for (a pin's multiplier answers the positions' ulps over the
/// step; a 0.37 kg node between axial springs of 4.4e8 N/m gets 2.4e-8 N of force noise from
/// the ulps of its 0.3 m position). Newton stalled on that noise, every step was cut, and
/// Radau IIA stopped with "Newton iteration diverged" at t = 9.3e-4 s, h = 1.1e-7 s. The
/// Newton test now counts a correction only above its estimated round-off.
#[test]
fn a_jeffcott_rotor_runs_at_tolerances_near_round_off_with_both_methods() {
    let dir = Scratch::new("jeffcott");
    dir.write("jeffcott.mbd", JEFFCOTT);
    let tight_bdf = whirl(&dir.0, "bdf", "1e-9", "1e-14");
    let tight_radau = whirl(&dir.0, "radau", "1e-9", "1e-14");
    let loose_bdf = whirl(&dir.0, "bdf", "1e-7", "1e-12");
    let loose_radau = whirl(&dir.0, "radau", "1e-7", "1e-12");
    // The whirl builds up from rest towards its steady radius
    // m e Ω² / |k − M Ω² + i c Ω| ≈ 1e-4 · 150² / |3.66e5 − 11 · 150² + i 200 · 150| = 18 µm
    // (k = 48 E I / L³ of the pinned shaft at mid-span, M the disk and the shaft's moving
    // nodes), decaying at c/2M = 9 /s: 9.7 µm at most over these 20 ms.
    let amplitude = tight_radau
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        (5e-6..15e-6).contains(&amplitude),
        "whirl amplitude {amplitude:e}"
    );
    // A run at rtol 1e-7 is good to about rtol times the motion, 1e-12 m (measured: BDF
    // 2.7e-13, Radau 6.0e-14 from the tight Radau run); the two tight runs agree with each
    // other as closely (measured 3.2e-13: the tight BDF run's own error).
    let bound = 1e-7 * amplitude;
    for (what, run, reference) in [
        (
            "BDF at 1e-7 against Radau at 1e-9",
            &loose_bdf,
            &tight_radau,
        ),
        (
            "Radau at 1e-7 against Radau at 1e-9",
            &loose_radau,
            &tight_radau,
        ),
        ("BDF at 1e-7 against BDF at 1e-9", &loose_bdf, &tight_bdf),
        (
            "BDF at 1e-9 against Radau at 1e-9",
            &tight_bdf,
            &tight_radau,
        ),
    ] {
        let difference = largest_difference(run, reference);
        assert!(
            difference <= bound,
            "{what}: {difference:e} m apart, bound {bound:e} m"
        );
    }
}

/// A relative tolerance below 100 ε asks for less than the unknowns' own rounding errors: it
/// is refused before anything runs, with the reason and the smallest one accepted; 100 ε
/// itself runs.
#[test]
fn a_relative_tolerance_below_round_off_is_refused_with_the_reason() {
    let dir = Scratch::new("refused");
    dir.write("jeffcott.mbd", JEFFCOTT);
    for rtol in ["1e-15", "2e-14", "1e-17"] {
        let (code, stdout, stderr) = mbd(
            &dir.0,
            &[
                "simulate",
                "jeffcott.mbd",
                "--t-end",
                "1e-3",
                "--rtol",
                rtol,
            ],
        );
        assert_eq!(code, 1, "{stdout}\n{stderr}");
        assert!(
            stderr.contains(&format!(
                "--rtol {rtol} asks for more than double precision"
            )) && stderr.contains("2.2e-14 (100 ε)")
                && stderr.contains("rounding errors of the unknowns themselves"),
            "{stderr}"
        );
        assert!(stdout.is_empty(), "{stdout}");
        assert!(!dir.0.join("jeffcott.csv").exists(), "nothing is written");
    }
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "jeffcott.mbd",
            "--t-end",
            "1e-4",
            "--rtol",
            "2.3e-14",
            "--method",
            "radau",
        ],
    );
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let (code, _, stderr) = mbd(
        &dir.0,
        &["pump", "--rtol", "1e-15", "--out", "pump-results"],
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("--rtol 1e-15 asks for more"), "{stderr}");
    assert!(!dir.0.join("pump-results").exists());
}
