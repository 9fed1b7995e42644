//! `mbd drop`: the pump's rotor dropped onto its touchdown bearings. The compiled
//! `maglev_pump` runs at its speed on a fixed or a pitching deck (Eq. 22, D = π/6 as in
//! `mbd pump`, the deck moving from `settle`, its amplitude ramped up over `ramp`), and at
//! `fault_at` every magnetic bearing's amplifier loses its power (the model's param
//! `power_loss_at`): the coil currents decay with the coils' time constant and the rotor falls
//! onto its touchdown bearings. The run goes on for `after` seconds.
//!
//! Per deck: the orbit at each annular touchdown bearing, the contact forces, the races'
//! speeds, the rotor's spin-down and the penetrations (CSV, figures, a table), the contacts
//! (onset, separation, peak force: the event log) and whether the rotor went into a
//! sustained forward or backward whirl, with its onset ([`whirl`]).

use std::path::PathBuf;

use mbd_runtime::Statistics;

use super::pump::{self, CASES, Case};
use crate::contacts::Contact;
use crate::error::Error;
use crate::interrupt;
use crate::plot::{self, Layout, Table};

/// The annular touchdown bearings of the pump whose orbits and whirl are reported.
pub const RINGS: [&str; 2] = ["td_front", "td_back"];
/// The thrust touchdown bearing.
pub const THRUST: &str = "td_axial";

/// How long a whirl must last, in contact throughout, to count as sustained, s.
pub const SUSTAINED: f64 = 0.01;

/// The sense of a sustained whirl against the rotor's spin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WhirlKind {
    /// The orbit turns against the spin: the rotor rolls around the bearing (dry whirl).
    Backward,
    /// The orbit turns with the spin.
    Forward,
    /// No sustained whirl: the rotor bounces, rests or rubs without whirling.
    None,
}

/// What [`whirl`] found at a bearing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Whirl {
    /// Its sense.
    pub kind: WhirlKind,
    /// When it began (the start of the first stretch that lasted [`SUSTAINED`]).
    pub onset: Option<f64>,
    /// The whirl speed where that stretch had lasted [`SUSTAINED`], rad/s (signed like the spin
    /// when forward).
    pub speed: f64,
}

/// Whether the rotor whirled at a touchdown bearing after `from`: a sample whirls when the
/// rotor is in contact (penetration > 0) and its orbit turns at more than half its spin
/// (|whirl| > |spin|/2), forward when with the spin, backward when against it. A whirl is
/// sustained when one sense holds at every sample for [`SUSTAINED`] seconds; a sustained
/// backward whirl anywhere is reported (the failure that destroys touchdown bearings), else
/// the first sustained forward one. `t`, `penetration`, `whirl` and `spin` are the samples of
/// the bearing's outputs.
pub fn whirl(t: &[f64], penetration: &[f64], whirl: &[f64], spin: &[f64], from: f64) -> Whirl {
    let sense = |k: usize| -> i8 {
        let (w, s) = (whirl[k], spin[k]);
        if penetration[k] > 0.0 && w.abs() > 0.5 * s.abs() && s != 0.0 {
            if w * s > 0.0 { 1 } else { -1 }
        } else {
            0
        }
    };
    let n = t
        .len()
        .min(penetration.len())
        .min(whirl.len())
        .min(spin.len());
    let mut first = [None::<(f64, f64)>; 2];
    let mut run: Option<(i8, usize)> = None;
    for k in (0..n).filter(|&k| t[k] >= from) {
        let s = sense(k);
        run = match run {
            Some((r, start)) if r == s => Some((r, start)),
            _ => (s != 0).then_some((s, k)),
        };
        if let Some((r, start)) = run
            && t[k] - t[start] >= SUSTAINED
        {
            let slot = &mut first[usize::from(r > 0)];
            if slot.is_none() {
                *slot = Some((t[start], whirl[k]));
            }
        }
    }
    match first {
        [Some((onset, speed)), _] => Whirl {
            kind: WhirlKind::Backward,
            onset: Some(onset),
            speed,
        },
        [None, Some((onset, speed))] => Whirl {
            kind: WhirlKind::Forward,
            onset: Some(onset),
            speed,
        },
        [None, None] => Whirl {
            kind: WhirlKind::None,
            onset: None,
            speed: 0.0,
        },
    }
}

