//! What `mbd sweep` costs over running its cases by hand: 200 cases of the compiled SDOF
//! bearing (`sdof_amb`, 0.1 s simulated each, its mass and gain varied), one after another in
//! one thread (each a model built, its params set, integrated with the sweep's plan into a
//! sink that drops the rows), against the sweep of the same plan on 2 threads (its work
//! queue, metrics and a record file per case), side by side in one process. Prints both wall
//! times, their ratio (target ≤ 0.55 on 2 cores), and the sweep's overhead per case:
//! (sweep wall × threads − Σ the cases' own times alone) / cases, as a fraction of a case's
//! own time (target < 5 %).
//!
//! `cargo bench -p mbd-cli --bench sweep`; `-- --rounds N` for more rounds (the best of each
//! is kept), `-- --t-end T` for longer or shorter cases.

use std::time::Instant;

use mbd_cli::simulate::{Prepared, prepare, start};
use mbd_cli::sweep::{Loaded, runner, table};
use mbd_runtime::NullSink;

/// The bench's plan: 20 masses × 10 gains.
const PLAN: &str = "model = \"sdof_amb\"
t_end = 0.1
dt_out = 1e-4
[[vary]]
param = \"m\"
grid = { from = 30, to = 70, n = 20 }
[[vary]]
param = \"Kp\"
grid = { from = 0.2, to = 0.3, n = 10 }
[[metric]]
name = \"x_peak\"
output = \"x\"
stat = \"absmax\"
[[metric]]
name = \"current_rms\"
output = \"ic\"
stat = \"rms\"
";

const THREADS: usize = 2;

/// The cases one after another, each alone: the total wall time and each case's own.
fn serial(loaded: &Loaded) -> (f64, Vec<f64>) {
    let started = Instant::now();
    let mut own = Vec::new();
    for case in &loaded.cases.cases {
        let t = Instant::now();
        let mut model = loaded.recipe.build().unwrap_or_else(|e| panic!("{e}"));
        let values: Vec<(&str, f64)> = case.params.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        model.set_params(&values).unwrap_or_else(|e| panic!("{e}"));
        let Prepared {
            model,
            options,
            plan,
        } = prepare(model, &loaded.name, loaded.plan.t_end, &loaded.settings)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut integrator =
            start(model, options, &plan, &loaded.name).unwrap_or_else(|e| panic!("{e}"));
        integrator
            .run(&loaded.metrics.times, &mut NullSink, None)
            .unwrap_or_else(|e| panic!("{e}"));
        own.push(t.elapsed().as_secs_f64());
    }
    (started.elapsed().as_secs_f64(), own)
}

/// The sweep on `threads` into a fresh directory: its wall time and the cases' times inside
/// it.
fn sweep(loaded: &Loaded, dir: &std::path::Path, threads: usize) -> (f64, Vec<f64>) {
    let _ = std::fs::remove_dir_all(dir);
    let layout = loaded.layout(Some(dir));
    let started = Instant::now();
    layout
        .prepare(&loaded.setup, &loaded.cases_csv)
        .unwrap_or_else(|e| panic!("{e}"));
    let run_id = table::run_id();
    let job = runner::Job {
        name: &loaded.name,
        recipe: &loaded.recipe,
        cases: &loaded.cases,
        metrics: &loaded.metrics,
        t_end: loaded.plan.t_end,
        settings: &loaded.settings,
        run_id: &run_id,
        layout: &layout,
    };
    let ids: Vec<usize> = (0..loaded.cases.cases.len()).collect();
    let prepared = started.elapsed().as_secs_f64();
    let ran = runner::run(&job, &ids, threads).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ran.ok, ids.len(), "every case ends ok");
    let cases_run = started.elapsed().as_secs_f64();
    mbd_cli::sweep::merge(loaded, &layout).unwrap_or_else(|e| panic!("{e}"));
    let wall = started.elapsed().as_secs_f64();
    if std::env::var_os("MBD_BENCH_PHASES").is_some() {
        println!(
            "  {threads} thread(s): set-up {:.1} ms, cases {:.1} ms, merge {:.1} ms",
            prepared * 1e3,
            (cases_run - prepared) * 1e3,
            (wall - cases_run) * 1e3
        );
    }
    (wall, ran.case_walls)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds: usize = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .and_then(|r| r.parse().ok())
        .unwrap_or(3);
    let t_end: f64 = args
        .iter()
        .position(|a| a == "--t-end")
        .and_then(|i| args.get(i + 1))
        .and_then(|r| r.parse().ok())
        .unwrap_or(0.1);
    let dir = std::env::temp_dir().join(format!("mbd-sweep-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    let plan = dir.join("plan.toml");
    let text = PLAN.replace("t_end = 0.1", &format!("t_end = {t_end:?}"));
    std::fs::write(&plan, text).expect("the plan is written");
    let loaded = Loaded::read(&plan).unwrap_or_else(|e| panic!("{e}"));
    let cases = loaded.cases.cases.len();
    // Interleaved rounds, the best of each kept: the machine is shared.
    type Best = Option<(f64, Vec<f64>)>;
    let (mut best_serial, mut best_sweep, mut best_one): (Best, Best, Best) = (None, None, None);
    let keep = |best: &mut Best, run: (f64, Vec<f64>)| {
        if best.as_ref().is_none_or(|b| run.0 < b.0) {
            *best = Some(run);
        }
    };
    for _ in 0..rounds {
        keep(&mut best_serial, serial(&loaded));
        keep(&mut best_sweep, sweep(&loaded, &dir.join("out"), THREADS));
        keep(&mut best_one, sweep(&loaded, &dir.join("out"), 1));
    }
    let (serial_wall, own) = best_serial.expect("a round");
    let (sweep_wall, inside) = best_sweep.expect("a round");
    let (one_wall, _) = best_one.expect("a round");
    let own_total: f64 = own.iter().sum();
    let per_case = own_total / cases as f64;
    let overhead = (sweep_wall * THREADS as f64 - own_total) / cases as f64;
    let overhead_one = (one_wall - own_total) / cases as f64;
    println!("{cases} cases of sdof_amb, {t_end} s simulated each, best of {rounds} rounds");
    println!("{:<46} {:>9}", "", "wall s");
    println!("{:<46} {:>9.3}", "one after another, 1 thread", serial_wall);
    println!(
        "{:<46} {:>9.3}",
        format!("mbd sweep, {THREADS} threads"),
        sweep_wall
    );
    println!("{:<46} {:>9.3}", "mbd sweep, 1 thread", one_wall);
    println!(
        "{:<46} {:>9.3}  (target <= 0.55)",
        format!("ratio sweep ({THREADS} threads) / serial"),
        sweep_wall / serial_wall
    );
    println!(
        "{:<46} {:>9.3} ms",
        "a case's own time alone (mean)",
        per_case * 1e3
    );
    println!(
        "{:<46} {:>9.3} ms",
        format!("a case's time inside the sweep, {THREADS} threads"),
        inside.iter().sum::<f64>() / inside.len().max(1) as f64 * 1e3
    );
    println!(
        "{:<46} {:>9.3} ms = {:.1} % of a case  (target < 5 %)",
        format!("overhead per case, (wall x {THREADS} - own)/n"),
        overhead * 1e3,
        100.0 * overhead / per_case
    );
    println!(
        "{:<46} {:>9.3} ms = {:.1} % of a case",
        "overhead per case on 1 thread, (wall - own)/n",
        overhead_one * 1e3,
        100.0 * overhead_one / per_case
    );
    let _ = std::fs::remove_dir_all(&dir);
}
