//! `mbd simulate` as a user runs it: a `.mbd` file through the interpreter against the
//! analytic solution, a compiled model by name, params set from the command line, clear errors,
//! and a failing run that keeps its rows.

use std::path::Path;
use std::process::Command;

#[path = "common/scratch.rs"]
mod scratch;
use scratch::{Scratch, mbd};

/// The header and the rows of numbers of a CSV file.
fn read_csv(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("the CSV file exists");
    let mut lines = text.lines();
    let header = lines.next().expect("a header line").to_owned();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    (header, rows)
}

/// A mass on a prismatic joint along x with a linear spring to the origin (rigid elements
/// only): m x'' = −k x, x(0) = 0.1, x'(0) = 0, so x = 0.1 cos(√(k/m) t), v = −0.1 ω sin(ω t).
const OSCILLATOR: &str = "model oscillator
param k = 400   // N/m
param m = 4     // kg
body b { mass = m, inertia = diag(0.1, 0.2, 0.3), position = [0.1, 0, 0] }
joint slide = prismatic(ground, b, axis = [1, 0, 0])
force spring on b = [-k * position(b).x, 0, 0]
output x = position(b).x
output v = velocity(b).x
";

#[test]
fn a_model_file_simulates_to_the_analytic_harmonic_motion() {
    let dir = Scratch::new("oscillator");
    dir.write("oscillator.mbd", OSCILLATOR);
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "oscillator.mbd",
            "--t-end",
            "3",
            "--dt-out",
            "0.01",
            "--rtol",
            "1e-8",
            "--atol",
            "1e-10",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    // The default output file is named after the model file, in the current directory.
    let (header, rows) = read_csv(&dir.0.join("oscillator.csv"));
    assert_eq!(header, "t,x,v");
    assert_eq!(rows.len(), 301, "rows at 0, 0.01, ..., 3");
    // ω = √(400 / 4) = 10 rad/s.
    for row in &rows {
        let t = row[0];
        let (x, v) = (0.1 * (10.0 * t).cos(), -(10.0 * t).sin());
        assert!((row[1] - x).abs() < 1e-5, "t = {t}: x = {} vs {x}", row[1]);
        assert!((row[2] - v).abs() < 1e-4, "t = {t}: v = {} vs {v}", row[2]);
    }
    assert!((rows[300][0] - 3.0).abs() < 1e-15);
    for word in [
        "oscillator: simulated to t = 3 s (",
        "steps ",
        "rejected",
        "residual evaluations",
        "Jacobian evaluations",
        "wall time",
        "real-time factor",
        "oscillator.csv (301 rows",
    ] {
        assert!(stdout.contains(word), "`{word}` missing from:\n{stdout}");
    }
    if cfg!(target_os = "linux") {
        assert!(stdout.contains(", peak memory "), "{stdout}");
    }
    assert!(
        stderr.is_empty(),
        "no progress bar off a terminal: {stderr}"
    );
}

#[test]
fn set_changes_params_before_the_run() {
    // k = 100, m = 1: ω = 10 rad/s again; k = 100 alone (m = 4): ω = 5 rad/s.
    let dir = Scratch::new("set");
    dir.write("oscillator.mbd", OSCILLATOR);
    let out = dir.0.join("slow.csv");
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "oscillator.mbd",
            "--t-end",
            "1",
            "--dt-out",
            "0.1",
            "--set",
            "k=100",
            "--rtol",
            "1e-8",
            "--atol",
            "1e-10",
            "--out",
            out.to_str().expect("a UTF-8 path"),
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let (_, rows) = read_csv(&out);
    assert_eq!(rows.len(), 11);
    for row in &rows {
        let x = 0.1 * (5.0 * row[0]).cos();
        assert!(
            (row[1] - x).abs() < 1e-5,
            "t = {}: {} vs {x}",
            row[0],
            row[1]
        );
    }
}

