//! What `mbd sweep` costs over running its cases by hand: 200 cases of the compiled SDOF
//! bearing (`sdof_amb`, 0.3 s simulated each, its mass and gain varied) or of the pump
//! (`maglev_pump`, 0.2 s simulated, its speed and heading varied), one after another in one
//! thread (each as the sweep runs one, `runner::run_case`: a model built, its params set,
//! integrated into the sink that computes its metrics; no queue, no records, no merge),
//! against the sweep of the same plan on 2 threads and on 1 (its work queue, a record file
//! per case, the merge into `results.csv`), side by side in one process. Prints the wall
//! times, the ratio of 2 threads to serial (target ≤ 0.55 on 2 cores), and the sweep's
//! overhead per case (start, write, collect) as a fraction of a case's own time (target
//! < 5 %): on 1 thread, (sweep wall − Σ the cases' own times) / cases; on 2,
//! (wall × 2 − Σ own) / cases, which also counts the two cores slowing each other.
//!
//! `cargo bench -p mbd-cli --bench sweep`; `-- --pump` for the pump's cases, `-- --rounds N`
//! for more rounds (the best of each is kept), `-- --t-end T` for longer or shorter cases.

use std::time::Instant;

use mbd_cli::sweep::{Loaded, runner, table};

/// The bench's plan: 20 masses × 10 gains.
const PLAN: &str = "model = \"sdof_amb\"
t_end = 0.3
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

/// The pump's plan: 20 speeds × 10 headings, on a pitching deck.
const PUMP: &str = "model = \"maglev_pump\"
t_end = 0.2
dt_out = 1e-3
[base]
pitch = 0.02
deck_freq = 1
deck_ramp = 0.2
[[vary]]
param = \"speed_rpm\"
grid = { from = 2000, to = 4000, n = 20 }
[[vary]]
param = \"heading\"
grid = { from = 0, to = 1.5707963267948966, n = 10 }
[[metric]]
name = \"front_y_peak\"
output = \"front_y\"
stat = \"absmax\"
[[metric]]
name = \"axial_peak\"
output = \"axial\"
stat = \"absmax\"
";

const THREADS: usize = 2;

/// The cases one after another, each alone and as the sweep runs one
/// ([`runner::run_case`]: a model built, its params set, integrated with the plan's settings
/// into the sink that computes its metrics), without the sweep's queue, records and merge:
/// the total wall time and each case's own.
fn serial(loaded: &Loaded, dir: &std::path::Path) -> (f64, Vec<f64>) {
    let layout = loaded.layout(Some(dir));
    let run_id = table::run_id();
    let job = job(loaded, &layout, &run_id);
    let started = Instant::now();
    let mut own = Vec::new();
    for case in &loaded.cases.cases {
        let t = Instant::now();
        let record = runner::run_case(&job, case, &|| false).expect("not stopped");
        assert!(
            record.error.is_none(),
            "every case ends ok: {:?}",
            record.error
        );
        own.push(t.elapsed().as_secs_f64());
    }
    (started.elapsed().as_secs_f64(), own)
}

/// What the sweep's cases share.
fn job<'a>(loaded: &'a Loaded, layout: &'a table::Layout, run_id: &'a str) -> runner::Job<'a> {
    runner::Job {
        name: &loaded.name,
        recipe: &loaded.recipe,
        cases: &loaded.cases,
        metrics: &loaded.metrics,
        t_end: loaded.plan.t_end,
        settings: &loaded.settings,
        run_id,
        layout,
    }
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
    let job = job(loaded, &layout, &run_id);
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
        .unwrap_or(f64::NAN);
    let pump = args.iter().any(|a| a == "--pump");
    let dir = std::env::temp_dir().join(format!("mbd-sweep-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    let plan = dir.join("plan.toml");
    let (text, default_t_end) = match pump {
        true => (PUMP, "t_end = 0.2"),
        false => (PLAN, "t_end = 0.3"),
    };
    let text = match t_end.is_nan() {
        true => text.to_string(),
        false => text.replace(default_t_end, &format!("t_end = {t_end:?}")),
    };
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
        keep(&mut best_serial, serial(&loaded, &dir.join("serial")));
        keep(&mut best_sweep, sweep(&loaded, &dir.join("out"), THREADS));
        keep(&mut best_one, sweep(&loaded, &dir.join("out"), 1));
    }
    let (serial_wall, own) = best_serial.expect("a round");
    let (sweep_wall, inside) = best_sweep.expect("a round");
    let (one_wall, one_inside) = best_one.expect("a round");
    let own_total: f64 = own.iter().sum();
    let per_case = own_total / cases as f64;
    let overhead = (sweep_wall * THREADS as f64 - own_total) / cases as f64;
    let overhead_one = (one_wall - own_total) / cases as f64;
    println!(
        "{cases} cases of {}, {} s simulated each, best of {rounds} rounds",
        loaded.name, loaded.plan.t_end
    );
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
    // The sweep's own work (its set-up, queue, records and merge), timed in the same run as
    // its cases: the 1-thread sweep's wall time outside them. Free of the drift of a shared
    // machine's speed between two runs, which the differences below are not.
    let outside = (one_wall - one_inside.iter().sum::<f64>()) / cases as f64;
    println!(
        "{:<46} {:>9.3} ms = {:.2} % of a case  (target < 5 %)",
        "sweep's own work per case, 1 thread",
        outside * 1e3,
        100.0 * outside / per_case
    );
    println!(
        "{:<46} {:>9.3} ms = {:.1} % of a case",
        format!("(wall x {THREADS} - own)/n, {THREADS} threads"),
        overhead * 1e3,
        100.0 * overhead / per_case
    );
    println!(
        "{:<46} {:>9.3} ms = {:.1} % of a case",
        "(wall - own)/n, 1 thread",
        overhead_one * 1e3,
        100.0 * overhead_one / per_case
    );
    let _ = std::fs::remove_dir_all(&dir);
}