/// How the drop runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// When the amplifiers lose their power, s.
    pub fault_at: f64,
    /// How long the run goes on after it, s.
    pub after: f64,
    /// When the pitching deck starts to move, s.
    pub settle: f64,
    /// Its amplitude's ramp-up time, s.
    pub ramp: f64,
    /// The coils' time constant, s.
    pub coil_tau: f64,
    /// The output interval, s.
    pub dt_out: f64,
    /// The decks (`fixed`, `pitching`).
    pub decks: Vec<Case>,
    /// Where the CSV files and figures go.
    pub out: PathBuf,
    /// Run the interpreter instead of the compiled model.
    pub interpreted: bool,
    /// Relative and absolute tolerances (the pump study's by default).
    pub rtol: f64,
    /// Absolute tolerance of the positions.
    pub atol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        let study = pump::Settings::default();
        Settings {
            fault_at: 1.5,
            after: 1.0,
            settle: 0.5,
            ramp: 1.0,
            coil_tau: 0.01,
            dt_out: 1e-4,
            decks: vec![CASES[0], CASES[1]],
            out: PathBuf::from("results"),
            interpreted: false,
            rtol: study.rtol,
            atol: study.atol,
        }
    }
}

/// One deck's drop.
#[derive(Clone, Debug)]
pub struct DropResult {
    /// The deck.
    pub deck: Case,
    /// Its CSV file and event log.
    pub csv: PathBuf,
    /// Its event log.
    pub events: PathBuf,
    /// The contacts, in order of onset.
    pub contacts: Vec<Contact>,
    /// Per ring of [`RINGS`]: the whirl found.
    pub whirl: [Whirl; 2],
    /// The rotor's spin at the fault and at the end (relative to the casing at the front
    /// bearing), rad/s.
    pub spin: (f64, f64),
    /// Per ring: its race's speed at the end, rad/s.
    pub race_speed: [f64; 2],
    /// The figures.
    pub figures: Vec<PathBuf>,
    /// Integrator statistics, wall time (s) and the time reached (s).
    pub stats: Statistics,
    /// Wall time, s.
    pub wall: f64,
    /// The time reached, s.
    pub t: f64,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
}

/// The pump study's settings that the drop's model and integrator take.
fn study(settings: &Settings) -> pump::Settings {
    pump::Settings {
        settle: settings.settle,
        ramp: settings.ramp,
        dt_out: settings.dt_out,
        rtol: settings.rtol,
        atol: settings.atol,
        interpreted: settings.interpreted,
        out: settings.out.clone(),
        ..pump::Settings::default()
    }
}

/// Runs one deck's drop into `out/drop_<deck>.csv` and its figures.
pub fn run_deck(deck: Case, settings: &Settings) -> Result<DropResult, String> {
    run_deck_with(deck, settings, settings.fault_at)
}