#[test]
fn a_compiled_model_simulates_by_name() {
    let dir = Scratch::new("compiled");
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "double_pendulum",
            "--t-end",
            "0.5",
            "--set",
            "m2=0.8",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let (header, rows) = read_csv(&dir.0.join("double_pendulum.csv"));
    assert_eq!(header, "t,tip_x,tip_z");
    assert_eq!(rows.len(), 1001, "the default interval is t_end / 1000");
    // Two links of 0.4 m from a horizontal start at rest: the tip starts at (0.8, 0) and never
    // leaves the disc of radius 0.8 around the shoulder; gravity pulls it down.
    assert!((rows[0][1] - 0.8).abs() < 1e-12 && rows[0][2].abs() < 1e-12);
    for row in &rows {
        assert!(row[1].hypot(row[2]) <= 0.8 + 1e-6, "{row:?}");
    }
    assert!(rows[1000][2] < -0.3, "the tip has fallen: {:?}", rows[1000]);
    assert!(
        stdout.contains("double_pendulum: simulated to t = 0.5 s"),
        "{stdout}"
    );
}

#[test]
fn a_compiled_model_and_its_file_run_alike() {
    // The compiled sdof_amb and its source through the interpreter: the same kernels, so the
    // same rows up to round-off (the generated tests pin kernels equal to 1e-12).
    let dir = Scratch::new("compiled-vs-file");
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated/models/sdof_amb.mbd");
    let common = ["--t-end", "0.05", "--dt-out", "0.001", "--set", "m=60"];
    let mut compiled = vec!["simulate", "sdof_amb", "--out", "compiled.csv"];
    compiled.extend(common);
    let file = file.to_str().expect("a UTF-8 path");
    let mut interpreted = vec!["simulate", file, "--out", "interpreted.csv"];
    interpreted.extend(common);
    for args in [&compiled, &interpreted] {
        let (code, _, stderr) = mbd(&dir.0, args);
        assert_eq!(code, 0, "{args:?}: {stderr}");
    }
    let (header_c, rows_c) = read_csv(&dir.0.join("compiled.csv"));
    let (header_i, rows_i) = read_csv(&dir.0.join("interpreted.csv"));
    assert_eq!(header_c, header_i);
    assert_eq!(rows_c.len(), 51);
    assert_eq!(rows_c.len(), rows_i.len());
    for (c, i) in rows_c.iter().zip(&rows_i) {
        for (a, b) in c.iter().zip(i) {
            assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "{c:?} vs {i:?}");
        }
    }
}

#[test]
fn an_unknown_param_is_refused_with_the_list_of_params() {
    let dir = Scratch::new("unknown-param");
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "double_pendulum",
            "--t-end",
            "1",
            "--set",
            "mass=2",
        ],
    );
    assert_ne!(code, 0);
    assert!(stdout.is_empty(), "{stdout}");
    assert!(
        stderr.contains("unknown parameter `mass`") && stderr.contains("m1, m2"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !dir.0.join("double_pendulum.csv").exists(),
        "no run, no file"
    );
}

#[test]
fn bad_values_and_syntax_of_set_are_refused_clearly() {
    let dir = Scratch::new("bad-set");
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "double_pendulum",
            "--t-end",
            "1",
            "--set",
            "m1=inf",
        ],
    );
    assert_ne!(code, 0);
    assert!(stderr.contains("`m1` must be finite"), "{stderr}");
    let (code, _, stderr) = mbd(
        &dir.0,
        &["simulate", "double_pendulum", "--t-end", "1", "--set", "m1"],
    );
    assert_ne!(code, 0);
    assert!(stderr.contains("expected NAME=VALUE"), "{stderr}");
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "double_pendulum",
            "--t-end",
            "1",
            "--set",
            "m1=heavy",
        ],
    );
    assert_ne!(code, 0);
    assert!(stderr.contains("`heavy` is not a number"), "{stderr}");
}

