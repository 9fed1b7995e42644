//! The maglev water pump on a moving deck (the paper's section IV, Fig. 11-12, Eq. 22): the
//! compiled `maglev_pump` model on a fixed, a pitching and a rolling deck.
//!
//! Each case starts with the rotor at 3000 rpm on a deck at rest and lets it settle for
//! `settle` seconds (the casing sags about 1 mm on its mounts, the bearings take the rotor's
//! weight and the unbalance response builds up); then the deck moves by Eq. 22, angle
//! D sin(2π f t') with D = π/6, f = 1/3 Hz, about a pivot 3.2 m below the casing, its
//! amplitude ramped up smoothly over `ramp` seconds (an abrupt start would give the mounts a
//! 3.5 m/s velocity step), then for `periods` deck periods at full amplitude. The result per
//! case and bearing axis is the largest relative rotor–stator displacement (the bearing's gap
//! output, measured in the casing's frame) over those periods, against the touchdown
//! clearance.
//!
//! The cases run in parallel threads, one model each.

use std::path::PathBuf;
use std::time::Instant;

use mbd_runtime::{
    CsvSink, Integrator, Method, Model, Options, RadauOptions, SparseLuKind, Statistics, Tolerance,
};

use crate::contacts::ContactLog;
use crate::error::Error;
pub use crate::integration::{Frame, Lu, MethodArg};
use crate::integration::{ROTOR_RADAU, co_rotating};
use crate::interrupt::{self, Watched};
use crate::plot::{self, Layout, Table};

/// One deck motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Case {
    /// `fixed`, `pitching` or `rolling`.
    pub name: &'static str,
    /// Roll amplitude about the deck's x axis (the rotor axis), rad.
    pub roll: f64,
    /// Pitch amplitude about the deck's y axis, rad.
    pub pitch: f64,
}

/// The paper's three cases: D = π/6 for the moving decks.
pub const CASES: [Case; 3] = [
    Case {
        name: "fixed",
        roll: 0.0,
        pitch: 0.0,
    },
    Case {
        name: "pitching",
        roll: 0.0,
        pitch: std::f64::consts::FRAC_PI_6,
    },
    Case {
        name: "rolling",
        roll: std::f64::consts::FRAC_PI_6,
        pitch: 0.0,
    },
];

/// The bearing axes reported (the model's gap outputs): the four radial ones of Fig. 12 and
/// the thrust bearing.
pub const AXES: [&str; 5] = ["front_y", "front_z", "back_y", "back_z", "axial"];

/// How the study runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Settling time on a deck at rest, s.
    pub settle: f64,
    /// Ramp-up time of the deck motion's amplitude, s.
    pub ramp: f64,
    /// Deck periods after the settling.
    pub periods: f64,
    /// Output interval, s.
    pub dt_out: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance of the positions, quaternions and controller states.
    pub atol: f64,
    /// Absolute tolerance of the velocities and quaternion rates (m/s, 1/s;
    /// [`Tolerance::with_rates`]); `None`: `atol` times [`SLOWEST_MODE`], which asks of a
    /// velocity in the slowest motion what `atol` asks of its position (and less than that
    /// of every faster one).
    pub rate_atol: Option<f64>,
    /// Run the interpreter instead of the compiled model (for comparison).
    pub interpreted: bool,
    /// The sparse LU variant. Refactoring by default (it keeps its pivot order and solves by
    /// rows): 4 % (fixed deck) and 12 % (pitching) faster than faer's supernodal LU in
    /// interleaved runs, which factorises the pump's Jacobian 3.3× faster than the
    /// simplicial one but allocates in each factorisation.
    pub lu: SparseLuKind,
    /// Condense the iteration matrices by the bodies' kinematic rows before the LU
    /// ([`Options::condense_kinematics`]; off only for comparison).
    pub condense: bool,
    /// The integration method (Radau IIA by default: the faster of the two on the pump;
    /// `docs/performance.md` compares them).
    pub method: MethodArg,
    /// The unknowns the rotor's quaternions are integrated in.
    pub frame: Frame,
    /// With co-rotating unknowns: the casing's and the rotor's positions and orientations
    /// relative to the deck, so that the iteration matrix does not turn as the deck pitches
    /// or rolls (a moving deck's cases only).
    pub deck_relative: bool,
    /// How Radau IIA decides when to renew its step size and Jacobian, with co-rotating
    /// unknowns.
    pub renewal: Renewal,
    /// Stop here instead of after the deck periods (tests: a part of the ramp), s.
    pub t_end: Option<f64>,
    /// Where the CSV files and figures go.
    pub out: PathBuf,
    /// The cases to run.
    pub cases: Vec<Case>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            settle: 1.5,
            ramp: 3.0,
            periods: 2.0,
            dt_out: 1e-3,
            rtol: 1e-6,
            atol: 1e-8,
            rate_atol: None,
            interpreted: false,
            lu: SparseLuKind::Refactoring,
            condense: true,
            method: MethodArg::Radau,
            frame: Frame::CoRotating,
            deck_relative: true,
            renewal: Renewal::Costs,
            t_end: None,
            out: PathBuf::from("results"),
            cases: CASES.to_vec(),
        }
    }
}

