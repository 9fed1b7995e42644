//! The cost of a rotor drop (`mbd drop`) against the same run without one: the compiled pump
//! on a fixed and on a pitching deck, its amplifiers' power lost at 1.5 s and 1 s simulated
//! after, against the same 2.5 s with the power kept (no contact: the event machinery's scan
//! alone). Per run: wall time, steps (rejected), Jacobians, factorisations, events and
//! restarts; the drop's ratios to the run without the fault, measured side by side.
//!
//! `cargo bench -p mbd-cli --bench drop`; `-- --rounds N` for more rounds (the best is kept).

use std::time::Instant;

use mbd_cli::studies::drop::{self, Settings};
use mbd_cli::studies::pump::CASES;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds: usize = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .and_then(|r| r.parse().ok())
        .unwrap_or(3);
    let out = std::env::temp_dir().join(format!("mbd-drop-bench-{}", std::process::id()));
    println!(
        "{:<10} {:<10} {:>8} {:>12} {:>10} {:>8} {:>8} {:>9}",
        "deck", "run", "wall s", "steps (rej)", "Jacobians", "LUs", "events", "restarts"
    );
    for deck in [CASES[0], CASES[1]] {
        let mut best = Vec::new();
        for (name, fault_at) in [("drop", 1.5), ("no fault", 1e6)] {
            let settings = Settings {
                fault_at: if fault_at > 1e5 { 1.5 } else { fault_at },
                decks: vec![deck],
                out: out.clone(),
                ..Settings::default()
            };
            let mut fastest: Option<(f64, drop::DropResult)> = None;
            for _ in 0..rounds {
                let started = Instant::now();
                let result = if fault_at > 1e5 {
                    // The same run with the power kept: the fault param past its end.
                    drop::run_deck_with(deck, &settings, fault_at)
                } else {
                    drop::run_deck(deck, &settings)
                }
                .unwrap_or_else(|e| panic!("{e}"));
                let wall = started.elapsed().as_secs_f64();
                if fastest.as_ref().is_none_or(|(w, _)| wall < *w) {
                    fastest = Some((wall, result));
                }
            }
            let (wall, r) = fastest.expect("a round");
            println!(
                "{:<10} {:<10} {:>8.3} {:>6} ({:>3}) {:>10} {:>8} {:>8} {:>9}",
                deck.name,
                name,
                wall,
                r.stats.steps,
                r.stats.rejected_steps,
                r.stats.jacobian_evaluations,
                r.stats.factorizations,
                r.stats.events,
                r.stats.restarts
            );
            best.push(wall);
        }
        println!(
            "{:<10} drop / no fault: {:.2}x",
            deck.name,
            best[0] / best[1]
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
