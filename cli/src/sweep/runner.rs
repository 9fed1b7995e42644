//! Running a sweep's cases: a shared work queue of the cases still to run, one thread per job,
//! each building its own models from the [`Recipe`] (a model is not `Send`), and each case's
//! [`Record`] written whole the moment it ends ([`run`]). One case ([`run_case`]): a model
//! built, the plan's params set, integrated as `mbd simulate` would
//! ([`crate::simulate::prepare`]) into a sink that computes its metrics as the rows come and
//! follows its contacts; a refusal or a failed run is recorded with its error and the others
//! go on.
//!
//! Ctrl-C (the CLI's flag, [`crate::interrupt`]) stops the running cases between two steps:
//! they leave no record (they run again on resumption), every finished one is kept.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use mbd_runtime::IntegrateError;

use crate::contacts::ContactLog;
use crate::error::Error;
use crate::models::Recipe;
use crate::simulate::{Prepared, RunSettings};

use super::cases::{Case, Cases};
use super::metrics::Metrics;
use super::table::{Layout, Record, Stats, Status};

/// What every case of a sweep shares.
pub struct Job<'a> {
    /// The model's name, for messages.
    pub name: &'a str,
    /// How to build the model.
    pub recipe: &'a Recipe,
    /// The cases.
    pub cases: &'a Cases,
    /// The metrics and the output times.
    pub metrics: &'a Metrics,
    /// `t_end`, s.
    pub t_end: f64,
    /// How each case is integrated.
    pub settings: &'a RunSettings,
    /// The run's id, written into its records.
    pub run_id: &'a str,
    /// Where the records go.
    pub layout: &'a Layout,
}

/// What a [`run`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ran {
    /// The cases it ran that ended ok.
    pub ok: usize,
    /// The cases it ran that failed.
    pub failed: usize,
    /// The cases it skipped: an `ok` record was there.
    pub skipped: usize,
    /// The cases it did not finish (Ctrl-C).
    pub unfinished: usize,
    /// Whether Ctrl-C stopped it.
    pub interrupted: bool,
    /// The threads it ran the cases on (no more than there were cases to run).
    pub threads: usize,
    /// Each case's own time, from its model's build to its record, s (what the bench sums).
    pub case_walls: Vec<f64>,
}

/// A message from a worker.
enum Done {
    /// A case ended and its record is written.
    Case { status: Status, wall: f64 },
    /// A record could not be written: the sweep stops.
    Failed(Error),
}

/// Runs the cases `ids` of the job (skipping those with an `ok` record) on `jobs` threads,
/// a progress bar on a terminal. An error only for what stops the whole sweep (a record that
/// cannot be written); a case that fails is counted and recorded.
pub fn run(job: &Job<'_>, ids: &[usize], jobs: usize) -> Result<Ran, Error> {
    let mut ran = Ran::default();
    let mut pending: Vec<&Case> = Vec::new();
    for &id in ids {
        let Some(case) = job.cases.cases.get(id) else {
            continue;
        };
        match job.layout.read_record(id) {
            Some(r) if r.status == Status::Ok => ran.skipped += 1,
            _ => pending.push(case),
        }
    }
    let next = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let stop = || crate::interrupt::requested() || abort.load(Ordering::SeqCst);
    let bar = progress_bar(pending.len());
    let (sender, receiver) = mpsc::channel::<Done>();
    let mut fatal = None;
    let threads = jobs.clamp(1, pending.len().max(1));
    ran.threads = threads;
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let sender = sender.clone();
            let (next, pending, stop, abort) = (&next, &pending, &stop, &abort);
            scope.spawn(move || {
                loop {
                    if stop() {
                        return;
                    }
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(case) = pending.get(k) else { return };
                    let started = Instant::now();
                    let Some(mut record) = run_case(job, case, stop) else {
                        return;
                    };
                    record.wall = started.elapsed().as_secs_f64();
                    let message = match job.layout.write_record(&record) {
                        Ok(()) => Done::Case {
                            status: record.status,
                            wall: record.wall,
                        },
                        Err(e) => {
                            abort.store(true, Ordering::SeqCst);
                            Done::Failed(e)
                        }
                    };
                    if sender.send(message).is_err() {
                        return;
                    }
                }
            });
        }
        drop(sender);
        for message in receiver {
            match message {
                Done::Case { status, wall } => {
                    match status {
                        Status::Ok => ran.ok += 1,
                        Status::Failed => ran.failed += 1,
                    }
                    ran.case_walls.push(wall);
                    if let Some(bar) = &bar {
                        bar.inc(1);
                        bar.set_message(format!("{} ok, {} failed", ran.ok, ran.failed));
                    }
                }
                Done::Failed(e) => {
                    fatal.get_or_insert(e);
                }
            }
        }
    });
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if let Some(e) = fatal {
        return Err(e);
    }
    ran.unfinished = pending.len() - ran.ok - ran.failed;
    ran.interrupted = crate::interrupt::requested();
    Ok(ran)
}