/// [`run_deck`] with the power lost at `power_loss_at` instead of `settings.fault_at` (the
/// report still counts from `settings.fault_at`): past the run's end, the same run without a
/// fault, for comparisons.
pub fn run_deck_with(
    deck: Case,
    settings: &Settings,
    power_loss_at: f64,
) -> Result<DropResult, String> {
    let study = study(settings);
    let mut m = pump::case_model(deck, &study)?;
    for (name, value) in [
        ("power_loss_at", power_loss_at),
        ("coil_tau", settings.coil_tau),
    ] {
        m.set_param(name, value)
            .map_err(|e| format!("{}: {e}", deck.name))?;
    }
    let pump::Ran {
        csv,
        table,
        contacts,
        events,
        stats,
        wall,
        t: reached,
        error,
    } = pump::integrate(
        m,
        deck.name,
        &study,
        settings.fault_at + settings.after,
        &format!("drop_{}.csv", deck.name),
    )?;
    let t = table.column("t")?;
    let column = |name: String| table.column(&name);
    let mut whirls = [Whirl {
        kind: WhirlKind::None,
        onset: None,
        speed: 0.0,
    }; 2];
    let mut race_speed = [0.0; 2];
    for (k, ring) in RINGS.iter().enumerate() {
        whirls[k] = whirl(
            t,
            column(format!("{ring}.penetration"))?,
            column(format!("{ring}.whirl"))?,
            column(format!("{ring}.spin"))?,
            settings.fault_at,
        );
        race_speed[k] = column(format!("{ring}.race_speed"))?
            .last()
            .copied()
            .unwrap_or(0.0);
    }
    let spin_column = column(format!("{}.spin", RINGS[0]))?;
    let at_fault = t.partition_point(|&ti| ti < settings.fault_at);
    let spin = (
        spin_column.get(at_fault).copied().unwrap_or(f64::NAN),
        spin_column.last().copied().unwrap_or(f64::NAN),
    );
    // A run that stopped before the fault has nothing to draw; its error is what it reports.
    let figures = match t.last() {
        Some(&last) if last > settings.fault_at => draw(&table, deck, settings)?,
        _ => Vec::new(),
    };
    Ok(DropResult {
        deck,
        csv,
        events,
        contacts,
        whirl: whirls,
        spin,
        race_speed,
        figures,
        stats,
        wall,
        t: reached,
        error,
    })
}

/// The deck's figures: the orbit at each ring (µm, from the fault on) and the forces, race
/// speeds and spin over time.
fn draw(table: &Table, deck: Case, settings: &Settings) -> Result<Vec<PathBuf>, String> {
    let t = table.column("t")?;
    let from = t.partition_point(|&ti| ti < settings.fault_at);
    let um = |name: &str| -> Result<Vec<f64>, String> {
        Ok(table.column(name)?[from..]
            .iter()
            .map(|x| x * 1e6)
            .collect())
    };
    let mut figures = Vec::new();
    for ring in RINGS {
        let (y, z) = (format!("{ring}.y"), format!("{ring}.z"));
        let orbit = Table {
            names: vec![y.clone(), z.clone()],
            units: vec!["um".into(), "um".into()],
            columns: vec![um(&y)?, um(&z)?],
        };
        let path = settings
            .out
            .join(format!("drop_{}_{ring}_orbit.svg", deck.name));
        plot::draw(
            &orbit,
            &y,
            std::slice::from_ref(&z),
            Layout::Together,
            &path,
            &format!(
                "{} deck: orbit at {ring} after the power loss at t = {} s (clearance circle of 250 um)",
                deck.name, settings.fault_at
            ),
        )?;
        figures.push(path);
    }
    let ys: Vec<String> = [
        format!("{}.normal_force", RINGS[0]),
        format!("{}.normal_force", RINGS[1]),
        format!("{THRUST}.normal_force"),
        format!("{}.race_speed", RINGS[0]),
        format!("{}.spin", RINGS[0]),
    ]
    .into();
    let path = settings.out.join(format!("drop_{}.svg", deck.name));
    plot::draw(
        table,
        "t",
        &ys,
        Layout::Panels,
        &path,
        &format!(
            "{} deck: touchdown forces, race and rotor speed (power lost at t = {} s)",
            deck.name, settings.fault_at
        ),
    )?;
    figures.push(path);
    Ok(figures)
}

/// Runs the decks in parallel.
pub fn run(settings: &Settings) -> Result<Vec<DropResult>, String> {
    if settings.decks.is_empty() {
        return Err("no deck to run: give fixed, pitching or both".into());
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = settings
            .decks
            .iter()
            .map(|&deck| scope.spawn(move || run_deck(deck, settings)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err("a drop's thread panicked".into()))
            })
            .collect()
    })
}

