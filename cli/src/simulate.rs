//! `mbd simulate`: loads a model (a `.mbd` file, run by the interpreter, or a model compiled
//! into `mbd-models` by name), sets its params, integrates it (BDF or Radau IIA, `--method`;
//! spinning bodies in inertial or co-rotating unknowns, `--frame`, and the bodies on a moving
//! base relative to it, `--relative-to`; each chosen from the model's description unless a flag
//! says, `integration::Plan`), streams the outputs to CSV (their units beside it,
//! `plot::units_path`, and for a model with root functions its events, [`events_path`]) with
//! a progress bar on a terminal, and prints a summary.

use std::io::{BufWriter, IsTerminal};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use mbd_runtime::{
    CsvSink, Event, Header, IntegrateError, Integrator, Model, Options, ParamError, Progress,
    RadauCosts, Sink, Statistics, Tolerance,
};

use crate::contacts::{self, ContactLog};
use crate::error::Error;
use crate::flags::{check_rtol, parse_assignment, parse_costs, parse_range};
use crate::integration::{Choices, Frame, Lu, MethodArg, Plan, Traits, co_rotating};
use crate::models::load;
use crate::plot;
use mbd_runtime::contract::rules::shown;

/// The options of `mbd simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// A `.mbd` file (checked, lowered and run by the interpreter), or the name of a model
    /// compiled into mbd (see the list below).
    #[arg(value_name = "MODEL")]
    pub model: String,
    /// The end time, in seconds; the run starts at t = 0.
    #[arg(long, value_name = "T")]
    pub t_end: f64,
    /// The output interval: a CSV row every D seconds, and one at T_END (default: T_END/1000).
    #[arg(long, value_name = "D")]
    pub dt_out: Option<f64>,
    /// Sets a param of the model before the run, e.g. `--set m=60` (repeat for several). An
    /// unknown name gives an error that lists the model's params.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Relative tolerance of the integrator's local error test (at least 2.2e-14, 100 ε: below
    /// that the unknowns' own rounding errors exceed it, and the run is refused).
    #[arg(long, value_name = "R", default_value = "1e-6")]
    pub rtol: f64,
    /// Absolute tolerance of the integrator's local error test (all unknowns, but the
    /// velocities with --rate-atol).
    #[arg(long, value_name = "A", default_value = "1e-8")]
    pub atol: f64,
    /// Absolute tolerance of the velocities and quaternion rates, the unknowns the model's
    /// kinematic rows define (m/s, 1/s). A velocity error δv in a motion at ω moves its
    /// position by δv/ω, so A·ω asks of the motions at ω and above what A asks of their
    /// positions. Default: for a model with a rotor, A times its slowest oscillation (the
    /// pump's: 52 rad/s, as `mbd pump` uses); otherwise A.
    #[arg(long, value_name = "V")]
    pub rate_atol: Option<f64>,
    /// The integration method (default: Radau IIA for a model with a rotor, a body that spins
    /// at t = 0 faster than the model's slowest oscillation; BDF otherwise; the run's first
    /// line says what it chose and why).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// The unknowns of bodies that spin at t = 0: inertial (the model's quaternions) or
    /// co-rotating (relative to each one's initial spin: the same solution, with an iteration
    /// matrix that does not turn with a rotor; see `mbd pump`). Default: co-rotating for a
    /// model with a rotor (see --method).
    #[arg(long, value_enum)]
    pub frame: Option<Frame>,
    /// With co-rotating unknowns: every body's position and orientation relative to this
    /// frame of the model (a moving base, such as `mbd pump`'s `deck`), so that the iteration
    /// matrix does not turn with the base either; `ground` keeps them in the world. The same
    /// solution, while the frame turns a spinning body's axis by less than half a turn.
    /// Default: the model's one frame that moves during the run, if it has exactly one.
    #[arg(long, value_name = "FRAME")]
    pub relative_to: Option<String>,
    /// Radau IIA keeps its Jacobian while Newton contracts at least this fast (RADAU5's THET;
    /// default 0.1 in co-rotating unknowns, where Jacobians stay valid for long, RADAU5's
    /// 0.001 otherwise).
    #[arg(long, value_name = "RATE")]
    pub jacobian_reuse: Option<f64>,
    /// Radau IIA keeps its step size (and its factorisations) while the proposed one is
    /// within LO..HI times it (RADAU5's WORK(5), WORK(6); default 0.9,2 in co-rotating
    /// unknowns, RADAU5's 1,1.2 otherwise). Given as `LO,HI` with 0 < LO <= 1 <= HI.
    #[arg(long, value_name = "LO,HI", value_parser = parse_range)]
    pub keep_step: Option<[f64; 2]>,
    /// Radau IIA's renewal costs in Newton iterations, `FACTORISATION,JACOBIAN` (a real and a
    /// complex factorisation; a Jacobian evaluation): within --keep-step and
    /// --jacobian-reuse it also renews a step kept shorter than proposed, or a Jacobian that
    /// costs extra iterations, once keeping it has cost that much (default 4.7,3 in
    /// co-rotating unknowns, measured on the pump; RADAU5's rules alone otherwise).
    #[arg(long, value_name = "F,J", value_parser = parse_costs)]
    pub costs: Option<[f64; 2]>,
    /// The sparse LU of the iteration matrices (default: the refactoring one for a model with
    /// a rotor under Radau IIA; otherwise a dense LU for small models, faer's simplicial LU for
    /// large ones).
    #[arg(long, value_enum)]
    pub lu: Option<Lu>,
    /// The most integration steps before the run stops with an error.
    #[arg(long, value_name = "N", default_value_t = Options::default().max_steps)]
    pub max_steps: usize,
    /// The CSV file to write: a header `t,<outputs>`, then one row per output time (default:
    /// `<model>.csv` in the current directory, after the file stem or the compiled model's
    /// name). Beside it go the outputs' units (`<name>.units.csv`) and, for a model with root
    /// functions, its events (`<name>.events.csv`: `t,root,direction,peak_force`, written at
    /// the end of the run, also of one that failed).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Also draw every output over time into this SVG file after the run, one panel per
    /// output (`mbd plot` draws chosen columns).
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Write the CSV even if it would be larger than 1 GB (estimated before the run from the
    /// rows and columns; without this flag such a run is refused).
    #[arg(long)]
    pub large_output: bool,
}

