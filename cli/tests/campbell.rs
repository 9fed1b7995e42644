//! `mbd campbell`: the rotating cantilever's stability threshold against the time-domain
//! study's bracket and the linear prediction, the command end to end, and its refusals.

#[path = "common/scratch.rs"]
mod scratch;
use scratch::{Scratch, mbd};

use mbd_analysis::campbell::{Settings, Speeds, campbell};
use mbd_analysis::{SpeedParam, Whirl};
use mbd_cli::studies::cantilever::{BRACKET, PAPER_SPINS, first_mode};

/// The compiled cantilever, as the command builds it.
fn cantilever() -> Result<Box<dyn mbd_runtime::Model>, mbd_analysis::Error> {
    mbd_cli::models::compiled("rotating_cantilever")
        .expect("a compiled model")
        .map_err(|e| mbd_analysis::Error::new(e.to_string()))
}

/// The rotating cantilever (`rotating_cantilever`: its hub spins at `spin` rev/s, its shaft
/// damped in its own frame by β = 2.2e-4 s, nothing damps it from outside). Its first
/// forward whirl decays below f₁ and grows above it: rotating damping with no external
/// damping puts the threshold at Ω_th = ω_f(Ω_th), where the forward whirl is at rest in the
/// rotating frame and the damping forces vanish (the Jeffcott rotor's Ω_th = ω_n(1 +
/// c_e/c_i) with c_e = 0, and exactly so for an axisymmetric rotor, whose forward whirl at
/// ω = Ω is the undamped one). So:
///
/// - it lies inside the time-domain study's brackets: between its spins of 7.0 and 7.2 rev/s
///   (420 and 432 rpm), where the struck tip's forward whirl was measured to decay and to
///   grow, and between 0.96 and 1.04 f₁;
/// - it is the first forward whirl's 1× critical speed (ω_f = Ω there), to the tolerance;
/// - against the linear prediction at rest, 60 f₁ = 60 × 7.0975 = 425.85 rpm (f₁ = |λ|/2π
///   of the first mode at spin 0, from the runtime's eigenvalues), it is higher by the
///   gyroscopic stiffening of the forward whirl at that speed: the lumped nodes' polar
///   inertia splits the pair by ±0.0004 Hz at 7 rev/s, so ω_f(Ω) = ω₁ + δ with δ about half
///   the forward–backward split, and Ω_th ≈ 60 (f₁ + δ) = 425.87 rpm. The bound: the
///   tolerance plus 1.5 times 60 δ, δ measured as half the split at the nearest speed of the
///   sweep (the second-order terms in β, (βω₁)² ≈ 1e-4 of the damping, move it far less).
#[test]
fn the_cantilever_loses_stability_inside_the_studys_bracket() {
    let f1 = first_mode().expect("the first mode").frequency;
    let model = cantilever().expect("the model");
    let speed = SpeedParam::find(model.description().expect("described"), None).expect("a speed");
    let tolerance = 0.005;
    let settings = Settings {
        modes: 2,
        tolerance,
        ..Settings::new(Speeds::new(415.0, 435.0, 3).unwrap())
    };
    let c = campbell(cantilever, &speed, &settings).expect("the sweep");
    let onset = c.onset().expect("a threshold in 415–435 rpm");
    assert_eq!(onset.whirl, Whirl::Forward);
    let rpm = onset.rpm;
    let [slow, fast] = PAPER_SPINS.map(|s| 60.0 * s);
    assert!(
        slow < rpm && rpm < fast,
        "{rpm} rpm outside [{slow}, {fast}]"
    );
    let [low, high] = BRACKET.map(|b| 60.0 * b * f1);
    assert!(low < rpm && rpm < high, "{rpm} rpm outside [{low}, {high}]");
    // The forward whirl's 1× critical speed.
    let critical = c
        .criticals
        .iter()
        .find(|x| x.line == onset.line && x.harmonic == 1.0)
        .expect("the forward whirl meets 1×");
    assert!(
        (critical.rpm - rpm).abs() <= tolerance,
        "1× critical {} rpm, threshold {rpm}",
        critical.rpm
    );
    // The gyroscopic shift at the sweep's speed nearest the threshold.
    let nearest = (0..c.speeds.len())
        .min_by(|&a, &b| {
            (c.speeds[a] - rpm)
                .abs()
                .total_cmp(&(c.speeds[b] - rpm).abs())
        })
        .unwrap();
    let at = |whirl: Whirl| {
        c.lines
            .iter()
            .flat_map(|l| &l.points)
            .find(|p| p.speed == nearest && p.whirl == whirl)
            .map(|p| p.hz())
            .expect("both whirls at every speed")
    };
    let shift = 0.5 * (at(Whirl::Forward) - at(Whirl::Backward));
    assert!(shift > 0.0 && shift < 1e-3, "gyroscopic shift {shift} Hz");
    let predicted = 60.0 * f1;
    assert!(
        (rpm - predicted).abs() <= tolerance + 1.5 * 60.0 * shift,
        "threshold {rpm} rpm against 60 f₁ = {predicted} (gyroscopic shift {} rpm)",
        60.0 * shift
    );
    eprintln!(
        "cantilever: threshold {rpm:.4} rpm in [{:.4}, {:.4}], 60 f₁ = {predicted:.4} rpm, 60 (f₁ + δ) = {:.4} rpm, study brackets [{slow}, {fast}] and [{low:.2}, {high:.2}] rpm",
        onset.bracket[0],
        onset.bracket[1],
        60.0 * (f1 + shift)
    );
}