/// What one case gave.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Its CSV file.
    pub csv: PathBuf,
    /// Largest |gap| per axis of [`AXES`] over the deck periods at full amplitude, m.
    pub max_gap: [f64; 5],
    /// Largest |gap| per axis over the last second of the settling, m (the fixed deck's
    /// steady unbalance response).
    pub settled_gap: [f64; 5],
    /// Largest |gap| per axis from the start of the deck's motion (ramp included), m.
    pub moving_gap: [f64; 5],
    /// The CSV's rows, as read back after the run.
    pub table: Table,
    /// Integrator statistics.
    pub stats: Statistics,
    /// Wall time, s.
    pub wall: f64,
    /// Simulated time reached, s.
    pub t: f64,
    /// The run's error, if it stopped early (its rows up to then are in the CSV).
    pub error: Option<String>,
    /// The touchdown bearings' contacts, in order of onset.
    pub contacts: Vec<crate::contacts::Contact>,
    /// Its event log, beside the CSV (`pump_<case>.events.csv`).
    pub events: PathBuf,
}

impl CaseResult {
    /// Simulated seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        self.t / self.wall
    }
}

/// The study's results.
#[derive(Clone, Debug)]
pub struct Report {
    /// Per case, in the order of [`Settings::cases`].
    pub cases: Vec<CaseResult>,
    /// The touchdown clearance of the radial bearings, m.
    pub clearance: f64,
    /// The figures written, one per axis.
    pub figures: Vec<PathBuf>,
    /// Wall time of the whole study, s: the models' builds (the interpreter's front end with
    /// `interpreted`), the cases in parallel, their CSV files read back, and the figures.
    pub wall: f64,
    /// The cores the cases shared (`std::thread::available_parallelism`).
    pub cores: usize,
}

impl Report {
    /// The simulated seconds of all its cases.
    pub fn simulated(&self) -> f64 {
        self.cases.iter().map(|c| c.t).sum()
    }
}

/// The touchdown clearance of the pump's radial bearings (of `amb_front_y`).
fn clearance() -> Result<f64, String> {
    bearing_clearances().map(|c| c[0])
}

/// The touchdown clearance of each bearing of [`AXES`] (the bearing `amb_<axis>`), m.
fn bearing_clearances() -> Result<[f64; 5], String> {
    let model = crate::models::check(&super::source("maglev_pump")?)?;
    let mut clearances = [0.0; 5];
    for (c, axis) in clearances.iter_mut().zip(AXES) {
        *c = mbd_compiler::analysis::bearing_clearance(&model, &format!("amb_{axis}"))
            .map_err(|e| e.to_string())?
            .ok_or_else(|| format!("the pump's bearing amb_{axis} gives no touchdown clearance"))?;
    }
    Ok(clearances)
}

fn model(interpreted: bool) -> Result<Box<dyn Model>, String> {
    if interpreted {
        Ok(crate::models::interpret(&super::source("maglev_pump")?)?)
    } else {
        super::compiled("maglev_pump")
    }
}