/// The table `mbd drop` prints.
pub fn table(results: &[DropResult], settings: &Settings) -> String {
    let mut s = format!(
        "the pump at its speed, its amplifiers' power lost at t = {} s (coil time constant {} s), {} s after\n",
        settings.fault_at, settings.coil_tau, settings.after
    );
    for r in results {
        s.push_str(&format!("\n{} deck\n", r.deck.name));
        match crate::contacts::summary(&r.contacts, r.t) {
            Some(text) => s.push_str(&format!("  {}\n", text.replace('\n', "\n  "))),
            None => s.push_str("  no contact\n"),
        }
        for (k, ring) in RINGS.iter().enumerate() {
            let w = r.whirl[k];
            let kind = match (w.kind, w.onset) {
                (WhirlKind::Backward, Some(t)) => {
                    format!(
                        "BACKWARD whirl from t = {t:.4} s (whirl {:.0} rad/s)",
                        w.speed
                    )
                }
                (WhirlKind::Forward, Some(t)) => {
                    format!(
                        "forward whirl from t = {t:.4} s (whirl {:.0} rad/s)",
                        w.speed
                    )
                }
                _ => "no sustained whirl".to_string(),
            };
            s.push_str(&format!(
                "  {ring}: {kind}; race at {:.1} rad/s at the end\n",
                r.race_speed[k]
            ));
        }
        s.push_str(&format!(
            "  spin {:.1} rad/s at the fault, {:.1} rad/s at the end\n",
            r.spin.0, r.spin.1
        ));
        s.push_str(&format!(
            "  {:.2} s simulated in {:.2} s ({} steps, {} events, {} Jacobians): {}\n",
            r.t,
            r.wall,
            r.stats.steps,
            r.stats.events,
            r.stats.jacobian_evaluations,
            r.csv.display()
        ));
        if let Some(e) = &r.error {
            s.push_str(&format!("  STOPPED: {e}\n"));
        }
    }
    s
}

/// `mbd drop`'s flags.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// When the amplifiers lose their power, s.
    #[arg(long, value_name = "T", default_value_t = Settings::default().fault_at)]
    pub fault_at: f64,
    /// How long to run after the power loss, s.
    #[arg(long, value_name = "S", default_value_t = Settings::default().after)]
    pub after: f64,
    /// The coils' time constant: how fast their currents decay once the power is lost, s
    /// (0: at once).
    #[arg(long, value_name = "TAU", default_value_t = Settings::default().coil_tau)]
    pub coil_tau: f64,
    /// The decks (fixed, pitching).
    #[arg(long, value_delimiter = ',', default_value = "fixed,pitching")]
    pub decks: Vec<String>,
    /// The output interval, s.
    #[arg(long, value_name = "D", default_value_t = Settings::default().dt_out)]
    pub dt_out: f64,
    /// Directory for the CSV files and figures.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
    /// Run the interpreter instead of the compiled model.
    #[arg(long)]
    pub interpreted: bool,
}

fn settings(args: &Args) -> Result<Settings, String> {
    let positive = |name: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(format!("--{name} must be positive, got {v}"))
        }
    };
    let decks = args
        .decks
        .iter()
        .map(|name| match name.as_str() {
            "fixed" => Ok(CASES[0]),
            "pitching" => Ok(CASES[1]),
            other => Err(format!(
                "--decks: unknown deck `{other}` (give fixed, pitching or both)"
            )),
        })
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(twice) = (1..decks.len()).find(|&i| decks[..i].contains(&decks[i])) {
        return Err(format!(
            "--decks: `{}` given twice (its files would be written twice at once)",
            decks[twice].name
        ));
    }
    if !(args.coil_tau >= 0.0 && args.coil_tau.is_finite()) {
        return Err(format!(
            "--coil-tau must be zero or positive, got {}",
            args.coil_tau
        ));
    }
    let after = positive("after", args.after)?;
    let dt_out = positive("dt-out", args.dt_out)?;
    let fault_at = positive("fault-at", args.fault_at)?;
    if dt_out > after {
        return Err(format!(
            "--dt-out {dt_out} s is longer than the run after the fault, {after} s"
        ));
    }
    Ok(Settings {
        fault_at,
        after,
        coil_tau: args.coil_tau,
        dt_out,
        decks,
        out: args.out.clone(),
        interpreted: args.interpreted,
        ..Settings::default()
    })
}