#[test]
fn an_unknown_model_name_lists_the_compiled_models() {
    let dir = Scratch::new("unknown-model");
    let (code, _, stderr) = mbd(&dir.0, &["simulate", "pendulum", "--t-end", "1"]);
    assert_ne!(code, 0);
    assert!(
        stderr.contains(
            "`pendulum` is neither a file nor a compiled model; the compiled models are:"
        ),
        "{stderr}"
    );
    for name in ["double_pendulum", "chain20", "mechanism"] {
        assert!(stderr.contains(name), "{name} missing from: {stderr}");
    }
    let (code, _, stderr) = mbd(&dir.0, &["simulate", "missing.mbd", "--t-end", "1"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("cannot read missing.mbd"), "{stderr}");
}

#[test]
fn a_model_with_errors_reports_them_located() {
    let dir = Scratch::new("bad-model");
    dir.write(
        "broken.mbd",
        "model broken\nbody b { mass = 1, inertia = diag(1, 1, 1) }\noutput x = position(c).x\n",
    );
    let (code, _, stderr) = mbd(&dir.0, &["simulate", "broken.mbd", "--t-end", "1"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("broken.mbd:3:"), "{stderr}");
    assert!(stderr.contains("1 error"), "{stderr}");
}

#[test]
fn a_failing_run_keeps_its_rows_and_says_where_it_stopped() {
    // The push sqrt(0.5 − t) is NaN after t = 0.5: the first residual evaluated past it stops
    // the run (NonFiniteResidual), after the rows at 0, 0.01, ..., 0.49 have been written.
    let dir = Scratch::new("failing");
    dir.write(
        "breaks.mbd",
        "model breaks
body b { mass = 1, inertia = diag(0.1, 0.1, 0.1) }
joint slide = prismatic(ground, b, axis = [1, 0, 0])
force push on b = [sqrt(0.5 - t), 0, 0]
output x = position(b).x
",
    );
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "breaks.mbd",
            "--t-end",
            "1",
            "--dt-out",
            "0.01",
            "--plot",
            "breaks.svg",
        ],
    );
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    let (header, rows) = read_csv(&dir.0.join("breaks.csv"));
    assert_eq!(header, "t,x");
    assert!(
        (45..=51).contains(&rows.len()),
        "rows up to about t = 0.5: {}",
        rows.len()
    );
    // x'' = sqrt(0.5 − t), x(0) = x'(0) = 0:
    // x = (4/15)(0.5 − t)^(5/2) + (2/3)·0.5^(3/2)·t − (4/15)·0.5^(5/2).
    let exact = |t: f64| {
        4.0 / 15.0 * (0.5 - t).powf(2.5) + 2.0 / 3.0 * 0.5_f64.powf(1.5) * t
            - 4.0 / 15.0 * 0.5_f64.powf(2.5)
    };
    for row in rows.iter().take(40) {
        assert!(
            (row[1] - exact(row[0])).abs() < 1e-5,
            "{row:?} vs {}",
            exact(row[0])
        );
    }
    assert!(
        stderr.contains("breaks: the simulation stopped at t = 0.4")
            && stderr.contains("NaN or infinite"),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!("breaks.csv keeps the {} rows written", rows.len())),
        "{stderr}"
    );
    assert!(stdout.contains("breaks: stopped at t = 0.4"), "{stdout}");
    // The rows kept are drawn too.
    assert!(stdout.contains("plot: breaks.svg"), "{stdout}");
    let svg = std::fs::read_to_string(dir.0.join("breaks.svg")).expect("the SVG is written");
    assert!(svg.contains("<svg"));
}

#[test]
fn the_step_limit_stops_a_run_with_a_hint() {
    let dir = Scratch::new("max-steps");
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "double_pendulum",
            "--t-end",
            "1",
            "--max-steps",
            "20",
        ],
    );
    assert_eq!(code, 1);
    assert!(
        stderr.contains("limit of 20 steps") && stderr.contains("raise --max-steps"),
        "{stderr}"
    );
    let (_, rows) = read_csv(&dir.0.join("double_pendulum.csv"));
    assert!(!rows.is_empty() && rows.len() < 1001);
}

#[test]
fn simulate_plot_draws_every_output() {
    let dir = Scratch::new("sim-plot");
    dir.write("oscillator.mbd", OSCILLATOR);
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "simulate",
            "oscillator.mbd",
            "--t-end",
            "1",
            "--out",
            "run.csv",
            "--plot",
            "run.svg",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("run.svg"), "{stdout}");
    let svg = std::fs::read_to_string(dir.0.join("run.svg")).expect("the SVG is written");
    assert!(svg.contains("<svg"));
    for legend in [">\nx\n</text>", ">\nv\n</text>"] {
        assert!(svg.contains(legend), "{legend} missing from the SVG");
    }
}