/// The `after_help` of `mbd simulate`: examples and the compiled models.
pub fn after_help() -> String {
    format!(
        "\
Examples:
  mbd simulate double_pendulum --t-end 2
      the compiled double pendulum for 2 s: a row every 2 ms in double_pendulum.csv
  mbd simulate generated/models/sdof_amb.mbd --t-end 0.5 --dt-out 1e-3 --set m=60 --plot sdof_amb.svg
      a model file through the interpreter, its param m changed, the outputs also drawn

The summary (steps, evaluations, events, wall time, real-time factor) goes to stdout. When
the integrator fails, the run stops with the error and the time reached, exits with 1, and
the CSV keeps every row written before the failure (--plot draws them), the events file
every event located before it.

Compiled models: {}",
        mbd_models::COMPILED.join(", ")
    )
}

/// The most output rows a run may ask for, even with `--large-output`: the output times are
/// held in memory (8 bytes each), and a typo in `--dt-out` should not fill it.
const MAX_ROWS: f64 = 1e8;

/// The `--set` values, set as one change (so that values admissible together may come in any
/// order); a refusal names the flag and the model's rule it breaks.
pub fn set_params(model: &mut dyn Model, set: &[(String, f64)]) -> Result<(), Error> {
    let values: Vec<(&str, f64)> = set.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    model.set_params(&values).map_err(|e| {
        let flag = match &e {
            ParamError::Unknown { name, .. }
            | ParamError::NonFinite { name, .. }
            | ParamError::Invalid { name, .. } => set.iter().rev().find(|(n, _)| n == name),
        };
        match flag {
            Some((name, value)) => Error::Usage(format!("--set {name}={}: {e}", shown(*value))),
            None => Error::Usage(format!("--set: {e}")),
        }
    })
}

