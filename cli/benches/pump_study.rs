//! The whole pump study as `mbd pump` runs it (its defaults: the three deck cases in parallel
//! threads, then the figures), with the compiled model and with the interpreted one, taking
//! turns for a few rounds (in the order AB, BA, AB, ...) so that a change in the shared
//! machine's load or a first run's warm-up hits both alike. Then each case alone, so that it
//! has a core to itself, compiled and interpreted in turn. Prints every run's wall time and
//! real-time factor (simulated / wall seconds) per case and for the whole study (whose wall
//! time includes the models' builds and the figures, `Report::wall`), and the
//! interpreted-to-compiled ratio of each pair. Both evaluate the same kernels, so each pair's
//! steps agree to the last one (checked).
//!
//! `cargo bench -p mbd-cli --bench pump_study` (about a minute). The peak memory is not
//! measured here, where every run shares one process: `mbd pump` prints its own.

use mbd_cli::studies::pump::{CASES, CaseResult, Settings, run, run_case};

/// Pairs of runs (compiled, interpreted) of each kind.
const ROUNDS: usize = 3;

fn settings(interpreted: bool) -> Settings {
    Settings {
        interpreted,
        out: std::env::temp_dir().join(format!(
            "mbd_pump_study_{}_{interpreted}",
            std::process::id()
        )),
        ..Settings::default()
    }
}

fn label(interpreted: bool) -> &'static str {
    if interpreted {
        "interpreted"
    } else {
        "compiled"
    }
}

/// `  0.45 s  23.3x` (15 characters, as the headers): a run's wall time and real-time factor.
fn timing(simulated: f64, wall: f64) -> String {
    format!("{wall:>6.2} s {:>5.1}x", simulated / wall)
}

/// Panics on a case that stopped: a timing of a failed run means nothing.
fn check(cases: &[CaseResult]) {
    for c in cases {
        if let Some(e) = &c.error {
            panic!("{} stopped: {e}", c.case.name);
        }
    }
}

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "the whole study ({} cases in parallel on {cores} cores)",
        CASES.len()
    );
    print!("{:<7} {:<12} {:>15}", "round", "model", "study");
    for c in CASES {
        print!(" {:>15}", c.name);
    }
    println!("  steps");
    for round in 1..=ROUNDS {
        // true: interpreted. AB, BA, AB, ...
        let order = if round % 2 == 1 {
            [false, true]
        } else {
            [true, false]
        };
        let [first, second] = order.map(|interpreted| {
            let settings = settings(interpreted);
            let report = run(&settings).unwrap_or_else(|e| panic!("{e}"));
            let _ = std::fs::remove_dir_all(&settings.out);
            check(&report.cases);
            print!(
                "{round:<7} {:<12} {}",
                label(interpreted),
                timing(report.simulated(), report.wall)
            );
            for c in &report.cases {
                print!(" {}", timing(c.t, c.wall));
            }
            let steps: Vec<usize> = report.cases.iter().map(|c| c.stats.steps).collect();
            println!("  {steps:?}");
            (report.wall, steps)
        });
        let [(compiled, compiled_steps), (interpreted, interpreted_steps)] = if order[0] {
            [second, first]
        } else {
            [first, second]
        };
        assert_eq!(
            compiled_steps, interpreted_steps,
            "round {round}: compiled and interpreted took different steps"
        );
        println!(
            "{round:<7} {:<12} {:>14.2}x",
            "ratio",
            interpreted / compiled
        );
    }

    println!("\neach case alone, compiled and interpreted in turn");
    println!(
        "{:<10} {:<7} {:>15} {:>15} {:>8}",
        "case", "round", "compiled", "interpreted", "ratio"
    );
    for case in CASES {
        for round in 1..=ROUNDS {
            let [compiled, interpreted] = [false, true].map(|interpreted| {
                let settings = settings(interpreted);
                let result = run_case(case, &settings).unwrap_or_else(|e| panic!("{e}"));
                let _ = std::fs::remove_dir_all(&settings.out);
                check(std::slice::from_ref(&result));
                result
            });
            assert_eq!(compiled.stats.steps, interpreted.stats.steps);
            println!(
                "{:<10} {round:<7} {} {} {:>7.2}x",
                case.name,
                timing(compiled.t, compiled.wall),
                timing(interpreted.t, interpreted.wall),
                interpreted.wall / compiled.wall
            );
        }
    }
}