/// How Radau IIA renews its step size and Jacobian in co-rotating unknowns (`--renewal`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Renewal {
    /// By what keeping them has cost, against the pump's measured renewal costs
    /// ([`crate::integration::ROTOR_RADAU`]), within the window 0.9..2 and Newton's rate 0.1
    /// (`docs/performance.md` compares the two).
    Costs,
    /// RADAU5's rules alone: the step kept while the proposed one is within 0.99..2 of it
    /// (RADAU5's advice for large systems), the Jacobian while Newton contracts by 0.1. Such a
    /// window can hold the step at up to half of what the error test allows for a whole run
    /// (at two thirds, on the rolling deck).
    Radau5,
}

/// The slowest oscillation of the pump at rest, rad/s: the smallest |λ| of the complex
/// eigenvalues of its linearised model at t = 0 ([`mbd_runtime::linearise::eigenvalues`];
/// 52.0 rad/s, 8.3 Hz, damped by ζ = 0.05; checked by the test
/// `the_slowest_mode_is_the_one_the_rate_tolerance_assumes`). The deck's 1/3 Hz is no mode:
/// it moves the casing and the rotor together, and their positions hold atol themselves.
pub const SLOWEST_MODE: f64 = 52.0;

impl Settings {
    /// The velocities' and rates' absolute tolerance: `rate_atol`, or `atol ·`
    /// [`SLOWEST_MODE`].
    pub fn rate_atol(&self) -> f64 {
        self.rate_atol.unwrap_or(self.atol * SLOWEST_MODE)
    }
}

/// The pump as a case integrates it: the deck's motion set, in the unknowns of
/// `settings.frame` (and relative to a moving deck with `deck_relative`).
pub fn case_model(case: Case, settings: &Settings) -> Result<Box<dyn Model>, String> {
    let mut m = model(settings.interpreted)?;
    let set = |m: &mut Box<dyn Model>, name: &str, value: f64| {
        m.set_param(name, value).map_err(|e| e.to_string())
    };
    set(&mut m, "roll", case.roll)?;
    set(&mut m, "pitch", case.pitch)?;
    set(&mut m, "deck_start", settings.settle)?;
    set(&mut m, "deck_ramp", settings.ramp)?;
    if settings.frame == Frame::CoRotating {
        // A fixed deck is the world frame: taking the bodies relative to it would only cost
        // the transforms (14 % more instructions per step on the fixed deck).
        let moving = case.roll != 0.0 || case.pitch != 0.0;
        m = co_rotating(m, (settings.deck_relative && moving).then_some("deck"))?;
    }
    Ok(m)
}

/// The integrator's options of the study for `model` (as [`case_model`] gives it).
pub fn options(settings: &Settings, model: &dyn Model) -> Options {
    Options {
        method: match settings.method {
            MethodArg::Bdf => Method::bdf(),
            // In co-rotating unknowns a Jacobian stays good over many steps (ROTOR_RADAU); in
            // inertial unknowns RADAU5's defaults are the faster.
            MethodArg::Radau => Method::Radau5(match (settings.frame, settings.renewal) {
                (Frame::CoRotating, Renewal::Costs) => ROTOR_RADAU,
                (Frame::CoRotating, Renewal::Radau5) => RadauOptions {
                    jacobian_reuse: ROTOR_RADAU.jacobian_reuse,
                    keep_step: [0.99, 2.0],
                    costs: None,
                },
                (Frame::Inertial, _) => RadauOptions::default(),
            }),
        },
        condense_kinematics: settings.condense,
        atol: Tolerance::with_rates(model, settings.atol, settings.rate_atol()),
        ..Options::with_tolerances(settings.rtol, settings.atol)
    }
}

/// Runs one case into `out/pump_<case>.csv`.
pub fn run_case(case: Case, settings: &Settings) -> Result<CaseResult, String> {
    let m = case_model(case, settings)?;
    let freq = mbd_models::maglev_pump::Params::default().deck_freq;
    let full = settings.settle + settings.ramp;
    let t_end = settings.t_end.unwrap_or(full + settings.periods / freq);
    let Ran {
        csv,
        table,
        contacts,
        events,
        stats,
        wall,
        t: reached,
        error,
    } = integrate(
        m,
        case.name,
        settings,
        t_end,
        &format!("pump_{}.csv", case.name),
    )?;
    let t = table.column("t")?;
    let mut max_gap = [0.0; 5];
    let mut settled_gap = [0.0; 5];
    let mut moving_gap = [0.0; 5];
    for (k, axis) in AXES.iter().enumerate() {
        let gap = table.column(axis)?;
        for (&ti, &g) in t.iter().zip(gap) {
            if ti >= settings.settle {
                moving_gap[k] = f64::max(moving_gap[k], g.abs());
            }
            if ti >= full {
                max_gap[k] = f64::max(max_gap[k], g.abs());
            } else if ti >= settings.settle - 1.0 {
                settled_gap[k] = f64::max(settled_gap[k], g.abs());
            }
        }
    }
    Ok(CaseResult {
        case,
        csv,
        max_gap,
        settled_gap,
        moving_gap,
        table,
        stats,
        wall,
        t: reached,
        error,
        contacts,
        events,
    })
}

