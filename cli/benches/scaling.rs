//! How the cost of a model grows with its size: a shaft of N Timoshenko elements on magnetic
//! bearings (`tests/common/shaft.rs`), N = 50 … 2000, run the way `mbd simulate FILE.mbd
//! --t-end 1e-3` runs a file (the interpreter; the integration `Plan::choose` picks from the
//! model's description: Radau IIA in co-rotating unknowns, the refactoring LU). Each size runs
//! in a fresh process (this binary again, with `--size N`), so that its peak memory (Linux's
//! `VmHWM`) is its own. Per size, in seconds: parse and check; lowering (lower, differentiate,
//! cse, the layout); set-up, in three parts: the interpreter's tapes and `Assembled::new`, the
//! plan (`Traits::of`: initial values and the linearisation for the slowest mode), and the
//! start (the co-rotating wrapper, `Integrator::new` with its consistent initial values, the
//! LU's analysis); then 1 ms of simulated time (output every 1 µs, as `mbd simulate`'s
//! default), its steps and the time per step. Then the exponent p of each cost ~ N^p, the
//! least-squares slope of log cost over log N.
//!
//! `cargo bench -p mbd-cli --bench scaling` (a few minutes); `-- --sizes 50,100,200` for
//! other sizes, `-- --limit S` to stop a size after S seconds (default 900).

#[path = "../tests/common/shaft.rs"]
mod shaft;

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mbd_cli::integration::{Choices, Frame, Plan, Traits, co_rotating};
use mbd_compiler::{Source, cse, differentiate, interp, lower};
use mbd_runtime::{Assembled, Integrator, Model, NullSink, Options, Tolerance};

const SIZES: [usize; 6] = [50, 100, 200, 500, 1000, 2000];
/// Simulated time, s.
const T_END: f64 = 1e-3;

/// One size's measurements.
#[derive(Clone, Debug)]
struct Row {
    elements: usize,
    unknowns: usize,
    check: f64,
    lower: f64,
    tapes: f64,
    plan: f64,
    start: f64,
    run: f64,
    steps: usize,
    peak_mb: f64,
}

impl Row {
    fn setup(&self) -> f64 {
        self.tapes + self.plan + self.start
    }

    fn per_step(&self) -> f64 {
        self.run / self.steps.max(1) as f64
    }

    /// The line a child prints, read back by [`Row::parse`].
    fn line(&self) -> String {
        format!(
            "row {} {} {} {} {} {} {} {} {} {}",
            self.elements,
            self.unknowns,
            self.check,
            self.lower,
            self.tapes,
            self.plan,
            self.start,
            self.run,
            self.steps,
            self.peak_mb
        )
    }

    fn parse(line: &str) -> Option<Row> {
        let mut f = line.strip_prefix("row ")?.split_whitespace();
        let mut next = || f.next();
        Some(Row {
            elements: next()?.parse().ok()?,
            unknowns: next()?.parse().ok()?,
            check: next()?.parse().ok()?,
            lower: next()?.parse().ok()?,
            tapes: next()?.parse().ok()?,
            plan: next()?.parse().ok()?,
            start: next()?.parse().ok()?,
            run: next()?.parse().ok()?,
            steps: next()?.parse().ok()?,
            peak_mb: next()?.parse().ok()?,
        })
    }
}

/// Seconds since `t`, and a new start.
fn lap(t: &mut Instant) -> f64 {
    let s = t.elapsed().as_secs_f64();
    *t = Instant::now();
    s
}