#[test]
fn the_command_writes_the_diagram_and_prints_its_crossings() {
    let dir = Scratch::new("cantilever");
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "campbell",
            "rotating_cantilever",
            "--speeds",
            "0:600:7",
            "--modes",
            "2",
            "--harmonics",
            "1,2",
            "--out",
            "out",
        ],
    );
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    assert!(stdout.contains("critical speeds (1×, 2×)"), "{stdout}");
    assert!(stdout.contains("stability threshold"), "{stdout}");
    assert!(stdout.contains("UNSTABLE"), "{stdout}");
    // The threshold, to the table's two decimals.
    assert!(stdout.contains("425.8"), "{stdout}");
    let lines = dir.read("out/rotating_cantilever_campbell.csv");
    assert!(
        lines.starts_with("speed_rpm,line,frequency_hz,sigma,damping_ratio,whirl\n"),
        "{lines}"
    );
    // Two lines over 7 speeds.
    assert_eq!(lines.lines().count(), 1 + 2 * 7, "{lines}");
    let crossings = dir.read("out/rotating_cantilever_critical.csv");
    assert!(
        crossings.starts_with("kind,line,whirl,harmonic,speed_rpm"),
        "{crossings}"
    );
    assert!(crossings.contains("\nunstable_above,"), "{crossings}");
    // The forward and backward whirls meet 1× and 2×.
    assert_eq!(crossings.matches("\ncritical,").count(), 4, "{crossings}");
    let svg = dir.read("out/rotating_cantilever_campbell.svg");
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
    for label in [
        "forward whirl",
        "backward whirl",
        "critical speed",
        "stability threshold",
    ] {
        assert!(svg.contains(label), "the figure has no `{label}`");
    }
}

#[test]
fn bad_speeds_are_refused_with_the_reason() {
    let dir = Scratch::new("refusals");
    let cases: [(&[&str], i32, &str); 7] = [
        (&["--speeds", "3000:1000:10"], 2, "empty"),
        (&["--speeds", "1000:1000:10"], 2, "empty"),
        (&["--speeds", "0:1000:1"], 2, "at least two"),
        (&["--speeds", "-100:1000:10"], 2, "zero or more"),
        (&["--speeds", "0:inf:10"], 2, "not finite"),
        (&["--speeds", "0:1000"], 2, "FROM:TO:N"),
        (
            &["--speeds", "0:600:5", "--speed", "300"],
            2,
            "cannot be used with",
        ),
    ];
    for (args, expected, says) in cases {
        let mut all = vec!["campbell", "rotating_cantilever"];
        all.extend_from_slice(args);
        let (code, stdout, stderr) = mbd(&dir.0, &all);
        assert_eq!(code, expected, "{args:?}: {stdout}{stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    // A model whose speed no param sets.
    let (code, _, stderr) = mbd(&dir.0, &["campbell", "sdof_amb", "--speeds", "0:100:3"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("no param that sets a shaft's spin"),
        "{stderr}"
    );
    // No line asked for.
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "campbell",
            "rotating_cantilever",
            "--speeds",
            "0:100:3",
            "--modes",
            "0",
        ],
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("no mode"), "{stderr}");
    // Nothing was written.
    assert!(!dir.0.join("results").exists());
}