/// What [`integrate`] gives: the run's CSV file and its rows as read back, its contacts and
/// event log, its statistics, wall time, the time reached and why it stopped early, if it did.
pub struct Ran {
    /// The CSV file.
    pub csv: PathBuf,
    /// The CSV's rows.
    pub table: Table,
    /// The touchdown bearings' contacts.
    pub contacts: Vec<crate::contacts::Contact>,
    /// The event log beside the CSV.
    pub events: PathBuf,
    /// Integrator statistics.
    pub stats: Statistics,
    /// Wall time, s.
    pub wall: f64,
    /// The time reached, s.
    pub t: f64,
    /// The run's error, if it stopped early.
    pub error: Option<String>,
}

/// Integrates the pump `m` (named `label` in messages) from 0 to `t_end` with the study's
/// options, a row every `settings.dt_out`, into the CSV file `name` in `settings.out` (its
/// units beside it) and its event log, and reads the rows back. The rows go to memory (a few
/// MB) and the file is written whole when the run ends, however it ends: a reader never sees
/// half a row, a failed write leaves no half file.
pub fn integrate(
    m: Box<dyn Model>,
    label: &str,
    settings: &Settings,
    t_end: f64,
    name: &str,
) -> Result<Ran, String> {
    let n_out = (t_end / settings.dt_out).round().max(1.0) as usize;
    let times: Vec<f64> = (1..=n_out)
        .map(|k| k as f64 * t_end / n_out as f64)
        .collect();
    std::fs::create_dir_all(&settings.out)
        .map_err(|e| format!("cannot create {}: {e}", settings.out.display()))?;
    let csv = settings.out.join(name);
    let csv = csv.as_path();
    let description = m.description().cloned();
    let mut sink = Watched(ContactLog::new(
        CsvSink::new(Vec::new()),
        description.as_ref(),
    ));
    crate::models::write_units(&*m, csv)?;
    let options = options(settings, &*m);
    let start = Instant::now();
    let mut integrator = Integrator::new(m, 0.0, options)
        .and_then(|i| i.with_sparse_lu(settings.lu))
        .map_err(|e| format!("{label}: {e}"))?;
    let error = integrator
        .run(&times, &mut sink, None)
        .err()
        .map(|e| e.to_string());
    let wall = start.elapsed().as_secs_f64();
    let events = crate::simulate::events_path(csv);
    let log = crate::contacts::events_csv(&sink.0, &integrator.model().root_names());
    crate::files::write_whole(&events, log.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", events.display()))?;
    let contacts = sink.0.contacts().to_vec();
    crate::files::write_whole(csv, &sink.0.inner.into_inner())
        .map_err(|e| format!("cannot write {}: {e}", csv.display()))?;
    Ok(Ran {
        csv: csv.to_path_buf(),
        table: Table::read(csv)?,
        contacts,
        events,
        stats: integrator.stats(),
        wall,
        t: integrator.t(),
        error,
    })
}

/// Runs the cases in parallel, draws one figure per bearing axis comparing them (Fig. 12),
/// and returns the results.
pub fn run(settings: &Settings) -> Result<Report, String> {
    if settings.cases.is_empty() {
        return Err("no case to run: give at least one of fixed, pitching, rolling".into());
    }
    let start = Instant::now();
    let clearance = clearance()?;
    let results: Vec<Result<CaseResult, String>> = std::thread::scope(|scope| {
        let handles: Vec<_> = settings
            .cases
            .iter()
            .map(|&case| scope.spawn(move || run_case(case, settings)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err("a case's thread panicked".into()))
            })
            .collect()
    });
    let cases = results.into_iter().collect::<Result<Vec<_>, String>>()?;
    if interrupt::requested() {
        // Ctrl-C: no figures; each case's rows are in its CSV file.
        let kept: Vec<String> = cases
            .iter()
            .map(|c| {
                format!(
                    "{} reached t = {:.3} s, {} keeps its {} rows",
                    c.case.name,
                    c.t,
                    c.csv.display(),
                    c.table.rows()
                )
            })
            .collect();
        return Err(format!(
            "the pump study was stopped by Ctrl-C before its figures: {}",
            kept.join("; ")
        ));
    }
    let mut figures = Vec::new();
    let tables: Vec<&Table> = cases.iter().map(|c| &c.table).collect();
    let rows = tables.iter().map(|t| t.rows()).min().unwrap_or(0);
    for axis in AXES {
        let mut names = vec!["t".to_string()];
        let mut units = vec!["s".to_string()];
        let mut columns = vec![tables[0].column("t")?[..rows].to_vec()];
        for (case, table) in cases.iter().zip(&tables) {
            names.push(case.case.name.to_string());
            units.push("um".to_string());
            columns.push(
                table.column(axis)?[..rows]
                    .iter()
                    .map(|g| g * 1e6)
                    .collect(),
            );
        }
        // The clearance goes into the title, not as lines at ±250 um: on that scale the
        // cases' few micrometres would be one flat band.
        let table = Table {
            names,
            columns,
            units,
        };
        let path = settings.out.join(format!("pump_{axis}.svg"));
        let ys: Vec<String> = table.names[1..].to_vec();
        plot::draw(
            &table,
            "t",
            &ys,
            Layout::Together,
            &path,
            &format!(
                "rotor-stator displacement at {axis} (um; touchdown at +-{:.0}), deck moving \
                 from t = {} s",
                clearance * 1e6,
                settings.settle
            ),
        )?;
        figures.push(path);
    }
    Ok(Report {
        cases,
        clearance,
        figures,
        wall: start.elapsed().as_secs_f64(),
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
    })
}