#[test]
fn invalid_times_are_refused() {
    let dir = Scratch::new("times");
    for (args, message) in [
        (&["--t-end=-1"][..], "--t-end must be a positive number"),
        (
            &["--t-end", "1", "--dt-out", "0"][..],
            "--dt-out must be a positive number",
        ),
        (
            &["--t-end", "1", "--dt-out", "1e-12"][..],
            "use a larger --dt-out",
        ),
    ] {
        let mut all = vec!["simulate", "double_pendulum"];
        all.extend_from_slice(args);
        let (code, _, stderr) = mbd(&dir.0, &all);
        assert_ne!(code, 0);
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}

/// `--frame co-rotating`, `--jacobian-reuse`, `--keep-step` and `--costs`: a spinning
/// compiled model runs with them to the same outputs as without (an exact change of unknowns,
/// and step sizes within the same error test), and a reuse rate outside [0, 1), a keep range
/// that does not hold 1 or a negative cost is refused with the reason.
#[test]
fn co_rotating_unknowns_run_and_bad_reuse_options_are_refused() {
    let dir = Scratch::new("frame");
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "rotating_cantilever",
            "--t-end",
            "0.05",
            "--dt-out",
            "0.01",
            "--method",
            "radau",
            // Every unknown at atol, so that the runs differ by their unknowns alone.
            "--rate-atol",
            "1e-8",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        let (code, _, stderr) = mbd(&dir.0, &args);
        assert_eq!(code, 0, "{extra:?}: {stderr}");
        read_csv(&dir.0.join(out)).1
    };
    let inertial = run("inertial.csv", &["--frame", "inertial"]);
    let co_rotating = run(
        "co_rotating.csv",
        &[
            "--frame",
            "co-rotating",
            "--jacobian-reuse",
            "0.1",
            "--keep-step",
            "0.9,2",
            "--costs",
            "4.7,3",
        ],
    );
    assert_eq!(inertial.len(), co_rotating.len());
    for (a, b) in inertial.iter().zip(&co_rotating) {
        for (x, y) in a.iter().zip(b) {
            // Tip deflections of about 1e-4 m, each run within atol = 1e-8 m per step.
            assert!((x - y).abs() < 1e-7, "{a:?} against {b:?}");
        }
    }
    // The spinning cantilever integrates with Radau IIA unless told otherwise; BDF has no use
    // for Radau IIA's renewal flags.
    for (method, flag, value, message) in [
        (
            "radau",
            "--jacobian-reuse",
            "1",
            "--jacobian-reuse must be in [0, 1), got 1",
        ),
        (
            "radau",
            "--keep-step",
            "1.1,2",
            "--keep-step must be LO,HI with 0 < LO <= 1 <= HI",
        ),
        ("radau", "--keep-step", "0.9", "expected LO,HI, got `0.9`"),
        ("radau", "--keep-step", "0.9,x", "`x` is not a number"),
        (
            "radau",
            "--costs",
            "5,-1",
            "--costs must be F,J with F >= 0 and J >= 0",
        ),
        ("radau", "--costs", "5", "expected F,J, got `5`"),
        (
            "radau",
            "--rate-atol",
            "0",
            "--rate-atol must be positive, got 0",
        ),
        (
            "bdf",
            "--costs",
            "4.7,3",
            "--costs applies to --method radau; BDF renews",
        ),
        (
            "bdf",
            "--keep-step",
            "0.9,2",
            "--keep-step applies to --method radau",
        ),
        (
            "bdf",
            "--jacobian-reuse",
            "0.1",
            "--jacobian-reuse applies to --method radau",
        ),
    ] {
        let (code, _, stderr) = mbd(
            &dir.0,
            &[
                "simulate",
                "rotating_cantilever",
                "--t-end",
                "0.01",
                "--method",
                method,
                flag,
                value,
            ],
        );
        assert_ne!(code, 0);
        assert!(stderr.contains(message), "{flag} {value}: {stderr}");
    }
}