/// Measures one size in this process.
fn measure(elements: usize) -> Row {
    let source = Source::new(
        format!("shaft_{elements}.mbd"),
        shaft::shaft_model(elements),
    );
    let mut t = Instant::now();
    let checked = mbd_compiler::check_source(&source)
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let check = lap(&mut t);
    let lowered = lower::lower(&checked).unwrap_or_else(|e| panic!("{e}"));
    let dae = differentiate::differentiate(lowered);
    let schedule = cse::cse(&dae);
    let layout = lower::layout(&dae).unwrap_or_else(|e| panic!("{e}"));
    let lower = lap(&mut t);
    let tapes = interp::Tapes::new(&dae, &schedule);
    drop((dae, schedule));
    let model: Box<dyn Model> =
        Box::new(Assembled::new(layout, tapes).unwrap_or_else(|e| panic!("{e}")));
    let tapes = lap(&mut t);
    let traits = Traits::of(&*model, T_END).unwrap_or_else(|e| panic!("{e}"));
    let choices = Choices {
        atol: 1e-8,
        ..Choices::default()
    };
    let plan = Plan::choose(&traits, &choices).unwrap_or_else(|e| panic!("{e}"));
    let plan_time = lap(&mut t);
    eprintln!("N = {elements}: {}", plan.describe());
    let unknowns = model.n_unknowns();
    let model = if plan.frame == Frame::CoRotating {
        co_rotating(model, plan.carrier.as_deref()).unwrap_or_else(|e| panic!("{e}"))
    } else {
        model
    };
    let options = Options {
        method: plan.method,
        atol: match plan.rate_atol {
            Some(rate_atol) => Tolerance::with_rates(&*model, 1e-8, rate_atol),
            None => Tolerance::Scalar(1e-8),
        },
        ..Options::with_tolerances(1e-6, 1e-8)
    };
    let mut integrator = Integrator::new(model, 0.0, options)
        .and_then(|i| match plan.lu {
            Some(lu) => i.with_sparse_lu(lu.into()),
            None => Ok(i),
        })
        .unwrap_or_else(|e| panic!("cannot start: {e}"));
    let start = lap(&mut t);
    let times: Vec<f64> = (0..=1000).map(|k| T_END * k as f64 / 1000.0).collect();
    integrator
        .run(&times, &mut NullSink, None)
        .unwrap_or_else(|e| panic!("the run stopped: {e}"));
    let run = lap(&mut t);
    Row {
        elements,
        unknowns,
        check,
        lower,
        tapes,
        plan: plan_time,
        start,
        run,
        steps: integrator.stats().steps,
        peak_mb: mbd_cli::memory::peak_resident_bytes().map_or(f64::NAN, |b| b as f64 / 1e6),
    }
}

/// Runs one size in a child process, stopped after `limit`; `None` if it failed or ran out
/// of time (said on stderr).
fn child(elements: usize, limit: Duration) -> Option<Row> {
    let exe = std::env::current_exe().expect("this binary");
    let mut child = Command::new(exe)
        .args(["--size", &elements.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("a child process");
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("the child's status") {
            let mut out = String::new();
            child.stdout.take()?.read_to_string(&mut out).ok()?;
            if !status.success() {
                eprintln!("N = {elements}: the child failed ({status})");
                return None;
            }
            return out.lines().find_map(Row::parse);
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            eprintln!(
                "N = {elements}: stopped after {} s (--limit)",
                limit.as_secs()
            );
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The least-squares slope of log y over log x.
fn exponent(points: &[(f64, f64)]) -> f64 {
    let logs: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let n = logs.len() as f64;
    let (mx, my) = logs
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
    let sxy: f64 = logs.iter().map(|&(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = logs.iter().map(|&(x, _)| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        let at = args.iter().position(|a| a == flag)?;
        args.get(at + 1).cloned()
    };
    if let Some(n) = value("--size") {
        let row = measure(n.parse().expect("--size N"));
        println!("{}", row.line());
        return;
    }
    let sizes: Vec<usize> = value("--sizes").map_or(SIZES.to_vec(), |s| {
        s.split(',')
            .map(|n| n.parse().expect("--sizes N,N,..."))
            .collect()
    });
    let limit =
        Duration::from_secs(value("--limit").map_or(900, |s| s.parse().expect("--limit S")));
    println!(
        "{:>5} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>9} {:>8}",
        "N",
        "unkn.",
        "check s",
        "lower s",
        "tapes s",
        "plan s",
        "start s",
        "set-up s",
        "1 ms s",
        "steps",
        "step ms",
        "peak MB"
    );
    let mut rows = Vec::new();
    for n in sizes {
        let Some(r) = child(n, limit) else { continue };
        println!(
            "{:>5} {:>6} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>6} {:>9.3} {:>8.1}",
            r.elements,
            r.unknowns,
            r.check,
            r.lower,
            r.tapes,
            r.plan,
            r.start,
            r.setup(),
            r.run,
            r.steps,
            1e3 * r.per_step(),
            r.peak_mb
        );
        rows.push(r);
    }
    if rows.len() < 2 {
        return;
    }
    let fit = |cost: fn(&Row) -> f64| {
        exponent(
            &rows
                .iter()
                .map(|r| (r.elements as f64, cost(r)))
                .collect::<Vec<_>>(),
        )
    };
    println!(
        "\nexponent p of cost ~ N^p (least squares of log cost on log N over N = {}):",
        rows.iter()
            .map(|r| r.elements.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "check {:.2}, lowering {:.2}, set-up {:.2} (tapes {:.2}, plan {:.2}, start {:.2}), per step {:.2}, 1 ms {:.2}, peak memory {:.2}",
        fit(|r| r.check),
        fit(|r| r.lower),
        fit(Row::setup),
        fit(|r| r.tapes),
        fit(|r| r.plan),
        fit(|r| r.start),
        fit(Row::per_step),
        fit(|r| r.run),
        fit(|r| r.peak_mb)
    );
}