/// How a run is integrated, as `mbd simulate`'s flags or a sweep plan's `[run]` table give it:
/// the tolerances, the step limit and the choices left to [`Plan::choose`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// The relative tolerance.
    pub rtol: f64,
    /// The most integration steps.
    pub max_steps: usize,
    /// The method, the unknowns, the LU and the absolute tolerances (`None`: chosen from the
    /// model's description).
    pub choices: Choices,
}

/// A model made ready to integrate by [`prepare`]: in the unknowns its plan chose, with the
/// integrator's options.
pub struct Prepared {
    /// The model as integrated (a co-rotating wrapper's, if the plan says so).
    pub model: Box<dyn Model>,
    /// The integrator's options.
    pub options: Options,
    /// How it is integrated, and why.
    pub plan: Plan,
}

/// The step from a loaded model (its params set) to what [`start`] integrates, shared by
/// `mbd simulate` and `mbd sweep`: the tolerances checked, the model's traits over a run to
/// `t_end` read from its description ([`Traits::of`]), the plan chosen ([`Plan::choose`]), the
/// model wrapped in co-rotating unknowns when the plan says so, and the options made
/// (the velocities' atol by the plan's rate). `name` names the model in errors.
pub fn prepare(
    mut model: Box<dyn Model>,
    name: &str,
    t_end: f64,
    settings: &RunSettings,
) -> Result<Prepared, Error> {
    check_rtol(settings.rtol).map_err(Error::Usage)?;
    let choices = &settings.choices;
    if let Some(v) = choices.rate_atol
        && !(v > 0.0 && v.is_finite())
    {
        return Err(Error::Usage(format!(
            "--rate-atol must be positive, got {v}"
        )));
    }
    let traits = Traits::of(&*model, t_end).map_err(|e| Error::Model(format!("{name}: {e}")))?;
    let plan = Plan::choose(&traits, choices).map_err(Error::Usage)?;
    if plan.frame == Frame::CoRotating {
        model = co_rotating(model, plan.carrier.as_deref())
            .map_err(|e| Error::Model(format!("{name}: {e}")))?;
    }
    let options = Options {
        max_steps: settings.max_steps,
        method: plan.method,
        // The pairs of the model as integrated (a co-rotating wrapper's).
        atol: match plan.rate_atol {
            Some(rate_atol) => Tolerance::with_rates(&*model, choices.atol, rate_atol),
            None => Tolerance::Scalar(choices.atol),
        },
        ..Options::with_tolerances(settings.rtol, choices.atol)
    };
    Ok(Prepared {
        model,
        options,
        plan,
    })
}

/// The integrator of a [`prepare`]d model from t = 0, with its plan's sparse LU.
pub fn start(
    model: Box<dyn Model>,
    options: Options,
    plan: &Plan,
    name: &str,
) -> Result<Integrator<Box<dyn Model>>, Error> {
    Integrator::new(model, 0.0, options)
        .and_then(|i| match plan.lu {
            Some(lu) => i.with_sparse_lu(lu.into()),
            None => Ok(i),
        })
        .map_err(|e| Error::Run(format!("{name}: cannot start the run: {e}")))
}

/// The largest CSV file a run writes without `--large-output`, bytes (1 GB).
const LARGE_OUTPUT: f64 = 1e9;

/// What a value takes in the CSV file, bytes: a full-precision number and its comma
/// (`-1.2345678901234567e-10,`, 24; short ones such as the times take fewer).
const BYTES_PER_VALUE: f64 = 24.0;