/// A progress bar on stderr when it is a terminal: cases done of those to run, ok and failed,
/// and the time left.
fn progress_bar(cases: usize) -> Option<ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() || cases == 0 {
        return None;
    }
    let bar = ProgressBar::new(cases as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {pos}/{len} cases  {msg}  eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(Duration::from_millis(500));
    Some(bar)
}

/// Runs one case: its record, or `None` if `stop` ended it before its end (Ctrl-C).
pub fn run_case(job: &Job<'_>, case: &Case, stop: &(dyn Fn() -> bool + Sync)) -> Option<Record> {
    let mut record = Record {
        case: case.id,
        status: Status::Failed,
        error: None,
        run: job.run_id.to_string(),
        wall: 0.0,
        labels: job
            .cases
            .label_columns
            .iter()
            .cloned()
            .zip(case.labels.iter().cloned())
            .collect(),
        params: case.params.iter().cloned().collect(),
        metrics: Default::default(),
        stats: Stats::default(),
    };
    let fail = |mut record: Record, e: String| {
        record.error = Some(e);
        Some(record)
    };
    let mut model = match job.recipe.build() {
        Ok(m) => m,
        Err(e) => return fail(record, e.to_string()),
    };
    let values: Vec<(&str, f64)> = case.params.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    if let Err(e) = model.set_params(&values) {
        let shown = match &e {
            mbd_runtime::ParamError::Unknown { name, .. }
            | mbd_runtime::ParamError::NonFinite { name, .. }
            | mbd_runtime::ParamError::Invalid { name, .. } => {
                let value = Cases::value(case, name).unwrap_or(f64::NAN);
                format!("{name} = {value:?}: {e}")
            }
        };
        return fail(record, format!("refused: {shown}"));
    }
    let Prepared {
        model,
        options,
        plan,
    } = match crate::simulate::prepare(model, job.name, job.t_end, job.settings) {
        Ok(p) => p,
        Err(e) => return fail(record, e.to_string()),
    };
    let mut integrator = match crate::simulate::start(model, options, &plan, job.name) {
        Ok(i) => i,
        Err(e) => return fail(record, e.to_string()),
    };
    let description = integrator.model().description().cloned();
    let mut sink = ContactLog::new(
        job.metrics.accumulator().stopping(stop),
        description.as_ref(),
    );
    let result = integrator.run(&job.metrics.times, &mut sink, None);
    let s = integrator.stats();
    record.stats = Stats {
        steps: s.steps,
        rejected_steps: s.rejected_steps,
        residual_evaluations: s.residual_evaluations,
        jacobian_evaluations: s.jacobian_evaluations,
        factorizations: s.factorizations,
        events: s.events,
        restarts: s.restarts,
        t_reached: integrator.t().min(job.t_end),
    };
    match result {
        Err(IntegrateError::Stopped { .. }) => None,
        Err(e) => fail(
            record,
            format!(
                "the run stopped at t = {}: {e}",
                crate::simulate::short(integrator.t())
            ),
        ),
        Ok(()) => match sink.inner.values(sink.contacts()) {
            Ok(values) => {
                record.status = Status::Ok;
                record.metrics = job.metrics.names().into_iter().zip(values).collect();
                Some(record)
            }
            Err(e) => fail(record, e),
        },
    }
}