/// The table the command prints: the largest relative displacement per bearing axis and case
/// against the clearance, with the margin; then each run's cost.
pub fn table(report: &Report) -> String {
    let mut s = format!(
        "largest relative rotor-stator displacement over the deck periods at full amplitude (touchdown clearance {:.0} um)\n",
        report.clearance * 1e6
    );
    s.push_str(&format!("{:<10}", "axis"));
    for c in &report.cases {
        s.push_str(&format!(" {:>22}", c.case.name));
    }
    s.push('\n');
    for (k, axis) in AXES.iter().enumerate() {
        s.push_str(&format!("{axis:<10}"));
        for c in &report.cases {
            let g = c.max_gap[k];
            let margin = 100.0 * (1.0 - g / report.clearance);
            s.push_str(&format!(" {:>8.2} um ({:>5.1}% left)", g * 1e6, margin));
        }
        s.push('\n');
    }
    s.push_str("\nrun          simulated  wall      real-time  steps   Jacobians  csv\n");
    for c in &report.cases {
        s.push_str(&format!(
            "{:<12} {:>7.2} s  {:>7.2} s  {:>8.3}x  {:>6}  {:>9}  {}{}\n",
            c.case.name,
            c.t,
            c.wall,
            c.real_time_factor(),
            c.stats.steps,
            c.stats.jacobian_evaluations,
            c.csv.display(),
            c.error
                .as_ref()
                .map(|e| format!("  STOPPED: {e}"))
                .unwrap_or_default()
        ));
    }
    for c in &report.cases {
        let contacts = crate::contacts::summary(&c.contacts, c.t);
        s.push_str(&format!(
            "{:<12} touchdown bearings: {}\n",
            c.case.name,
            match contacts {
                Some(text) => format!(
                    "\n  {}\n  events: {}",
                    text.replace('\n', "\n  "),
                    c.events.display()
                ),
                None => "no contact".to_string(),
            }
        ));
    }
    let simulated = report.simulated();
    let cases = match report.cases.len() {
        1 => "1 case".to_string(),
        n => format!("{n} cases in parallel"),
    };
    s.push_str(&format!(
        "{:<12} {:>7.2} s  {:>7.2} s  {:>8.3}x  ({cases} on {} cores: the simulated seconds \
         over the whole study's wall time, builds and figures included)\n",
        "study",
        simulated,
        report.wall,
        simulated / report.wall,
        report.cores,
    ));
    s
}

