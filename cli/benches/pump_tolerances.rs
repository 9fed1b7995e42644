//! Accuracy against speed on the pump study (`mbd pump`'s defaults: compiled, Radau IIA,
//! co-rotating unknowns): each deck case at several tolerances (the velocities' atol scaled with
//! each, `Settings::rate_atol`), against a reference run at rtol 1e-9, atol 1e-11. Prints a table:
//! wall time and real-time factor of each run (one at a time, so each has a core; the fastest of
//! three), its steps, Jacobians and factorisations, and the largest error of its gaps (the five
//! bearing axes, every output row) against the reference. A last row per case runs the defaults
//! with the whole iteration matrices factorised (`mbd pump --no-condense`), side by side with the
//! condensed default.
//!
//! `cargo bench -p mbd-cli --bench pump_tolerances` (about four minutes). `-- fixed` runs
//! only the cases whose names contain `fixed`.

use mbd_cli::studies::pump::{AXES, CASES, CaseResult, Settings, run_case};

/// (rtol, atol) of the runs compared; the first is the study's default.
const TOLERANCES: [(f64, f64); 5] = [
    (1e-6, 1e-8),
    (1e-6, 3e-8),
    (1e-6, 1e-7),
    (1e-5, 1e-8),
    (1e-5, 1e-7),
];

/// The reference: a thousand times tighter than the default. On the pitching deck it differs
/// by 1.1e-11 m at most from a run at atol 1e-12, so errors above 1e-10 m in the table are
/// the compared run's. (At atol 1e-12 the rolling deck's Newton iteration stalls at round-off
/// in the multipliers at t = 3.46 s.)
const REFERENCE: (f64, f64) = (1e-9, 1e-11);

/// Runs of each compared pair of tolerances; the table shows the fastest.
const ROUNDS: usize = 3;

/// One compared run: its tolerances, and whether the LUs are condensed
/// ([`Settings::condense`]).
#[derive(Clone, Copy)]
struct Variant {
    tolerances: (f64, f64),
    condense: bool,
}

/// The compared runs: each of [`TOLERANCES`] condensed, then the default whole.
fn variants() -> Vec<Variant> {
    let condensed = TOLERANCES.iter().map(|&tolerances| Variant {
        tolerances,
        condense: true,
    });
    let whole = Variant {
        tolerances: TOLERANCES[0],
        condense: false,
    };
    condensed.chain([whole]).collect()
}

/// Runs one case into a scratch directory, removed again once the CSV is read back.
fn run(case: usize, variant: Variant) -> CaseResult {
    let (rtol, atol) = variant.tolerances;
    let settings = Settings {
        rtol,
        atol,
        condense: variant.condense,
        out: std::env::temp_dir().join(format!(
            "mbd_pump_tolerances_{rtol:e}_{atol:e}_{}",
            variant.condense
        )),
        ..Settings::default()
    };
    let result = run_case(CASES[case], &settings).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&settings.out);
    if let Some(e) = &result.error {
        panic!("{} at rtol {rtol:e}, atol {atol:e}: {e}", CASES[case].name);
    }
    result
}

/// The largest |gap − reference gap| over the axes and rows, m.
fn error(run: &CaseResult, reference: &CaseResult) -> f64 {
    AXES.iter()
        .map(|axis| {
            let (a, b) = (
                run.table.column(axis).expect("a gap column"),
                reference.table.column(axis).expect("a gap column"),
            );
            assert_eq!(a.len(), b.len(), "the same output rows");
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

fn row(name: &str, variant: Variant, r: &CaseResult, error: &str) {
    let (rtol, atol) = variant.tolerances;
    println!(
        "{:<9} {:>6.0e} {:>6.0e} {:>8} {:>8.2} {:>8.1}x {:>7} {:>6} {:>6} {:>11}",
        name,
        rtol,
        atol,
        if variant.condense {
            "condensed"
        } else {
            "whole"
        },
        r.wall,
        r.real_time_factor(),
        r.stats.steps,
        r.stats.jacobian_evaluations,
        r.stats.factorizations,
        error
    );
}

fn main() {
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    println!(
        "{:<9} {:>6} {:>6} {:>8} {:>8} {:>9} {:>7} {:>6} {:>6} {:>11}",
        "case", "rtol", "atol", "LU", "wall s", "real-time", "steps", "Jac", "LUs", "gap error m"
    );
    let variants = variants();
    let reference = |tolerances| Variant {
        tolerances,
        condense: true,
    };
    for (case, c) in CASES.iter().enumerate() {
        if filter.as_deref().is_some_and(|f| !c.name.contains(f)) {
            continue;
        }
        let reference_run = run(case, reference(REFERENCE));
        // The fastest of ROUNDS runs of each, the variants taking turns, so that a change in
        // the shared machine's load hits them alike (the runs are the same to the last step).
        let mut best: Vec<CaseResult> = variants.iter().map(|&v| run(case, v)).collect();
        for _ in 1..ROUNDS {
            for (b, &v) in best.iter_mut().zip(&variants) {
                let r = run(case, v);
                if r.wall < b.wall {
                    *b = r;
                }
            }
        }
        for (r, &variant) in best.iter().zip(&variants) {
            row(
                c.name,
                variant,
                r,
                &format!("{:.1e}", error(r, &reference_run)),
            );
        }
        row(c.name, reference(REFERENCE), &reference_run, "reference");
    }
}
