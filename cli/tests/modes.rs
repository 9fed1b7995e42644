//! `mbd modes` and `mbd linear` end to end: what they print and write, and the inputs they
//! refuse.

#[path = "common/scratch.rs"]
mod scratch;

use scratch::{Scratch, mbd};

/// The SDOF bearing model, from the repository.
fn sdof() -> String {
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../generated/models/sdof_amb.mbd"
    )
    .to_string()
}

/// The rotating cantilever at 7 rev/s (420 rpm): its first bending pair, forward and
/// backward, at the study's frequency (7.0975 Hz at rest, README), the forward whirl decaying
/// at the rate the rotating damping gives, −(β ω₁²/2)(1 − Ω/ω₁) = −0.003005 /s with the nodes'
/// gyroscopic moments left out (cli/src/studies/cantilever.rs: −0.003019 with them, as here).
#[test]
fn the_cantilevers_first_whirls_are_the_studys() {
    let dir = Scratch::new("cantilever");
    let (code, out, err) = mbd(
        &dir.0,
        &[
            "modes",
            "rotating_cantilever",
            "--speed",
            "420",
            "--out",
            ".",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("stable: every mode decays"), "{out}");
    let csv = dir.read("rotating_cantilever_modes.csv");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (hz, sigma, whirl) = (column("frequency_hz"), column("sigma"), column("whirl"));
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let forward = rows.iter().find(|r| r[whirl] == "forward").unwrap();
    let backward = rows.iter().find(|r| r[whirl] == "backward").unwrap();
    for row in [forward, backward] {
        let f: f64 = row[hz].parse().unwrap();
        assert!((f - 7.0975).abs() < 2e-3, "{f} Hz");
    }
    let s: f64 = forward[sigma].parse().unwrap();
    assert!((s - -0.003019).abs() < 2e-5, "σ = {s}");
    assert!(dir.0.join("rotating_cantilever_shapes.svg").is_file());
}

/// `mbd linear` writes a MAT-file whose matrices have the sizes its table prints, and CSV
/// matrices numpy reads (one row per line, all rows as long).
#[test]
fn the_state_space_is_written_for_matlab_and_numpy() {
    let dir = Scratch::new("linear");
    let (code, out, err) = mbd(
        &dir.0,
        &[
            "linear",
            "rotating_cantilever",
            "--speed",
            "420",
            "--input",
            "force(beam[20]).z",
            "--out",
            ".",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    let mat = std::fs::read(dir.0.join("rotating_cantilever_ss.mat")).unwrap();
    let matrices = mat_v4(&mat);
    let names: Vec<&str> = matrices.iter().map(|m| m.0.as_str()).collect();
    assert_eq!(names, ["A", "B", "C", "D", "y0", "inputs", "outputs"]);
    let size = |name: &str| {
        matrices
            .iter()
            .find(|m| m.0 == name)
            .map(|m| (m.1, m.2))
            .unwrap()
    };
    let (k, _) = size("A");
    assert_eq!(size("A"), (k, k));
    assert_eq!(size("B"), (k, 1));
    assert_eq!(size("C"), (2, k));
    assert_eq!(size("D"), (2, 1));
    assert!(out.contains(&format!("{k} states")), "{out}");
    let a = dir.read("rotating_cantilever_A.csv");
    assert_eq!(a.lines().count(), k);
    assert!(a.lines().all(|l| l.split(',').count() == k));
    // The force moves the tip: B is not zero.
    let b = dir.read("rotating_cantilever_B.csv");
    assert!(b.lines().any(|l| l.parse::<f64>().unwrap() != 0.0));
    assert_eq!(
        dir.read("rotating_cantilever_inputs.txt"),
        "force(beam[20]).z\n"
    );
}

/// The name, rows and columns of each matrix of a Level 4 MAT-file.
fn mat_v4(bytes: &[u8]) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    let mut at = 0;
    let int = |at: usize| i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    while at < bytes.len() {
        let (kind, rows, cols, imag, len) = (
            int(at),
            int(at + 4) as usize,
            int(at + 8) as usize,
            int(at + 12),
            int(at + 16) as usize,
        );
        assert!(kind == 0 || kind == 1, "type {kind}");
        assert_eq!(imag, 0);
        let name = String::from_utf8(bytes[at + 20..at + 20 + len - 1].to_vec()).unwrap();
        assert_eq!(bytes[at + 20 + len - 1], 0, "the name ends with NUL");
        at += 20 + len + 8 * rows * cols;
        out.push((name, rows, cols));
    }
    assert_eq!(at, bytes.len());
    out
}

/// Bad speeds and params are refused with the reason, before anything is computed.
#[test]
fn bad_speeds_and_params_are_refused() {
    let dir = Scratch::new("refused");
    let cases: [(&[&str], &str); 5] = [
        (
            &["modes", "rotating_cantilever", "--speed", "-5"],
            "zero or more",
        ),
        (
            &["modes", "rotating_cantilever", "--speed", "inf"],
            "finite",
        ),
        (
            &["modes", &sdof(), "--speed", "100"],
            "no param that sets a shaft's spin",
        ),
        (
            &[
                "modes",
                "rotating_cantilever",
                "--speed",
                "100",
                "--param",
                "strike",
            ],
            "sets no shaft's spin",
        ),
        (
            &[
                "modes",
                "rotating_cantilever",
                "--speed",
                "100",
                "--set",
                "spin=2",
            ],
            "--set sets too",
        ),
    ];
    for (args, expected) in cases {
        let (code, out, err) = mbd(&dir.0, args);
        assert_eq!(code, 1, "{args:?}: {out}{err}");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
    let (code, _, err) = mbd(
        &dir.0,
        &[
            "linear",
            "rotating_cantilever",
            "--input",
            "force(nothing).y",
        ],
    );
    assert_eq!(code, 1);
    assert!(
        err.contains("no body, shaft node or disk `nothing`"),
        "{err}"
    );
    let (code, _, err) = mbd(
        &dir.0,
        &[
            "linear",
            "rotating_cantilever",
            "--input",
            "torque(beam[1])",
        ],
    );
    assert_eq!(code, 1);
    assert!(err.contains("expected `force(BODY).x|y|z`"), "{err}");
}

/// A model whose loads change in time (the SDOF study's shaker) is linearised about the
/// equilibrium of t = 0, and `mbd modes` says so.
#[test]
fn loads_that_change_in_time_are_noted() {
    let dir = Scratch::new("shaker");
    let (code, out, err) = mbd(&dir.0, &["modes", &sdof(), "--out", "."]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("note: the model's loads change in time"),
        "{out}"
    );
    // The shaker's force along x changes (three sines of 100 N): named in the force balance
    // where it acts, not in the bearing's control signal, which would take it up.
    assert!(
        out.contains("in the force balance of `rotor` along x"),
        "{out}"
    );
    assert!(out.contains("4 states"), "{out}");
}

/// `mbd sensitivity` grades the SDOF loop (its peak against the closed form's is tested in
/// analysis/tests/closed_forms.rs) and writes its files; a loop made unstable by a weak
/// controller gets no margins but the reason, and an empty or pointless frequency range is
/// refused.
#[test]
fn sensitivity_grades_a_loop_or_says_why_not() {
    let dir = Scratch::new("sensitivity");
    let (code, out, err) = mbd(&dir.0, &["sensitivity", "sdof_amb", "--out", "."]);
    assert_eq!(code, 0, "{out}{err}");
    let row = out.lines().find(|l| l.starts_with("amb ")).unwrap();
    assert!(row.split_whitespace().nth(4) == Some("A"), "{row}");
    assert!(dir.0.join("sdof_amb_sensitivity.svg").is_file());
    assert!(
        dir.read("sdof_amb_sensitivity.csv")
            .starts_with("frequency_hz,amb_magnitude,amb_phase_deg\n")
    );
    let (code, _, err) = mbd(&dir.0, &["sensitivity", "sdof_amb", "--set", "Kp=0.01"]);
    assert_eq!(code, 1);
    assert!(err.contains("the closed loop is unstable"), "{err}");
    for (freqs, expected) in [
        ("10:1:5", "the range is empty"),
        ("1:10:1", "no points"),
        ("0:10:5", "above zero"),
    ] {
        let (code, _, err) = mbd(&dir.0, &["sensitivity", "sdof_amb", "--freqs", freqs]);
        assert_eq!(code, 2, "{freqs}: {err}");
        assert!(err.contains(expected), "{freqs}: {err}");
    }
}

/// `mbd unbalance` on the pump: the response at each speed, the peaks with their API 617
/// assessment, the files; and its refusals (one speed, a bad range, an unknown output).
#[test]
fn unbalance_responds_per_speed_and_refuses_bad_ranges() {
    let dir = Scratch::new("unbalance");
    let (code, out, err) = mbd(
        &dir.0,
        &[
            "unbalance",
            "maglev_pump",
            "--speeds",
            "600:1600:11",
            "--operating",
            "2500:3500",
            "--outputs",
            "front_z,casing_z",
            "--out",
            ".",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("unbalance response at 11 speeds"), "{out}");
    let csv = dir.read("maglev_pump_unbalance.csv");
    assert_eq!(
        csv.lines().next(),
        Some("speed_rpm,front_z_amplitude,front_z_phase_deg,casing_z_amplitude,casing_z_phase_deg")
    );
    assert_eq!(csv.lines().count(), 12);
    for figure in ["maglev_pump_bode.svg", "maglev_pump_polar.svg"] {
        assert!(dir.0.join(figure).is_file(), "{figure}");
    }
    let cases: [(&[&str], i32, &str); 4] = [
        (
            &["unbalance", "maglev_pump", "--speeds", "3000:1000:10"],
            2,
            "is empty",
        ),
        (
            &["unbalance", "maglev_pump", "--speeds", "1000:3000:1"],
            2,
            "at least two",
        ),
        (
            &[
                "unbalance",
                "maglev_pump",
                "--speeds",
                "1000:3000:5",
                "--speed",
                "10",
            ],
            1,
            "--speeds",
        ),
        (
            &[
                "unbalance",
                "maglev_pump",
                "--speeds",
                "1000:3000:5",
                "--outputs",
                "nothing",
            ],
            1,
            "no output `nothing`",
        ),
    ];
    for (args, expected_code, expected) in cases {
        let (code, _, err) = mbd(&dir.0, args);
        assert_eq!(code, expected_code, "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}