/// `mbd drop`.
pub fn command(args: &Args) -> Result<(), Error> {
    let settings = settings(args).map_err(Error::Usage)?;
    let results = run(&settings).map_err(|e| match interrupt::requested() {
        true => Error::Interrupted(e),
        false => Error::Run(e),
    })?;
    crate::stdout::say_text(&table(&results, &settings));
    let figures: Vec<String> = results
        .iter()
        .flat_map(|r| r.figures.iter().map(|p| p.display().to_string()))
        .collect();
    crate::say!("figures: {}", figures.join(", "));
    if results.iter().any(|r| r.error.is_some()) {
        return Err(Error::Run(
            "a drop stopped early (its rows so far are in its CSV file)".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The detector on made-up series: a rotor that rolls against its spin after 5 ms, one
    /// that whirls with it, one that bounces (in and out of contact every 4 ms), and one
    /// whose backward whirl lasts less than [`SUSTAINED`].
    #[test]
    fn whirl_is_told_by_its_sense_against_the_spin_and_its_duration() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-4).collect();
        let spin = vec![300.0; t.len()];
        let contact = |from: f64| -> Vec<f64> {
            t.iter()
                .map(|&ti| if ti >= from { 1e-6 } else { -1e-4 })
                .collect()
        };
        let backward: Vec<f64> = t
            .iter()
            .map(|&ti| if ti >= 0.005 { -6000.0 } else { 10.0 })
            .collect();
        let w = whirl(&t, &contact(0.003), &backward, &spin, 0.0);
        assert_eq!(w.kind, WhirlKind::Backward);
        assert!((w.onset.unwrap() - 0.005).abs() < 1e-9, "{w:?}");
        let forward = vec![400.0; t.len()];
        let w = whirl(&t, &contact(0.002), &forward, &spin, 0.0);
        assert_eq!((w.kind, w.onset), (WhirlKind::Forward, Some(0.002)));
        let bouncing: Vec<f64> = t
            .iter()
            .map(|&ti| {
                if ((ti / 0.004) as usize).is_multiple_of(2) {
                    1e-6
                } else {
                    -1e-5
                }
            })
            .collect();
        let w = whirl(&t, &bouncing, &backward, &spin, 0.0);
        assert_eq!(w.kind, WhirlKind::None, "{w:?}");
        let short: Vec<f64> = t
            .iter()
            .map(|&ti| {
                if (0.02..0.025).contains(&ti) {
                    -6000.0
                } else {
                    0.0
                }
            })
            .collect();
        assert_eq!(
            whirl(&t, &contact(0.0), &short, &spin, 0.0).kind,
            WhirlKind::None
        );
        // Before `from` nothing counts.
        assert_eq!(
            whirl(&t, &contact(0.003), &backward, &spin, 0.09).kind,
            WhirlKind::None
        );
    }

    #[test]
    fn bad_flags_are_refused() {
        let args = |decks: &[&str], after: f64, tau: f64| Args {
            fault_at: 0.5,
            after,
            coil_tau: tau,
            decks: decks.iter().map(|d| d.to_string()).collect(),
            dt_out: 1e-4,
            out: PathBuf::from("x"),
            interpreted: false,
        };
        assert!(
            settings(&args(&["rolling"], 1.0, 0.0))
                .unwrap_err()
                .contains("unknown deck")
        );
        assert!(
            settings(&args(&["fixed"], 0.0, 0.0))
                .unwrap_err()
                .contains("--after")
        );
        assert!(
            settings(&args(&["fixed"], 1.0, -1.0))
                .unwrap_err()
                .contains("--coil-tau")
        );
        assert!(
            settings(&args(&["fixed"], 1e-5, 0.0))
                .unwrap_err()
                .contains("--dt-out")
        );
        assert_eq!(
            settings(&args(&["fixed", "pitching"], 1.0, 0.0))
                .unwrap()
                .decks
                .len(),
            2
        );
        let twice = settings(&args(&["fixed", "pitching", "fixed"], 1.0, 0.0));
        assert!(twice.unwrap_err().contains("given twice"));
    }
}