/// `--relative-to FRAME`: the pump on a deck that pitches and rolls (from 0.05 s, as the rotor
/// lifts off, ramped up over 1 s: a quicker deck drives the rotor past its touchdown
/// clearance here) runs with its bodies relative to the deck (the default, the deck being its
/// one moving base) to the same gaps as in the world's positions (`--relative-to ground`: an
/// exact change of unknowns; measured 5.2e-10 m apart); the flag with `--frame inertial`, or
/// with a frame the model does not have, is refused with the reason.
#[test]
fn bodies_relative_to_a_moving_frame_run_and_unknown_frames_are_refused() {
    let dir = Scratch::new("relative_to");
    let base = [
        "simulate",
        "maglev_pump",
        "--t-end",
        "0.2",
        "--dt-out",
        "0.002",
        "--method",
        "radau",
        "--set",
        "deck_start=0.05",
        "--set",
        "deck_ramp=1",
        "--set",
        "pitch=0.3",
        "--set",
        "roll=0.3",
    ];
    let run = |out: &str, extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend_from_slice(&["--out", out, "--frame", "co-rotating"]);
        args.extend_from_slice(extra);
        let (code, _, stderr) = mbd(&dir.0, &args);
        assert_eq!(code, 0, "{extra:?}: {stderr}");
        read_csv(&dir.0.join(out))
    };
    let (header, world) = run("world.csv", &["--relative-to", "ground"]);
    let (_, deck) = run("deck.csv", &["--relative-to", "deck"]);
    let gaps: Vec<usize> = header
        .split(',')
        .enumerate()
        .filter(|(_, name)| ["front_y", "front_z", "back_y", "back_z", "axial"].contains(name))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(gaps.len(), 5, "{header}");
    assert_eq!(world.len(), deck.len());
    for (a, b) in world.iter().zip(&deck) {
        for &k in &gaps {
            // Gaps of up to 1e-4 m as the rotor lifts off, each run within atol = 1e-8 m
            // per step.
            assert!((a[k] - b[k]).abs() < 1e-8, "{a:?} against {b:?}");
        }
    }
    for (extra, message) in [
        (
            &["--frame", "inertial", "--relative-to", "deck"][..],
            "--relative-to needs --frame co-rotating",
        ),
        (
            &["--frame", "co-rotating", "--relative-to", "hull"][..],
            "the model has no frame `hull` to integrate its bodies relative to (its frames: ground, deck)",
        ),
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let (code, _, stderr) = mbd(&dir.0, &args);
        assert_ne!(code, 0);
        assert!(stderr.contains(message), "{extra:?}: {stderr}");
    }
}

/// `mbd simulate`'s failures are typed by cause (`mbd_cli::error::Error`): a name that is no
/// model is a usage error, a missing file an I/O error, a model with errors its diagnostics,
/// a run that stops a run error.
#[test]
fn failures_are_typed_by_cause() {
    use mbd_cli::error::Error;
    #[derive(clap::Parser)]
    struct Command {
        #[command(flatten)]
        args: mbd_cli::simulate::Args,
    }
    let dir = Scratch::new("typed");
    let broken = dir.0.join("broken.mbd");
    std::fs::write(
        &broken,
        "model broken\nbody b { mass = -1, inertia = diag(1, 1, 1) }\n",
    )
    .expect("the model is written");
    let out = dir.0.join("out.csv").display().to_string();
    let run = |model: &str, extra: &[&str]| {
        let mut argv = vec!["simulate", model, "--t-end", "1", "--out", &out];
        argv.extend_from_slice(extra);
        let command = <Command as clap::Parser>::try_parse_from(argv).expect("flags parse");
        mbd_cli::simulate::run(&command.args).expect_err("the run fails")
    };
    assert!(matches!(run("no_such_model", &[]), Error::Usage(_)));
    assert!(matches!(
        run("missing.mbd", &[]),
        Error::Io { action: "read", .. }
    ));
    assert!(matches!(
        run(&broken.display().to_string(), &[]),
        Error::Diagnostics(_)
    ));
    assert!(matches!(
        run("double_pendulum", &["--set", "nothing=1"]),
        Error::Usage(_)
    ));
    assert!(matches!(
        run("double_pendulum", &["--max-steps", "5"]),
        Error::Run(m) if m.contains("limit of 5 steps")
    ));
}