/// `mbd pump`'s arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Deck periods after the settling (the paper's f = 1/3 Hz: 3 s each).
    #[arg(long, default_value_t = 2.0)]
    pub periods: f64,
    /// Settling time on a deck at rest before it moves, s.
    #[arg(long, default_value_t = 1.5)]
    pub settle: f64,
    /// Ramp-up time of the deck motion's amplitude, s.
    #[arg(long, default_value_t = 3.0)]
    pub ramp: f64,
    /// Directory for the CSV files and figures.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
    /// Run the interpreter instead of the compiled model (slower; for comparison).
    #[arg(long)]
    pub interpreted: bool,
    /// The cases to run (fixed, pitching, rolling).
    #[arg(long, value_delimiter = ',', default_value = "fixed,pitching,rolling")]
    pub cases: Vec<String>,
    /// The sparse LU variant: refactoring (the fastest on the pump), supernodal or simplicial.
    #[arg(long, value_enum, default_value_t = Lu::Refactoring)]
    pub lu: Lu,
    /// Factorise the whole iteration matrices instead of first eliminating the bodies'
    /// velocities by their kinematic rows (slower; for comparison).
    #[arg(long)]
    pub no_condense: bool,
    /// The integration method.
    #[arg(long, value_enum, default_value_t = MethodArg::Radau)]
    pub method: MethodArg,
    /// The unknowns of the rotor's quaternions: co-rotating (relative to its steady spin, so
    /// that the iteration matrix does not turn with it) or inertial (as the model states them).
    #[arg(long, value_enum, default_value_t = Frame::CoRotating)]
    pub frame: Frame,
    /// With co-rotating unknowns, integrate the casing's and the rotor's positions and
    /// orientations in the world frame instead of relative to the deck (slower on a moving
    /// deck, whose motion then turns the iteration matrix; for comparison).
    #[arg(long)]
    pub world_positions: bool,
    /// How Radau IIA decides when to renew its step size and Jacobian in co-rotating
    /// unknowns: by what keeping them has cost, or by RADAU5's rules alone (for comparison).
    #[arg(long, value_enum, default_value_t = Renewal::Costs)]
    pub renewal: Renewal,
    /// Relative tolerance of the integrator's local error test (at least 2.2e-14, 100 ε:
    /// below that the unknowns' own rounding errors exceed it).
    #[arg(long, value_name = "R", default_value_t = Settings::default().rtol)]
    pub rtol: f64,
    /// Absolute tolerance of the integrator's local error test, for every unknown but the
    /// velocities (--rate-atol): m for the positions the gaps are made of. docs/performance.md
    /// gives the gaps' error and the speed for several values (`cargo bench -p mbd-cli --bench
    /// pump_tolerances`).
    #[arg(long, value_name = "A", default_value_t = Settings::default().atol)]
    pub atol: f64,
    /// Absolute tolerance of the velocities and quaternion rates (m/s, 1/s). Default: A
    /// times the pump's slowest mode, 52.0 rad/s (5.2e-7 at the defaults), which asks of a
    /// velocity in the slowest motion what A asks of its position.
    #[arg(long, value_name = "V")]
    pub rate_atol: Option<f64>,
}

