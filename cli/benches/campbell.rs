//! The cost of a Campbell diagram (`mbd campbell`): the maglev pump (100 speeds from 0 to
//! 6000 rpm, 12 lines) and the scaling bench's shaft (`tests/common/shaft.rs`, N = 10, 50,
//! 100, 200 elements, 50 speeds from 0 to 12000 rpm, 12 lines), each on a thread per core as
//! the command runs it. Per model: its unknowns and states; the sweep's wall time and per
//! speed (on all threads together); the crossings refined, the speeds they took and their
//! wall time; the whole call's wall and CPU time (the CPU time over the wall time says how
//! many cores the run had: the machine is shared).
//!
//! `cargo bench -p mbd-cli --bench campbell` (shafts of 10, 50 and 100 elements); `-- --sizes
//! 10,200` for other shaft sizes (0: none), `-- --no-pump` without the pump.

#[path = "../tests/common/shaft.rs"]
mod shaft;

use std::time::Instant;

use mbd_analysis::SpeedParam;
use mbd_analysis::campbell::{Settings, Speeds, campbell};
use mbd_cli::models::Recipe;
use mbd_runtime::Model;

/// The CPU time of this process so far (user and system, all threads), s: Linux's
/// `/proc/self/stat`, in clock ticks of 1/100 s; `None` elsewhere.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command's name (which is in parentheses and may hold spaces).
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let (user, system): (f64, f64) = (fields.get(11)?.parse().ok()?, fields.get(12)?.parse().ok()?);
    Some((user + system) / 100.0)
}

/// The Campbell diagram of `text` over `speeds`, timed, as a row of the table.
fn row(name: &str, text: &str, speeds: Speeds) -> String {
    let source = mbd_compiler::Source::new(format!("{name}.mbd"), text.to_string());
    let checked = mbd_compiler::check_source(&source).expect("the model checks");
    let recipe = Recipe::Checked {
        source: source.name.clone(),
        model: Box::new(checked),
    };
    let probe = recipe.build().expect("the model builds");
    let unknowns = probe.n_unknowns();
    let speed =
        SpeedParam::find(probe.description().expect("described"), None).expect("a speed param");
    let settings = Settings::new(speeds);
    // The unbalances are a load on the linear model, not part of its equilibrium.
    let factory = || {
        let mut model = recipe
            .build()
            .map_err(|e| mbd_analysis::Error::new(e.to_string()))?;
        model.switch_unbalances(false);
        Ok(model)
    };
    let (cpu, start) = (cpu_seconds(), Instant::now());
    let c = campbell(factory, &speed, &settings).expect("the sweep");
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu.zip(cpu_seconds()).map(|(a, b)| b - a);
    let sweep = c.timing.sweep.as_secs_f64();
    format!(
        "{name:<13} {unknowns:>6} {:>6} {:>6} {sweep:>8.2} {:>9.1} {:>9} {:>7} {:>8.2} {wall:>8.2} {:>8}",
        c.states,
        speeds.count(),
        1e3 * sweep / speeds.count() as f64,
        c.criticals.len() + c.thresholds.len(),
        c.refinements,
        c.timing.refinement.as_secs_f64(),
        cpu.map_or("-".into(), |c| format!("{c:.2}")),
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sizes: Vec<usize> = match args.iter().position(|a| a == "--sizes") {
        Some(i) => args
            .get(i + 1)
            .expect("--sizes N,...")
            .split(',')
            .map(|s| s.parse().expect("a number of elements"))
            .filter(|&n| n > 0)
            .collect(),
        None => vec![10, 50, 100],
    };
    let threads = Settings::new(Speeds::new(0.0, 1.0, 2).unwrap()).threads;
    println!("Campbell diagrams, 12 lines, on {threads} threads; times in s (per speed: ms)");
    println!(
        "{:<13} {:>6} {:>6} {:>6} {:>8} {:>9} {:>9} {:>7} {:>8} {:>8} {:>8}",
        "model",
        "unkn.",
        "states",
        "speeds",
        "sweep",
        "per speed",
        "crossings",
        "speeds",
        "refine",
        "wall",
        "CPU"
    );
    if !args.iter().any(|a| a == "--no-pump") {
        let pump = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../generated/models/maglev_pump.mbd"
        ))
        .expect("the pump's model");
        println!(
            "{}",
            row("maglev_pump", &pump, Speeds::new(0.0, 6000.0, 100).unwrap())
        );
    }
    for n in sizes {
        println!(
            "{}",
            row(
                &format!("shaft_{n}"),
                &shaft::shaft_model(n),
                Speeds::new(0.0, 12000.0, 50).unwrap()
            )
        );
    }
}