/// `mbd simulate`.
pub fn run(args: &Args) -> Result<(), Error> {
    let rows_asked = output_rows(args.t_end, args.dt_out).map_err(Error::Usage)?;
    check_rtol(args.rtol).map_err(Error::Usage)?;
    let (name, mut model) = load(&args.model)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{name}.csv")));
    if !args.large_output {
        check_output_size(rows_asked, 1 + model.n_outputs(), &out).map_err(Error::Usage)?;
    }
    let times = output_times(args.t_end, args.dt_out).map_err(Error::Usage)?;
    set_params(&mut *model, &args.set)?;
    let settings = RunSettings {
        rtol: args.rtol,
        max_steps: args.max_steps,
        choices: Choices {
            method: args.method,
            frame: args.frame,
            relative_to: args.relative_to.clone(),
            jacobian_reuse: args.jacobian_reuse,
            keep_step: args.keep_step,
            costs: args.costs.map(|[factorisation, jacobian]| RadauCosts {
                factorisation,
                jacobian,
            }),
            lu: args.lu,
            atol: args.atol,
            rate_atol: args.rate_atol,
        },
    };
    let Prepared {
        model,
        options,
        plan,
    } = prepare(model, &name, args.t_end, &settings)?;
    crate::say!("{name}: {}", plan.describe());
    crate::models::write_units(&*model, &out)?;
    let started = Instant::now();
    let mut integrator = start(model, options, &plan, &name)?;
    let file = open_locked(&out)?;
    let description = integrator.model().description().cloned();
    let mut sink = ContactLog::new(
        Tracked::new(CsvSink::new(BufWriter::new(file))),
        description.as_ref(),
    );
    let bar = progress_bar();
    let mut last_position = u64::MAX;
    let mut on_progress = |p: Progress| {
        if let Some(bar) = &bar {
            let position = (p.fraction * BAR_LENGTH as f64) as u64;
            if position != last_position {
                last_position = position;
                bar.set_position(position);
                bar.set_message(format!("t = {:.4e}", p.t));
            }
        }
    };
    let result = integrator.run(&times, &mut sink, Some(&mut on_progress));
    let wall = started.elapsed();
    // The events of a failed run are kept too: they may tell why it failed.
    let has_roots = integrator.model().n_roots() > 0;
    let root_names = integrator.model().root_names();
    let events_file = events_path(&out);
    let events_written = match has_roots {
        true => crate::files::write_whole(
            &events_file,
            contacts::events_csv(&sink, &root_names).as_bytes(),
        )
        .map_err(|e| Error::write(&events_file, e)),
        false => Ok(()),
    };
    let contact_summary = contacts::summary(sink.contacts(), integrator.t());
    let sink = sink.inner;
    let (rows_written, last_row, non_finite) = (sink.rows, sink.last_t, sink.non_finite_report());
    // Flushed and closed (which releases the lock) before the figure reads it back.
    sink.inner
        .into_inner()
        .into_inner()
        .map_err(|e| Error::write(&out, e.into_error()))?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let summary = Summary {
        name: &name,
        stats: integrator.stats(),
        unknowns: integrator.unknown_names().len(),
        solver: integrator.solver_name(),
        wall,
        t_reached: integrator.t().min(args.t_end),
        finished: result.is_ok(),
        rows: rows_written,
        last_row,
        out: &out,
        events: has_roots.then(|| EventLog {
            path: &events_file,
            counts: event_counts(&root_names, integrator.events()),
            total: integrator.events().len(),
        }),
    };
    summary.print();
    if let Some(contacts) = contact_summary {
        crate::say!("contacts of the touchdown bearings:\n{contacts}");
    }
    // A failed run's rows are drawn too: they show how it went wrong.
    let plotted = match &args.plot {
        Some(svg) if rows_written > 0 => draw_outputs(&out, svg, &name),
        _ => Ok(()),
    };
    if let Err(IntegrateError::Stopped { t }) = result {
        let kept = match last_row {
            Some(last) => format!(
                "{} keeps the {} written, t = 0 … {} (the header and whole rows)",
                out.display(),
                rows(rows_written),
                short(last)
            ),
            None => format!("{} has the header only (no rows)", out.display()),
        };
        let plot_failed = match plotted {
            Err(p) => format!("\nalso: {p}"),
            Ok(()) => String::new(),
        };
        return Err(Error::Interrupted(format!(
            "{name}: stopped by Ctrl-C at t = {} s of {} s; {kept}{plot_failed}{}",
            short(t),
            short(args.t_end),
            also(&events_written)
        )));
    }
    if let Err(e) = result {
        let kept = match last_row {
            Some(t) => format!(
                "{} keeps the {} written before the failure, up to t = {}",
                out.display(),
                rows(rows_written),
                short(t)
            ),
            None => format!("{} has the header only (no rows)", out.display()),
        };
        let hint = match e {
            IntegrateError::TooManySteps { .. } => {
                "\nhint: raise --max-steps, or loosen --rtol and --atol"
            }
            IntegrateError::NonFiniteResidual { .. } | IntegrateError::NonFiniteJacobian { .. } => {
                "\nhint: an expression of the model is undefined there (a division by zero, the \
                 square root of a negative number...), or the motion has become unbounded"
            }
            IntegrateError::EventsStalled { .. } => {
                "\nhint: the root changes sign again as soon as the integration restarts: its \
                 law may switch back and forth there (a contact that chatters); the events file \
                 lists the events"
            }
            _ => "",
        };
        let plot_failed = match plotted {
            Err(p) => format!("\nalso: {p}"),
            Ok(()) => String::new(),
        };
        let non_finite = match &non_finite {
            Some(report) => format!("\nalso: {report}"),
            None => String::new(),
        };
        return Err(Error::Run(format!(
            "{name}: the simulation stopped at t = {}: {e}\n{kept}{hint}{plot_failed}{non_finite}{}",
            short(integrator.t()),
            also(&events_written)
        )));
    }
    events_written?;
    // A run whose outputs are not all numbers has not given what was asked of it.
    if let Some(report) = non_finite {
        return Err(Error::Run(format!(
            "{name}: the run finished, but {report}; {} keeps every row\nhint: an output's \
             expression is undefined there (a division by zero, the square root of a negative \
             number...)",
            out.display()
        )));
    }
    plotted
}

