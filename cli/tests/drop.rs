//! `mbd drop` and its whirl detector on runs.
//!
//! A rigid rotor (10 kg, spinning at 300 rad/s) dropped with a sideways push into a ring of
//! 0.2 mm clearance goes into backward whirl when the friction is high (μ = 0.3): it rolls
//! around the ring against its spin, the published dry whirl of a rotor drop (Black 1968;
//! Bartha 2000), at the rolling speed Ω r/(c + δ) (the contact point's surface speed zero),
//! pressed outward by its own centripetal force. With little friction (μ = 0.05) it settles to
//! rub at the bottom and does not whirl. And the pump's drop on a fixed deck, short: its
//! rotor lands on its radial touchdown bearings and the command reports the contacts.

use mbd_cli::studies::drop::{self, WhirlKind};
use mbd_runtime::{Integrator, Method, Model, Options, Solution};

/// The ring's clearance, m, and the rotor's contact radius, m.
const C: f64 = 2e-4;
const R: f64 = 0.025;

fn run(mu: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let text = format!(
        "model whirl
body rotor {{
  mass = 10, inertia = diag(0.02, 0.05, 0.05)
  angular_velocity = [300, 0, 0], velocity = [0, 0.02, 0]
}}
touchdown ring = annular(rotor, ground, axis = [1, 0, 0]) {{
  clearance = {C}, stiffness = 2e10, restitution = 0.5, impact_speed = 0.063
  friction = {mu}, radius = {R}
}}"
    );
    let source = mbd_compiler::Source::new("whirl.mbd", &text);
    let model = mbd_cli::models::interpret(&source).unwrap_or_else(|e| panic!("{e}"));
    let options = Options {
        method: Method::radau5(),
        ..Options::with_tolerances(1e-6, 1e-9)
    };
    let names = model.output_names();
    let mut integrator = Integrator::new(model, 0.0, options).expect("integrator");
    let times: Vec<f64> = (1..=2000).map(|k| k as f64 * 1e-4).collect();
    let mut sol = Solution::default();
    integrator.run(&times, &mut sol, None).expect("run");
    let col = |name: &str| {
        let k = names.iter().position(|n| n == name).expect(name);
        sol.outputs.iter().map(|row| row[k]).collect::<Vec<f64>>()
    };
    (
        sol.t.clone(),
        col("ring.penetration"),
        col("ring.whirl"),
        col("ring.spin"),
        integrator.t(),
    )
}

#[test]
fn high_friction_drives_a_dropped_rotor_into_backward_whirl_and_low_friction_does_not() {
    let (t, penetration, whirl, spin, _) = run(0.3);
    let w = drop::whirl(&t, &penetration, &whirl, &spin, 0.0);
    assert_eq!(w.kind, WhirlKind::Backward, "{w:?}");
    let onset = w.onset.expect("an onset");
    assert!(onset > 0.005 && onset < 0.05, "onset at {onset} s");
    // At the end it rolls: whirl = −Ω r/(c + δ), δ its penetration.
    let k = t.len() - 1;
    let rolling = -spin[k] * R / (C + penetration[k]);
    assert!(
        (whirl[k] - rolling).abs() < 1e-3 * rolling.abs(),
        "whirl {} rad/s, rolling {rolling} rad/s",
        whirl[k]
    );
    let (t, penetration, whirl, spin, _) = run(0.05);
    let w = drop::whirl(&t, &penetration, &whirl, &spin, 0.0);
    assert_eq!(w.kind, WhirlKind::None, "{w:?}");
    // It touched down and stayed: in contact at the end, rubbing.
    assert!(*penetration.last().unwrap() > 0.0);
}

#[test]
fn the_pump_dropped_on_a_fixed_deck_lands_on_its_radial_touchdown_bearings() {
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("drop_fixed");
    let settings = drop::Settings {
        fault_at: 0.05,
        after: 0.06,
        decks: vec![mbd_cli::studies::pump::CASES[0]],
        out: out.clone(),
        ..drop::Settings::default()
    };
    let results = drop::run(&settings).unwrap_or_else(|e| panic!("{e}"));
    let r = &results[0];
    assert!(r.error.is_none(), "{:?}", r.error);
    // The rotor falls c = 0.25 mm from the centre (less its sag, about 1 um, and the casing
    // moves): about sqrt(2 c/g) = 7.1 ms, and the currents decay over 10 ms first.
    let first = r
        .contacts
        .iter()
        .map(|c| c.onset)
        .fold(f64::INFINITY, f64::min);
    assert!(
        first > 0.05 + 0.005 && first < 0.05 + 0.04,
        "first contact at {first} s"
    );
    for ring in drop::RINGS {
        assert!(
            r.contacts.iter().any(|c| c.bearing == ring),
            "no contact at {ring}: {:?}",
            r.contacts
        );
    }
    // The radial bearings share the rotor's 40 kg: at rest about 200 N each; the impacts
    // more.
    let peak = r.contacts.iter().map(|c| c.peak_force).fold(0.0, f64::max);
    assert!(peak > 200.0, "peak force {peak} N");
    // The log lists the onsets and separations with the peak forces, the figures exist.
    let log = std::fs::read_to_string(&r.events).expect("the event log");
    assert!(log.starts_with("t,root,direction,peak_force\n"));
    assert!(log.contains("td_front.contact,onset,"), "{log}");
    for figure in &r.figures {
        assert!(figure.exists(), "{}", figure.display());
    }
    let table = drop::table(&results, &settings);
    assert!(table.contains("fixed deck"), "{table}");
    assert!(table.contains("td_front:"), "{table}");
}
