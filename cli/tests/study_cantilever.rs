//! The rotating cantilever study (paper III.A, Fig. 6–8) against its references: the first
//! bending frequency of the lumped shaft (tests/reference/cantilever.toml, an independent numpy
//! model of the same lumping) and the paper's 7.1 Hz; the forward whirl's growth rate against
//! the rotating damping's prediction σ = −(β ω₁²/2)(1 − Ω/ω₁) (derived in the study's module
//! docs), its sign at the paper's spins and either side of the first frequency.

use std::path::PathBuf;

use mbd_cli::studies::cantilever::{self, BRACKET, PAPER_SPINS, Settings};

/// `f1_lumped20` of tests/reference/cantilever.toml.
fn lumped_reference() -> f64 {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/reference/cantilever.toml");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .find_map(|l| {
            let value = l.strip_prefix("f1_lumped20")?.trim().strip_prefix('=')?;
            value.split('#').next()?.trim().parse::<f64>().ok()
        })
        .expect("f1_lumped20 in cantilever.toml")
}

#[test]
fn the_first_bending_frequency_is_the_lumped_references_and_the_papers_7_1_hz() {
    let mode = cantilever::first_mode().unwrap_or_else(|e| panic!("{e}"));
    let lumped = lumped_reference();
    assert!(
        (mode.frequency / lumped - 1.0).abs() < 1e-4,
        "{} Hz vs the lumped reference {lumped} Hz",
        mode.frequency
    );
    assert!(
        (mode.frequency / 7.1 - 1.0).abs() < 0.01,
        "{} Hz is not within 1% of the paper's 7.1 Hz",
        mode.frequency
    );
    // At rest the pair decays at β ω₁²/2: the Jacobian's β is the model's.
    let beta = cantilever::model_damping().unwrap_or_else(|e| panic!("{e}"));
    assert!(
        (mode.beta / beta - 1.0).abs() < 1e-3,
        "beta from the eigenvalue {} vs the model's {beta}",
        mode.beta
    );
}

/// The whole study as `mbd study cantilever` runs it, over a shorter window: 2 s to 5 s, 21
/// whirl periods.
///
/// Tolerance on the forward σ: 1% of the prediction. The prediction is first order in β and
/// leaves out the lumped nodes' gyroscopic moments: a linear analysis of the same lumped shaft
/// with them differs from it by 0.5% (−0.003019 against −0.003005 1/s at 7.0 rev/s, +0.003145
/// against +0.003159 at 7.2). The integrator at rtol 1e-9, atol 1e-10 is within 0.2% of its
/// converged σ (1e-7: +2.5%, 1e-8: +0.4%, 1e-9: +0.1% off the lumped value at 7.0 rev/s), and
/// the fit on either half of the window gives the same σ to 1e-6 1/s. Measured: 0.1%.
#[test]
fn the_whirl_decays_below_the_first_frequency_and_grows_above_it() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("study_cantilever");
    let settings = Settings {
        t_end: 5.0,
        ..Settings::default()
    };
    let report = cantilever::run(&out, &settings).unwrap_or_else(|e| panic!("{e}"));
    println!("{}", report.table());
    let f1 = report.mode.frequency;
    assert_eq!(report.spins.len(), PAPER_SPINS.len() + BRACKET.len());
    for r in &report.spins {
        let w = &r.whirl;
        let (forward, backward) = r.predicted;
        assert!(
            (w.sigma_forward - forward).abs() <= 0.01 * forward.abs(),
            "{} rev/s: forward sigma {} vs predicted {forward}",
            r.spin,
            w.sigma_forward
        );
        // The backward whirl decays at (β ω₁²/2)(1 + Ω/ω₁) whatever the spin.
        assert!(
            (w.sigma_backward - backward).abs() <= 0.01 * backward.abs(),
            "{} rev/s: backward sigma {} vs predicted {backward}",
            r.spin,
            w.sigma_backward
        );
        assert!(w.periods >= 20.0, "{} whirl periods", w.periods);
        // Below f₁ the orbit's envelope shrinks over the window, above it it does not.
        let below = r.spin < f1;
        assert_eq!(r.decays(), below, "{} rev/s against f1 = {f1} Hz", r.spin);
        assert_eq!(w.envelope_ratio < 1.0, below, "{r:?}");
    }
    // The paper's pair: 7.0 rev/s decays, 7.2 rev/s does not.
    let at = |spin: f64| {
        report
            .spins
            .iter()
            .find(|r| r.spin == spin)
            .unwrap_or_else(|| panic!("no run at {spin} rev/s"))
    };
    assert!(at(7.0).decays() && !at(7.2).decays());
    // And the threshold brackets f₁: 4% below decays, 4% above does not.
    assert!(at(BRACKET[0] * f1).decays() && !at(BRACKET[1] * f1).decays());
    for name in [
        "cantilever_7.0.csv",
        "cantilever_7.2.csv",
        "cantilever_orbit_7.0.svg",
        "cantilever_orbit_7.2.svg",
    ] {
        let path = out.join(name);
        assert!(report.files.contains(&path), "{name} not reported");
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(text.len() > 1000, "{name} is nearly empty");
    }
    let csv = std::fs::read_to_string(out.join("cantilever_7.0.csv")).expect("csv");
    assert!(csv.starts_with("t,tip_y,tip_z\n"));
    assert_eq!(csv.lines().count(), 1 + 2501);
}