/// An output that becomes NaN while the motion stays finite does not pass silently: the run
/// goes to its end and keeps every row, then fails naming the output and where it first was
/// not finite. y = sqrt(0.25 − t) is NaN from the row at t = 0.26 on: 25 of the 51 rows.
#[test]
fn a_non_finite_output_is_reported_by_name_and_time() {
    let dir = Scratch::new("non-finite-output");
    dir.write(
        "undefined.mbd",
        "model undefined
body b { mass = 1, inertia = diag(0.1, 0.1, 0.1) }
joint slide = prismatic(ground, b, axis = [1, 0, 0])
output x = position(b).x
output y = sqrt(0.25 - t)
",
    );
    let args = [
        "simulate",
        "undefined.mbd",
        "--t-end",
        "0.5",
        "--dt-out",
        "0.01",
    ];
    let (code, stdout, stderr) = mbd(&dir.0, &args);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(
        stderr.contains("the run finished, but output `y` is NaN at t = 0.26 (25 of 51 rows"),
        "{stderr}"
    );
    let (header, rows) = read_csv(&dir.0.join("undefined.csv"));
    assert_eq!((header.as_str(), rows.len()), ("t,x,y", 51));
    assert!(
        rows[25][2].is_finite() && rows[26][2].is_nan(),
        "{:?}",
        &rows[24..28]
    );
    // The CSV was written beside its path and renamed: no temporary file is left.
    let mut names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["undefined.csv", "undefined.mbd", "undefined.units.csv"]
    );
}

/// Standard output closed before `mbd simulate` prints its summary (a pipe into `head -0`), or
/// on a full disk (`/dev/full`): no panic, the CSV file written whole, exit code 1 with the
/// reason on standard error.
#[test]
fn a_closed_or_full_standard_output_is_an_error_not_a_panic() {
    use std::process::Stdio;
    let dir = Scratch::new("closed-stdout");
    dir.write("oscillator.mbd", OSCILLATOR);
    let args = [
        "simulate",
        "oscillator.mbd",
        "--t-end",
        "0.5",
        "--dt-out",
        "0.01",
    ];
    let run = |stdout: Stdio, csv: &str| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_mbd"))
            .args(args)
            .args(["--out", csv])
            .current_dir(&dir.0)
            .stdout(stdout)
            .stderr(Stdio::piped())
            .spawn()
            .expect("the mbd binary runs");
        // Close the pipe's reading end before the run ends and prints.
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("mbd ends");
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("error: writing to standard output failed")
                && !stderr.contains("panicked"),
            "{stderr}"
        );
        let (_, rows) = read_csv(&dir.0.join(csv));
        assert_eq!(rows.len(), 51);
    };
    run(Stdio::piped(), "closed.csv");
    if let Ok(full) = std::fs::File::create("/dev/full") {
        run(Stdio::from(full), "full.csv");
    }
}

/// A second run aimed at a CSV file that a run is writing is refused, and the first run's
/// file is left as it was (here the lock is held by the test, as a running `mbd simulate`
/// holds it); once the lock is gone, the run writes it.
#[test]
fn two_runs_cannot_write_one_file() {
    let dir = Scratch::new("locked-csv");
    dir.write("oscillator.mbd", OSCILLATOR);
    let csv = dir.write("busy.csv", "t,x\n0,1\n");
    let held = std::fs::OpenOptions::new().write(true).open(&csv).unwrap();
    held.lock().unwrap();
    let args = [
        "simulate",
        "oscillator.mbd",
        "--t-end",
        "0.1",
        "--out",
        "busy.csv",
    ];
    let (code, _, stderr) = mbd(&dir.0, &args);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("busy.csv is being written by another run"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "t,x\n0,1\n");
    drop(held);
    let (code, _, stderr) = mbd(&dir.0, &args);
    assert_eq!(code, 0, "{stderr}");
    assert!(read_csv(&csv).1.len() > 2);
}