/// The CSV file `out`, emptied and locked for this run: its rows appear as they are computed
/// (and stay, however the run ends), and a second run aimed at the same file is refused
/// rather than interleaving its rows with this one's.
fn open_locked(out: &Path) -> Result<std::fs::File, Error> {
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(out)
        .map_err(|e| Error::write(out, e))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(Error::Run(format!(
                "{} is being written by another run; give this one another --out",
                out.display()
            )));
        }
        // A file system without locks: the file is written unlocked.
        Err(std::fs::TryLockError::Error(_)) => {}
    }
    file.set_len(0).map_err(|e| Error::write(out, e))?;
    Ok(file)
}

/// The events file of the CSV file `csv`: `run.csv` → `run.events.csv`.
pub fn events_path(csv: &Path) -> PathBuf {
    csv.with_extension("events.csv")
}

/// The name of root `i`, or `root <i>` if the model names fewer.
fn root_name(root_names: &[String], i: usize) -> String {
    root_names
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("root {i}"))
}

/// The events per root, in the roots' order, those without any left out: `contact 2 (1
/// rising, 1 falling)`, comma-separated; `none` if there are none.
fn event_counts(root_names: &[String], events: &[Event]) -> String {
    let roots = events.iter().map(|e| e.root + 1).max().unwrap_or(0);
    let counts: Vec<String> = (0..roots.max(root_names.len()))
        .filter_map(|i| {
            let rising = events.iter().filter(|e| e.root == i && e.rising).count();
            let falling = events.iter().filter(|e| e.root == i && !e.rising).count();
            (rising + falling > 0).then(|| {
                format!(
                    "{} {} ({rising} rising, {falling} falling)",
                    root_name(root_names, i),
                    rising + falling
                )
            })
        })
        .collect();
    match counts.is_empty() {
        true => "none".into(),
        false => counts.join(", "),
    }
}