/// The study's settings from `mbd pump`'s flags, or why the flags are refused.
fn settings(args: &Args) -> Result<Settings, String> {
    if !(args.periods > 0.0 && args.periods.is_finite()) {
        return Err(format!("--periods must be positive, got {}", args.periods));
    }
    if !(args.settle >= 0.0 && args.settle.is_finite()) {
        return Err(format!(
            "--settle must be zero or positive, got {}",
            args.settle
        ));
    }
    if !(args.ramp > 0.0 && args.ramp.is_finite()) {
        return Err(format!("--ramp must be positive, got {}", args.ramp));
    }
    // Flags that the other method or unknowns would ignore.
    if args.world_positions && args.frame == Frame::Inertial {
        return Err(
            "--world-positions applies to --frame co-rotating; in inertial unknowns \
                    every position is in the world frame already"
                .into(),
        );
    }
    if args.renewal != Renewal::Costs
        && (args.frame == Frame::Inertial || args.method == MethodArg::Bdf)
    {
        return Err(
            "--renewal applies to Radau IIA (--method radau) with --frame co-rotating, \
                    where mbd pump tunes its renewals"
                .into(),
        );
    }
    crate::flags::check_rtol(args.rtol)?;
    let rate_atol = args.rate_atol.map(|value| ("--rate-atol", value));
    let tolerances = [("--atol", args.atol)];
    for (flag, value) in tolerances.into_iter().chain(rate_atol) {
        if !(value > 0.0 && value.is_finite()) {
            return Err(format!("{flag} must be positive, got {value}"));
        }
    }
    let cases = args
        .cases
        .iter()
        .map(|name| {
            CASES
                .iter()
                .copied()
                .find(|c| c.name == name)
                .ok_or_else(|| format!("no case `{name}`; the cases are fixed, pitching, rolling"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let settings = Settings {
        cases,
        settle: args.settle,
        ramp: args.ramp,
        periods: args.periods,
        interpreted: args.interpreted,
        lu: args.lu.into(),
        condense: !args.no_condense,
        out: args.out.clone(),
        method: args.method,
        frame: args.frame,
        deck_relative: !args.world_positions,
        renewal: args.renewal,
        rtol: args.rtol,
        atol: args.atol,
        rate_atol: args.rate_atol,
        ..Settings::default()
    };
    Ok(settings)
}

/// Runs `mbd pump`.
pub fn command(args: &Args) -> Result<(), Error> {
    let settings = settings(args).map_err(Error::Usage)?;
    let report = run(&settings).map_err(|e| match interrupt::requested() {
        true => Error::Interrupted(e),
        false => Error::Run(e),
    })?;
    crate::stdout::say_text(&table(&report));
    crate::say!(
        "figures: {}",
        report
            .figures
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(peak) = crate::memory::peak_note() {
        crate::say!("{peak}");
    }
    if report.cases.iter().any(|c| c.error.is_some()) {
        return Err(Error::Run(
            "a case stopped early (its rows so far are in its CSV file)".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case_result(case: Case, t: f64, wall: f64) -> CaseResult {
        CaseResult {
            case,
            csv: PathBuf::from(format!("pump_{}.csv", case.name)),
            max_gap: [1e-6; 5],
            settled_gap: [1e-6; 5],
            moving_gap: [1e-6; 5],
            table: Table {
                names: vec!["t".into()],
                columns: vec![vec![t]],
                units: vec!["s".into()],
            },
            stats: Statistics::default(),
            wall,
            t,
            error: None,
            contacts: Vec::new(),
            events: PathBuf::from(format!("pump_{}.events.csv", case.name)),
        }
    }

    /// Each case's line gives its own real-time factor; the study's line adds the simulated
    /// seconds of the cases and divides by the whole study's wall time.
    #[test]
    fn the_table_gives_each_case_and_the_whole_study() {
        let report = Report {
            cases: vec![
                case_result(CASES[0], 10.5, 0.5),
                case_result(CASES[2], 10.5, 1.5),
            ],
            clearance: 250e-6,
            figures: Vec::new(),
            wall: 1.75,
            cores: 2,
        };
        let table = table(&report);
        let line = |name: &str| {
            table
                .lines()
                .find(|l| l.starts_with(name))
                .unwrap_or_else(|| panic!("no `{name}` line in:\n{table}"))
                .split_whitespace()
                .collect::<Vec<_>>()
        };
        assert_eq!(line("fixed")[1..6], ["10.50", "s", "0.50", "s", "21.000x"]);
        assert_eq!(line("rolling")[1..6], ["10.50", "s", "1.50", "s", "7.000x"]);
        // 21 simulated seconds in 1.75 s.
        assert_eq!(
            line("study")[1..7],
            ["21.00", "s", "1.75", "s", "12.000x", "(2"]
        );
        assert!(
            table.contains("(2 cases in parallel on 2 cores: "),
            "{table}"
        );
        assert!(table.contains("99.6% left"), "{table}");
    }
}