/// A failure names the model's item that caused it, with its line, not an equation or a data
/// slot: a bearing started at its air gap (the magnet's force is infinite), a force that
/// divides by zero at the start and one that becomes NaN during the run, and a shaft so thin
/// that its second moment of area underflows. (The commit before named "the acceleration-level
/// system", "equation 7" and no item.)
#[test]
fn failures_name_the_models_items() {
    let dir = Scratch::new("named-failures");
    dir.write(
        "at_gap.mbd",
        "model at_gap
gravity [0, 0, 0]
body rotor { mass = 10, inertia = diag(1, 1, 1), position = [0.5e-3, 0, 0] }
joint slide = prismatic(ground, rotor, axis = [1, 0, 0])
bearing amb = magnetic(rotor, ground, axis = [1, 0, 0]) {
  sensor = 3.33e4, controller = 0.25 + 0.001*s/(1 + 0.0016*s), amplifier = 4
  mu0_a_n2 = 9.937e-6, bias_current = 3.346, air_gap = 0.5e-3, clearance = 0.25e-3
}
output x = gap(amb)
",
    );
    let (code, _, stderr) = mbd(
        dir.0.as_path(),
        &["simulate", "at_gap.mbd", "--t-end", "0.01"],
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains(
            "bearing `amb` (line 5) computes a value that is not finite at the initial state"
        ),
        "{stderr}"
    );

    let pushed = |force: &str| {
        format!(
            "model pushed
gravity [0, 0, 0]
body b {{ mass = 1, inertia = diag(1, 1, 1) }}
joint slide = prismatic(ground, b, axis = [1, 0, 0])
force push on b = {force}
output x = position(b).x
"
        )
    };
    dir.write("at_zero.mbd", &pushed("[1/position(b).x^2, 0, 0]"));
    let (code, _, stderr) = mbd(
        dir.0.as_path(),
        &["simulate", "at_zero.mbd", "--t-end", "1"],
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("force `push` (line 5) computes a value that is not finite"),
        "{stderr}"
    );
    for method in ["bdf", "radau"] {
        dir.write("later.mbd", &pushed("[sqrt(0.5 - t), 0, 0]"));
        let args = ["simulate", "later.mbd", "--t-end", "1", "--method", method];
        let (code, _, stderr) = mbd(dir.0.as_path(), &args);
        assert_eq!(code, 1, "{method}: {stderr}");
        assert!(stderr.contains("NaN or infinite"), "{method}: {stderr}");
        assert!(
            stderr.contains("computed by force `push` (line 5)"),
            "{method}: {stderr}"
        );
    }

    dir.write(
        "thin.mbd",
        "model thin
param d = 0.05
material steel { E = 2.1e11, G = 8.1e10, rho = 7850 }
shaft rotor {
  material = steel
  section { length = 0.4, diameter = d, elements = 2 }
}
output z = position(rotor @ 0.4).z
",
    );
    let args = [
        "simulate", "thin.mbd", "--t-end", "1e-3", "--set", "d=1e-80",
    ];
    let (code, _, stderr) = mbd(dir.0.as_path(), &args);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("--set d=1e-80: parameter `d` = 1e-80 is not allowed: section 1 of shaft `rotor` (line 6): `Iy` = "),
        "{stderr}"
    );
}

/// A closed loop of three revolute joints with parallel axes fixes the planar motion twice:
/// the initial projection's A Aᵀ is singular, and the error names the joints of the loop (the
/// commit before said only "the constraint projection is singular").
#[test]
fn redundant_constraints_are_named_by_their_joints() {
    let dir = Scratch::new("redundant");
    dir.write(
        "loop.mbd",
        "model triangle
body a { mass = 1, inertia = diag(0.1, 0.1, 0.1), position = [0.5, 0, 0] }
body b { mass = 1, inertia = diag(0.1, 0.1, 0.1), position = [0.5, 0.5, 0] }
joint ga = revolute(ground, a @ [-0.5, 0, 0], axis = [0, 0, 1])
joint ab = revolute(a @ [0.5, 0, 0], b @ [0, -0.5, 0], axis = [0, 0, 1])
joint bg = revolute(b @ [-0.5, 0.5, 0], ground @ [0, 1, 0], axis = [0, 0, 1])
output x = position(a).x
",
    );
    let (code, _, stderr) = mbd(dir.0.as_path(), &["simulate", "loop.mbd", "--t-end", "0.1"]);
    assert_eq!(code, 1, "{stderr}");
    for joint in ["ga", "ab", "bg"] {
        assert!(stderr.contains(&format!("`{joint}`")), "{joint}: {stderr}");
    }
    assert!(stderr.contains("fix some motion twice"), "{stderr}");
}