/// `\nalso: <error>` for an error beside the one reported.
fn also(result: &Result<(), Error>) -> String {
    match result {
        Err(e) => format!("\nalso: {e}"),
        Ok(()) => String::new(),
    }
}

/// `--plot`: every output column of the CSV file `csv` over time, one panel each.
fn draw_outputs(csv: &Path, svg: &Path, name: &str) -> Result<(), Error> {
    let table = plot::Table::read(csv)?;
    let outputs: Vec<String> = table.names.iter().skip(1).cloned().collect();
    if outputs.is_empty() {
        return Err(Error::Data(format!(
            "{name} has no outputs to plot (add `output` items)"
        )));
    }
    plot::draw(&table, "t", &outputs, plot::Layout::Panels, svg, name).map_err(Error::Data)?;
    crate::say!("plot: {}", svg.display());
    Ok(())
}

/// The number of output rows for `--t-end` and `--dt-out` (checked as [`output_times`]
/// checks them), without making the times.
fn output_rows(t_end: f64, dt_out: Option<f64>) -> Result<usize, String> {
    let (intervals, _) = output_grid(t_end, dt_out)?;
    Ok(intervals + 1)
}

/// Refuses a CSV file estimated above [`LARGE_OUTPUT`] (`rows` × `columns` ×
/// [`BYTES_PER_VALUE`]), naming the estimate and the flag that allows it.
fn check_output_size(rows: usize, columns: usize, out: &Path) -> Result<(), String> {
    let bytes = rows as f64 * columns as f64 * BYTES_PER_VALUE;
    if bytes <= LARGE_OUTPUT {
        return Ok(());
    }
    Err(format!(
        "the run would write about {:.1} GB into {} ({rows} rows of {columns} columns, about \
         {BYTES_PER_VALUE} bytes a value), more than {:.0} GB: give --large-output to write it \
         anyway, or a larger --dt-out",
        bytes / 1e9,
        out.display(),
        LARGE_OUTPUT / 1e9
    ))
}

/// The checked `--t-end` and `--dt-out`: the number of whole intervals before `t_end` and
/// the interval.
fn output_grid(t_end: f64, dt_out: Option<f64>) -> Result<(usize, f64), String> {
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(format!(
            "--t-end must be a positive number of seconds, got {t_end}"
        ));
    }
    let dt = dt_out.unwrap_or(t_end / 1000.0);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!(
            "--dt-out must be a positive number of seconds, got {dt}"
        ));
    }
    let intervals = t_end / dt;
    if intervals > MAX_ROWS {
        return Err(format!(
            "--dt-out {dt} over --t-end {t_end} asks for {intervals:.3e} rows, more than \
             {MAX_ROWS:e} (each output time is held in memory): use a larger --dt-out"
        ));
    }
    // Rows at k·dt (computed as a product, so no drift), the last one at t_end exactly; a
    // k·dt within round-off of t_end is t_end.
    Ok(((intervals * (1.0 - 1e-12)).ceil() as usize, dt))
}

/// The output times `0, D, 2D, ...` and `t_end`.
pub fn output_times(t_end: f64, dt_out: Option<f64>) -> Result<Vec<f64>, String> {
    let (n, dt) = output_grid(t_end, dt_out)?;
    let mut times: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    times.push(t_end);
    Ok(times)
}

/// Positions of the progress bar (per mille of the run).
const BAR_LENGTH: u64 = 1000;

/// A progress bar on stderr when it is a terminal, `None` otherwise (logs and pipes stay
/// clean).
fn progress_bar() -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(BAR_LENGTH);
    if let Ok(style) = ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {percent:>3}%  {msg}  eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}

/// A sink that passes rows on and remembers how many there were, the last time, and the
/// first output that was not finite.
struct Tracked<S> {
    inner: S,
    rows: usize,
    last_t: Option<f64>,
    output_names: Vec<String>,
    /// The first non-finite output: its time, name and value.
    non_finite: Option<(f64, String, f64)>,
    /// Rows with a non-finite output.
    non_finite_rows: usize,
}

impl<S> Tracked<S> {
    fn new(inner: S) -> Self {
        Tracked {
            inner,
            rows: 0,
            last_t: None,
            output_names: Vec::new(),
            non_finite: None,
            non_finite_rows: 0,
        }
    }

    /// Why the outputs are not to be trusted, if one of them was NaN or infinite.
    fn non_finite_report(&self) -> Option<String> {
        let (t, name, value) = self.non_finite.as_ref()?;
        Some(format!(
            "output `{name}` is {value} at t = {} ({} of {} with a NaN or infinite output, \
             written as such)",
            short(*t),
            self.non_finite_rows,
            rows(self.rows),
        ))
    }
}

impl<S: Sink> Sink for Tracked<S> {
    fn begin(&mut self, header: Header<'_>) -> std::io::Result<()> {
        self.output_names = header.output_names.to_vec();
        self.inner.begin(header)
    }

    fn row(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> std::io::Result<()> {
        self.inner.row(t, y, yp, outputs)?;
        self.rows += 1;
        self.last_t = Some(t);
        if let Some(k) = outputs.iter().position(|v| !v.is_finite()) {
            self.non_finite_rows += 1;
            if self.non_finite.is_none() {
                let name = self.output_names.get(k).cloned().unwrap_or_default();
                self.non_finite = Some((t, name, outputs[k]));
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        self.inner.finish()
    }

    /// Ctrl-C stops the run between steps ([`crate::interrupt`]).
    fn stop_requested(&mut self) -> bool {
        crate::interrupt::requested()
    }
}

/// What `mbd simulate` prints at the end of a run, failed or not.
struct Summary<'a> {
    name: &'a str,
    stats: Statistics,
    unknowns: usize,
    solver: &'static str,
    wall: Duration,
    t_reached: f64,
    finished: bool,
    rows: usize,
    last_row: Option<f64>,
    out: &'a Path,
    /// For a model with root functions: its events file and what it holds.
    events: Option<EventLog<'a>>,
}

/// The events file of a run and its events per root ([`event_counts`]).
struct EventLog<'a> {
    path: &'a Path,
    counts: String,
    total: usize,
}

impl Summary<'_> {
    fn print(&self) {
        let s = &self.stats;
        let wall = self.wall.as_secs_f64();
        let verb = if self.finished {
            "simulated to"
        } else {
            "stopped at"
        };
        crate::say!(
            "{}: {verb} t = {} s ({} unknowns, {} LU)",
            self.name,
            short(self.t_reached),
            self.unknowns,
            self.solver
        );
        let events = match &self.events {
            Some(_) => format!(", events {} ({} restarts)", s.events, s.restarts),
            None => String::new(),
        };
        crate::say!(
            "  steps {} ({} rejected), residual evaluations {}, Jacobian evaluations {}, \
             factorisations {}{events}",
            s.steps,
            s.rejected_steps,
            s.residual_evaluations,
            s.jacobian_evaluations,
            s.factorizations
        );
        let factor = if wall > 0.0 {
            short(self.t_reached / wall)
        } else {
            "∞".into()
        };
        let peak = crate::memory::peak_note()
            .map(|p| format!(", {p}"))
            .unwrap_or_default();
        crate::say!(
            "  wall time {wall:.3} s, real-time factor {factor} (simulated / wall time){peak}"
        );
        match self.last_row {
            Some(t) => crate::say!(
                "  output: {} ({}, t = 0 … {})",
                self.out.display(),
                rows(self.rows),
                short(t)
            ),
            None => crate::say!("  output: {} (no rows)", self.out.display()),
        }
        if let Some(log) = &self.events {
            crate::say!(
                "  events: {} ({}: {})",
                log.path.display(),
                plural(log.total, "event"),
                log.counts
            );
        }
    }
}

/// `n rows`, singular for one.
fn rows(n: usize) -> String {
    plural(n, "row")
}

/// `n <noun>s`, singular for one.
fn plural(n: usize, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

/// A number to 6 significant digits, trailing zeros dropped (`0.4956`, `1.5e-7`).
pub(crate) fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if (1e-4..1e6).contains(&x.abs()) {
        let decimals = (5 - x.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_times_end_at_t_end_without_a_sliver_row() {
        assert_eq!(
            output_times(1.0, Some(0.25)),
            Ok(vec![0.0, 0.25, 0.5, 0.75, 1.0])
        );
        // 0.3 / 0.1 = 2.9999999999999996: still three intervals.
        assert_eq!(output_times(0.3, Some(0.1)).map(|t| t.len()), Ok(4));
        assert_eq!(output_times(1.0, Some(0.4)), Ok(vec![0.0, 0.4, 0.8, 1.0]));
        assert_eq!(output_times(2.0, None).map(|t| t.len()), Ok(1001));
        assert!(output_times(0.0, None).is_err());
        assert!(output_times(1.0, Some(f64::NAN)).is_err());
        assert!(output_times(1.0, Some(1e-300)).is_err());
    }

    #[test]
    fn an_output_above_a_gigabyte_is_refused_by_its_estimate() {
        let out = Path::new("run.csv");
        // 24 bytes a value: 1e7 rows of 4 columns are 0.96 GB, of 5 columns 1.2 GB.
        assert_eq!(check_output_size(10_000_000, 4, out), Ok(()));
        let err = check_output_size(10_000_000, 5, out).unwrap_err();
        assert!(
            err.starts_with("the run would write about 1.2 GB into run.csv"),
            "{err}"
        );
        assert!(err.contains("give --large-output"), "{err}");
        assert_eq!(output_rows(1.0, Some(0.25)), Ok(5));
        assert_eq!(output_rows(2.0, None), Ok(1001));
    }

    /// The events file beside the CSV; the summary's counts per root.
    #[test]
    fn events_are_logged_beside_the_csv_and_counted_per_root() {
        assert_eq!(
            events_path(Path::new("out/run.csv")),
            Path::new("out/run.events.csv")
        );
        let names = ["contact".to_string(), "stop, upper".to_string()];
        let event = |t, root, rising| Event { t, root, rising };
        let events = [
            event(0.45152364101071446, 0, false),
            event(0.4546696630790954, 0, true),
            event(1.5, 1, true),
            event(2.0, 2, false),
        ];
        assert_eq!(
            event_counts(&names, &events),
            "contact 2 (1 rising, 1 falling), stop, upper 1 (1 rising, 0 falling), root 2 1 \
             (0 rising, 1 falling)"
        );
        assert_eq!(event_counts(&names, &[]), "none");
        assert_eq!(plural(1, "event"), "1 event");
        assert_eq!(plural(0, "event"), "0 events");
    }

    #[test]
    fn short_numbers_keep_six_digits() {
        assert_eq!(short(0.49560023214129933), "0.4956");
        assert_eq!(short(3.0), "3");
        assert_eq!(short(123456.7), "123457");
        assert_eq!(short(2.625981), "2.62598");
        assert_eq!(short(6.446922130165178e-5), "6.44692e-5");
    }
}
