//! The pump study's claims on short runs of the compiled pump (issue 6): on a fixed deck the
//! closed loop at 3000 rpm is stable and settles to the unbalance response, periodic at the
//! spin frequency; the moving decks move the rotor more than the fixed one; no run fails; BDF
//! and Radau IIA give the same response, and so do the co-rotating and the inertial unknowns;
//! the default tolerances give the gaps within atol of a much tighter run.

use mbd_cli::integration::co_rotating;
use mbd_cli::studies::pump::{CASES, Case, Frame, SLOWEST_MODE, Settings, run_case};
use mbd_runtime::{Integrator, Model, Options, Solution};

fn settings(dir: &str) -> Settings {
    Settings {
        out: std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(dir),
        ..Settings::default()
    }
}

#[test]
fn the_fixed_deck_settles_to_the_periodic_unbalance_response() {
    let s = Settings {
        t_end: Some(1.2),
        settle: 1.2,
        ..settings("pump_fixed")
    };
    let r = run_case(CASES[0], &s).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.error.is_none(), "the run failed: {:?}", r.error);
    let table = mbd_cli::plot::Table::read(&r.csv).unwrap_or_else(|e| panic!("{e}"));
    let t = table.column("t").unwrap_or_else(|e| panic!("{e}"));
    // Rows every 1 ms; the spin period at 3000 rpm is 20 ms = 20 rows.
    let period = 20;
    for axis in ["front_y", "front_z", "back_y", "back_z"] {
        let g = table.column(axis).unwrap_or_else(|e| panic!("{e}"));
        // Deviation from periodicity, max |g(t) − g(t − T)|, early (the start transient: the
        // casing sags on its mounts, the loop takes the rotor's weight) and late.
        let drift = |from: f64, to: f64| {
            (period..g.len())
                .filter(|&k| t[k] >= from && t[k] < to)
                .map(|k| (g[k] - g[k - period]).abs())
                .fold(0.0_f64, f64::max)
        };
        let (early, late) = (drift(0.02, 0.3), drift(0.9, 1.2));
        let late_rows: Vec<f64> = (0..g.len())
            .filter(|&k| t[k] >= 0.9)
            .map(|k| g[k])
            .collect();
        let mean = late_rows.iter().sum::<f64>() / late_rows.len() as f64;
        let amplitude = late_rows
            .iter()
            .map(|x| (x - mean).abs())
            .fold(0.0_f64, f64::max);
        // Stable: the transient decays (its slowest part, the casing on its mounts at 8.3 Hz
        // with 5 % damping, by e^-(0.05·2π·8.3·0.9) = 0.1 between the windows, and faster
        // parts much more). Periodic: what is left repeats with the spin period to within a
        // tenth of the unbalance response's amplitude.
        assert!(
            late < 0.25 * early,
            "{axis}: no decay ({early:e} -> {late:e})"
        );
        assert!(
            late < 0.1 * amplitude.max(1e-9),
            "{axis}: not periodic at the spin frequency (drift {late:e}, amplitude {amplitude:e})"
        );
    }
}

/// The largest |gap| of any bearing axis (radial and axial) of a case's CSV for t in [from, to].
fn largest_gap(csv: &std::path::Path, from: f64, to: f64) -> f64 {
    let table = mbd_cli::plot::Table::read(csv).unwrap_or_else(|e| panic!("{e}"));
    let t = table.column("t").unwrap_or_else(|e| panic!("{e}")).to_vec();
    ["front_y", "front_z", "back_y", "back_z", "axial"]
        .iter()
        .flat_map(|axis| {
            let g = table
                .column(axis)
                .unwrap_or_else(|e| panic!("{e}"))
                .to_vec();
            t.clone()
                .into_iter()
                .zip(g)
                .filter(|(ti, _)| *ti >= from && *ti <= to)
        })
        .fold(0.0_f64, |a, (_, g)| a.max(g.abs()))
}

#[test]
fn a_pitching_and_a_rolling_deck_move_the_rotor_more_than_a_fixed_one() {
    // After 0.3 s at rest the deck's amplitude ramps up over its 3 s ramp. Rolling over the
    // whole ramp: the lateral gravity component and the deck's lateral acceleration push the
    // rotor sideways in its bearings. Pitching over the ramp's first 0.7 s: the axial gravity
    // component (the rotor axis tilts) loads the thrust bearing. Both exceed the fixed deck's
    // unbalance response over the same time.
    for (case, t_end) in [(CASES[2], 3.3), (CASES[1], 1.0)] {
        let s = Settings {
            settle: 0.3,
            t_end: Some(t_end),
            ..settings(&format!("pump_{}", case.name))
        };
        let fixed = run_case(CASES[0], &s).unwrap_or_else(|e| panic!("{e}"));
        let moving = run_case(case, &s).unwrap_or_else(|e| panic!("{e}"));
        for r in [&fixed, &moving] {
            assert!(r.error.is_none(), "{}: {:?}", r.case.name, r.error);
            // The integrator steps past the last output time and interpolates back.
            assert!(r.t >= t_end - 1e-9, "{}: stopped at {}", r.case.name, r.t);
        }
        let (f, m) = (
            largest_gap(&fixed.csv, 0.3, t_end),
            largest_gap(&moving.csv, 0.3, t_end),
        );
        assert!(
            m > f,
            "{}: {m:e} m does not exceed the fixed deck's {f:e} m",
            case.name
        );
    }
}

/// The gaps of two runs of the fixed deck, row by row: the largest difference and the
/// largest gap.
fn compare(a: &Settings, b: &Settings) -> Vec<(f64, f64)> {
    compare_case(CASES[0], a, b)
}

fn compare_case(case: Case, a: &Settings, b: &Settings) -> Vec<(f64, f64)> {
    compare_runs(case, a, b).0
}

/// As [`compare_case`], with each run's statistics.
fn compare_runs(
    case: Case,
    a: &Settings,
    b: &Settings,
) -> (Vec<(f64, f64)>, [mbd_runtime::Statistics; 2]) {
    let run = |s: &Settings| {
        let r = run_case(case, s).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            r.error.is_none(),
            "{:?} {:?}: {:?}",
            s.method,
            s.frame,
            r.error
        );
        let table = mbd_cli::plot::Table::read(&r.csv).unwrap_or_else(|e| panic!("{e}"));
        (table, r.stats)
    };
    let ((a, stats_a), (b, stats_b)) = (run(a), run(b));
    let diffs = ["front_y", "front_z", "back_y", "back_z", "axial"]
        .iter()
        .map(|axis| {
            let (a, b) = (a.column(axis).unwrap(), b.column(axis).unwrap());
            assert_eq!(a.len(), b.len());
            let diff = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            let size = a.iter().map(|x| x.abs()).fold(0.0, f64::max);
            println!("{axis}: max |difference| {diff:e} m, largest |gap| {size:e} m");
            (diff, size)
        })
        .collect();
    (diffs, [stats_a, stats_b])
}

fn short(dir: &str) -> Settings {
    Settings {
        t_end: Some(0.4),
        settle: 0.4,
        ..settings(dir)
    }
}

/// The pump's response by the two integration methods, BDF (orders 2–3 at its steps here)
/// and Radau IIA (order 5), row by row: an independent check of each against the other.
#[test]
fn bdf_and_radau_give_the_same_response() {
    let bdf = Settings {
        method: mbd_cli::integration::MethodArg::Bdf,
        ..short("pump_bdf")
    };
    let radau = Settings {
        method: mbd_cli::integration::MethodArg::Radau,
        ..short("pump_radau")
    };
    for (diff, _) in compare(&bdf, &radau) {
        // Each keeps its local errors within rtol·|y| + atol, atol = 1e-8 m for the
        // positions the gaps are made of: the two agree to that (measured 5.3e-9 m at most,
        // in the rotor's lift-off in the first 0.1 s, Radau's error there; the gaps up to
        // 1.2e-4 m).
        assert!(diff < 1e-8, "the methods differ by {diff:e} m");
    }
}

/// The co-rotating unknowns are an exact change of variables, so the response is the
/// inertial one to the integration's tolerance, row by row.
#[test]
fn co_rotating_and_inertial_unknowns_give_the_same_response() {
    let inertial = Settings {
        frame: Frame::Inertial,
        ..short("pump_inertial")
    };
    let co_rotating = Settings {
        frame: Frame::CoRotating,
        ..short("pump_co_rotating")
    };
    for (diff, _) in compare(&inertial, &co_rotating) {
        // As above: both within atol = 1e-8 m of the positions (measured 8.1e-9 m, in the
        // lift-off: each run's error there is about 5e-9 m, of either sign).
        assert!(diff < 1e-8, "the unknowns differ by {diff:e} m");
    }
}

/// The deck's unknowns are an exact change of variables too: on the rolling and the pitching
/// deck, over the first 0.6 s of their motion (ramped up over 1 s), the gaps are those of the
/// world frame's unknowns to the integration's tolerance.
#[test]
fn deck_relative_and_world_positions_give_the_same_response() {
    for case in [CASES[1], CASES[2]] {
        let moving = |dir: &str, deck_relative: bool| Settings {
            settle: 0.6,
            ramp: 1.0,
            t_end: Some(1.2),
            deck_relative,
            ..settings(&format!("{dir}_{}", case.name))
        };
        let (diffs, [deck, world]) = compare_runs(
            case,
            &moving("pump_deck", true),
            &moving("pump_world", false),
        );
        // The point of the deck's unknowns, and proof that the setting took effect (measured
        // 9 against 31 on the pitching deck, 9 against 13 on the rolling deck).
        assert!(
            deck.jacobian_evaluations < world.jacobian_evaluations,
            "{}: {} Jacobians on the deck, {} in the world",
            case.name,
            deck.jacobian_evaluations,
            world.jacobian_evaluations
        );
        for (diff, _) in diffs {
            // Each within atol = 1e-8 m of the positions (measured 7.7e-9 m at most, in the
            // deck's first 0.4 s of motion: the sum of two errors of about 5e-9 m each, what
            // the whole deck-relative cases measure against the world frame's much tighter
            // runs after the lift-off, README).
            assert!(
                diff < 1e-8,
                "{}: the unknowns differ by {diff:e} m",
                case.name
            );
        }
    }
}

/// The study's default tolerances (rtol 1e-6, atol 1e-8) against a run a thousand times tighter
/// (rtol 1e-9, atol 1e-11; the velocities' atol 52 times each, `Settings::rate_atol`): the error of
/// the default run's gaps, which the README's tables and figures are made of. Over the whole 10.5 s
/// cases the same comparison gave 5.3e-9 m on each deck, in the rotor's lift-off in the first 0.1 s
/// (after it 4.5e-9, 4.9e-9 and 4.9e-9 m), against a reference whose own error (rtol 1e-9, atol
/// 1e-12 against it) was 1.1e-11 m on the pitching deck.
#[test]
fn the_default_tolerances_give_the_gaps_within_atol() {
    let tight = Settings {
        rtol: 1e-9,
        atol: 1e-11,
        ..short("pump_tight")
    };
    // The pitching deck too, over the first 0.6 s of its motion (ramped up over 1 s): the
    // case whose error the co-rotating weights brought down.
    let moving = |dir: &str| Settings {
        settle: 0.6,
        ramp: 1.0,
        t_end: Some(1.2),
        ..settings(dir)
    };
    let pitching = compare_case(
        CASES[1],
        &moving("pump_pitching_default"),
        &Settings {
            rtol: 1e-9,
            atol: 1e-11,
            ..moving("pump_pitching_tight")
        },
    );
    for (diff, size) in compare(&short("pump_default"), &tight)
        .into_iter()
        .chain(pitching)
    {
        // The local error test holds each step within rtol·|y| + atol, atol = 1e-8 m on the
        // positions; the global error should stay within that (measured 5.3e-9 m on both,
        // in the lift-off).
        assert!(
            diff < 1e-8,
            "{diff:e} m off the tight run (gaps up to {size:e} m)"
        );
    }
}

fn compiled_pump() -> Box<dyn Model> {
    mbd_cli::models::compiled("maglev_pump")
        .expect("a compiled pump")
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The velocities' tolerance assumes the pump's slowest oscillation ([`SLOWEST_MODE`]), and
/// `mbd simulate` finds the same from the linearised model
/// ([`mbd_cli::integration::slowest_mode`]): the smallest |λ| of the oscillating eigenvalues
/// (damping ratio −Re λ/|λ| below 0.995: the controllers' double real poles at −17.9 rad/s
/// come out of the eigensolver with imaginary parts up to 0.016) of the pump at rest,
/// linearised in co-rotating unknowns (the rotor spins), above 0.01 rad/s (the spin angle is
/// free: a zero pair, computed as 1e-4 i). The casing's pitch on its mounts: −2.69 ± 51.94 i.
#[test]
fn the_slowest_mode_is_the_one_the_rate_tolerance_assumes() {
    let m = compiled_pump();
    let slowest = mbd_cli::integration::slowest_mode(&*m)
        .unwrap_or_else(|e| panic!("{e}"))
        .expect("an oscillating mode");
    let (y, yp) = m.initial(0.0).expect("initial state");
    let lambda = mbd_runtime::linearise::eigenvalues(&*m, 0.0, &y, &yp, 0.37, 1e4).unwrap();
    let near: Vec<_> = lambda.iter().filter(|l| l.norm() < 60.0).collect();
    assert!(
        (slowest - SLOWEST_MODE).abs() < 0.05,
        "slowest mode {slowest} rad/s; eigenvalues below 60 rad/s: {near:?}"
    );
}

/// The pump on a deck that rolls by 0.4 rad and pitches by 0.3 rad (Eq. 22 at 1/3 Hz, ramped
/// up over 0.1 s from t = 0), so that at the tests' times the deck has turned, moves and
/// accelerates, about both axes (a twist about the rotor's axis too).
fn pump_on_a_moving_deck() -> Box<dyn Model> {
    let mut m = compiled_pump();
    for (name, value) in [
        ("roll", 0.4),
        ("pitch", 0.3),
        ("deck_start", 0.0),
        ("deck_ramp", 0.1),
    ] {
        m.set_param(name, value).unwrap_or_else(|e| panic!("{e}"));
    }
    m
}

/// The co-rotating pump's Jacobian against central differences of its residual at a random
/// state and t = 0.2037 s (Ωt/2 = 10.185π: σ = [0.84, 0.55, 0, 0], far from the identity that
/// a whole number of turns gives), at c = 15 and c = 0 (so `∂F̃/∂ỹ` and `∂F̃/∂ỹ'` each); its
/// pattern holds every non-zero the differences find. The same for the bodies taken relative
/// to a moving deck (`pump_on_a_moving_deck`: at 0.2037 s the deck has rolled by 0.16 rad and
/// pitched by 0.12 rad).
#[test]
fn the_co_rotating_jacobian_equals_central_differences() {
    for (model, carrier) in [
        (compiled_pump(), None),
        (pump_on_a_moving_deck(), Some("deck")),
    ] {
        let m = co_rotating(model, carrier).unwrap_or_else(|e| panic!("{e}"));
        let n = m.n_unknowns();
        let mut rng = mbd_runtime::Lcg(11);
        let y: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let h = vec![1e-3; n];
        let yp: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        // At two values of c, so that both parts are checked.
        for c in [15.0, 0.0] {
            let check = mbd_runtime::check_jacobian(&m, 0.2037, &y, &yp, c, &h, 1e-9);
            assert!(
                check.missing.is_empty(),
                "{carrier:?}: missing: {:?}",
                check.missing
            );
            // At these random positions of up to a metre the touchdown bearings press by as
            // much, with forces of 1e10 N on races of 3e-5 kg m^2: their rows' differences
            // keep errors of a few 1e-6 (4.2e-6 with these steps, 1.3e-6 with 2e-4).
            assert!(
                check.error <= 1e-5,
                "{carrier:?}, c = {c}: error {:e} at {:?}",
                check.error,
                check.at
            );
        }
        // The parts Radau takes, from one evaluation of the pump's, are the matrix's.
        let nnz = m.pattern().nnz();
        let (mut jy, mut jp, mut whole) = (vec![0.0; nnz], vec![0.0; nnz], vec![0.0; nnz]);
        assert!(m.jacobian_parts(0.2037, &y, &yp, &mut jy, &mut jp));
        m.jacobian(0.2037, &y, &yp, 15.0, &mut whole);
        let largest = whole.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let off = (0..nnz)
            .map(|k| (jy[k] + 15.0 * jp[k] - whole[k]).abs())
            .fold(0.0, f64::max);
        assert!(
            off <= 1e-12 * largest,
            "{carrier:?}: parts off by {off:e} of {largest:e}"
        );
    }
}

/// The point of the deck's unknowns: at fixed ỹ (every rotor node tilted by 0.01 rad), the
/// iteration matrix at t = 0.75 s and 2.25 s (the deck rolled by 0.4 and −0.4 rad, pitched by
/// 0.3 and −0.3 rad, at rest at both ends of its swing; the rotor 75 turns on, σ = −σ, the
/// same rotation) is the same but for the unbalance and the deck's acceleration; the model's
/// own matrix at the same states, y = T(t) ỹ + o(t), has turned with the deck. (Between the
/// ends the deck's rate θ̇ adds Coriolis entries c_j m θ̇ to the positions' columns.)
#[test]
fn the_deck_relative_iteration_matrix_does_not_turn_with_the_deck() {
    let model = pump_on_a_moving_deck();
    let description = model.description().expect("described");
    assert_eq!(
        description.bodies.len(),
        19,
        "the casing and the shaft's 18 nodes"
    );
    let m =
        mbd_runtime::CoRotating::described(model, Some("deck")).unwrap_or_else(|e| panic!("{e}"));
    let (still, turned) = matrix_changes(&m, [0.75, 2.25]);
    println!(
        "half a deck period changes the deck's matrix by {still:e}, the model's by {turned:e}"
    );
    // Relative to the largest entry (3e10, a beam's axial stiffness). What is left on the
    // deck: its angular acceleration, m θ̈ with θ̈ = 0.4 (2π/3)² = 1.75 rad/s² on the 120 kg
    // casing, ±210 at the two ends (420/3e10 = 1.4e-8; measured 1.3e-8 in all), and the
    // unbalance (about 1e-9). In the world, the beams' axial stiffness EA/L = 8e9 N/m turns
    // with the pitch: its x-z entries, EA/L sin 2θ/2, go from +2.3e9 to −2.3e9.
    assert!(still < 1e-7, "{still:e}");
    assert!(turned > 1e-2, "{turned:e}");
}

/// How much the wrapper's iteration matrix (c_j = 1e3) changes between two times at one state
/// ỹ, the initial one with every rotor node tilted by 0.01 rad (so that λ̃ is not the
/// identity), and how much the model's own matrix changes at the same states y = T(t) ỹ + o(t):
/// each the largest difference relative to the largest entry.
fn matrix_changes(m: &mbd_runtime::CoRotating<Box<dyn Model>>, times: [f64; 2]) -> (f64, f64) {
    let (mut y, yp) = m.initial(0.0).unwrap_or_else(|e| panic!("{e}"));
    let tilt = [0.005f64.cos(), 0.0, 0.0, 0.005f64.sin()];
    let description = m.description().expect("described");
    for node in description.shafts[0].nodes.iter() {
        y[description[node.body].unknowns.orientation()].copy_from_slice(&tilt);
    }
    let cj = 1e3;
    let [(own1, model1), (own2, model2)] = times.map(|t| {
        let mut own = vec![0.0; m.pattern().nnz()];
        m.jacobian(t, &y, &yp, cj, &mut own);
        let (mut yi, mut ypi) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        m.to_inner(t, &y, &yp, &mut yi, &mut ypi);
        let mut model = vec![0.0; m.inner().pattern().nnz()];
        m.inner().jacobian(t, &yi, &ypi, cj, &mut model);
        (own, model)
    });
    (relative(&own1, &own2), relative(&model1, &model2))
}

/// The largest difference of two matrices' values relative to the first's largest entry.
fn relative(a: &[f64], b: &[f64]) -> f64 {
    let size = a.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |d, (x, y)| d.max((x - y).abs()))
        / size
}

/// The point of the co-rotating unknowns: at fixed ỹ (every rotor node tilted by 0.01 rad, so
/// that λ̃ is not the identity), the pump's iteration matrix a quarter turn later (5 ms at
/// 50 rev/s) is the same but for the unbalance, whose force turns with the rotor; the model's
/// own matrix at the same states, y = T(t) ỹ, has turned with the rotor.
#[test]
fn the_co_rotating_iteration_matrix_does_not_turn_with_the_rotor() {
    let pump = compiled_pump();
    let spinning = pump.description().map(|d| d.spinning_bodies().count());
    assert_eq!(spinning, Some(18), "the shaft's 18 nodes spin");
    let m = mbd_runtime::CoRotating::described(pump, None).unwrap_or_else(|e| panic!("{e}"));
    let (still, turned) = matrix_changes(&m, [0.0123, 0.0173]);
    println!(
        "a quarter turn changes the co-rotating matrix by {still:e}, the model's by {turned:e}"
    );
    // Relative to the largest entry (a beam stiffness or c_j times a mass, which no turn
    // changes). The unbalance's entries are about m e Ω² = 16 N per unit of λ, against
    // stiffnesses of up to 1e9 N/m: about 1e-8 of it (measured 3.0e-9). The model's matrix
    // changes in its quaternion columns, whose entries are smaller (measured 2.4e-3).
    assert!(still < 1e-7, "{still:e}");
    assert!(turned > 1e-4, "{turned:e}");
}

/// What the change of unknowns is for: in 0.1 s the rotor turns five times and its
/// quaternions turn with it, while the co-rotating ones stay near their start (the rotor's
/// motion relative to its steady spin is microns and microradians).
#[test]
fn co_rotating_quaternions_stay_put_while_the_rotor_turns() {
    let run = |m: Box<dyn Model>| -> Vec<f64> {
        // The node of the motor disk, 0.40 m.
        let description = m.description().expect("described");
        let motor = description.shafts[0].nodes[8].body;
        let l0 = description[motor].unknowns.orientation().start;
        let options = Options::with_tolerances(1e-6, 1e-8);
        let mut integrator = Integrator::new(m, 0.0, options).unwrap_or_else(|e| panic!("{e}"));
        let mut solution = Solution::new();
        integrator
            .run(&[0.025, 0.05, 0.075, 0.1], &mut solution, None)
            .unwrap_or_else(|e| panic!("{e}"));
        // The largest change of λ from its start over the rows.
        let start = [1.0, 0.0, 0.0, 0.0];
        solution
            .y
            .iter()
            .map(|y| {
                (0..4)
                    .map(|k| (y[l0 + k] - start[k]).abs())
                    .fold(0.0, f64::max)
            })
            .collect()
    };
    let turning = run(compiled_pump());
    let still = run(co_rotating(compiled_pump(), None).unwrap_or_else(|e| panic!("{e}")));
    println!("largest |λ − λ(0)|: inertial {turning:?}, co-rotating {still:?}");
    // 3000 rpm: at 25, 50, 75 and 100 ms the rotor has made 1.25, 2.5, 3.75 and 5 turns,
    // λ = [cos θ/2, sin θ/2, 0, 0] moved from its start by 1.71, 1, 0.71 and 2. The
    // co-rotating λ̃ moves by the node's tilt and torsion only, as the rotor lifts off and
    // vibrates (measured 6e-5 at most).
    assert!(turning.iter().all(|&d| d > 0.5), "{turning:?}");
    assert!(still.iter().all(|&d| d < 1e-3), "{still:?}");
}

/// `mbd pump` refuses bad flags with the flag and the value, before running anything.
#[test]
fn bad_pump_flags_are_refused_with_the_reason() {
    for (args, message) in [
        (&["--atol", "0"][..], "--atol must be positive, got 0"),
        (
            &["--rate-atol=-1"][..],
            "--rate-atol must be positive, got -1",
        ),
        (&["--rtol", "NaN"][..], "--rtol must be positive, got NaN"),
        (&["--periods=-1"][..], "--periods must be positive, got -1"),
        (
            &["--cases", "fixed,sideways"][..],
            "no case `sideways`; the cases are fixed, pitching, rolling",
        ),
        (
            &["--world-positions", "--frame", "inertial"][..],
            "--world-positions applies to --frame co-rotating",
        ),
        (
            &["--renewal", "radau5", "--method", "bdf"][..],
            "--renewal applies to Radau IIA (--method radau) with --frame co-rotating",
        ),
        (
            &["--renewal", "radau5", "--frame", "inertial"][..],
            "--renewal applies to Radau IIA",
        ),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_mbd"))
            .arg("pump")
            .args(args)
            .arg("--out")
            .arg(std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pump_bad_flags"))
            .output()
            .expect("mbd runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}

/// A deck that swings up within half a second pushes the rotor through the thrust bearing's
/// touchdown clearance (the model's `touchdown`, 250 µm) toward its air gap, where the
/// magnet's force law is singular: the rotor lands on its thrust touchdown bearing, which
/// holds it, and the run goes on to its end. The contacts are reported (the first as the
/// pitch's axial load first exceeds what the thrust bearing holds within its clearance, a
/// little after the deck starts) and logged with their peak forces beside the CSV.
#[test]
fn a_deck_that_pushes_the_rotor_past_its_clearance_lands_it_on_the_thrust_touchdown_bearing() {
    let settings = Settings {
        settle: 0.5,
        ramp: 0.5,
        periods: 0.5,
        ..settings("pump_past_touchdown")
    };
    let pitching = CASES[1];
    assert_eq!(pitching.name, "pitching");
    let result = run_case(pitching, &settings).expect("the run starts");
    assert!(result.error.is_none(), "{:?}", result.error);
    assert!(result.t >= 2.5 - 1e-9, "reached {}", result.t);
    let thrust: Vec<_> = result
        .contacts
        .iter()
        .filter(|c| c.bearing == "td_axial")
        .collect();
    assert!(!thrust.is_empty(), "{:?}", result.contacts);
    assert!(thrust[0].onset > settings.settle, "{:?}", thrust[0]);
    // It holds the rotor within its clearance: the axial gap stays below the air gap.
    let gap = result.table.column("axial").expect("axial");
    let widest = gap.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    assert!(
        widest > 250e-6 && widest < 400e-6,
        "axial gap up to {widest} m"
    );
    assert!(thrust.iter().all(|c| c.peak_force > 0.0));
    let log = std::fs::read_to_string(&result.events).expect("the event log");
    assert!(log.contains("td_axial.contact+,onset,"), "{log}");
}

/// `mbd simulate` with `mbd pump`'s flags runs the fixed deck as the study does, to the same
/// step: the unknowns (co-rotating), the renewals (`--jacobian-reuse`, `--keep-step`,
/// `--costs`), the LU (`--lu refactoring`) and the tolerances (`--rate-atol`, the velocities'
/// atol) are the study's. With `--rate-atol` at atol every unknown is held to atol and the run
/// takes more steps. With no flags at all `mbd simulate` chooses the same from the pump's
/// description (its rotor spins; the deck does not move) and the velocities' atol from its
/// slowest mode, so it takes no more than twice the study's steps (152 against 156 over these 0.2 s).
#[test]
fn mbd_simulate_with_the_pump_flags_takes_the_studys_steps() {
    let t_end = 0.2;
    let study = run_case(
        CASES[0],
        &Settings {
            t_end: Some(t_end),
            ..settings("pump_as_simulate")
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(study.error.is_none(), "{:?}", study.error);
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pump_as_simulate");
    let simulate = |flags: &str| -> (usize, String) {
        let out = dir.join("simulate.csv");
        // The study's output rows too (`--dt-out`): the first sets the first step size.
        let mut args: Vec<String> =
            format!("simulate maglev_pump --t-end {t_end} --dt-out 0.001 {flags}")
                .split_whitespace()
                .map(str::to_string)
                .collect();
        args.extend(["--out".into(), out.display().to_string()]);
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_mbd"))
            .args(&args)
            .output()
            .expect("mbd runs");
        let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
        assert!(run.status.success(), "{args:?}: {stdout}");
        let steps = stdout
            .split_once("steps ")
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .and_then(|n| n.parse().ok());
        (
            steps.unwrap_or_else(|| panic!("no step count in:\n{stdout}")),
            stdout,
        )
    };
    let costs = mbd_cli::integration::ROTOR_COSTS;
    let pump_flags = format!(
        "--method radau --frame co-rotating --jacobian-reuse 0.1 --keep-step 0.9,2 \
         --lu refactoring --costs {},{}",
        costs.factorisation, costs.jacobian
    );
    let rate_atol = Settings::default().rate_atol();
    let (as_the_study, _) = simulate(&format!("{pump_flags} --rate-atol {rate_atol}"));
    assert_eq!(as_the_study, study.stats.steps);
    let (every_unknown_at_atol, _) = simulate(&format!("{pump_flags} --rate-atol 1e-8"));
    assert!(
        every_unknown_at_atol > as_the_study,
        "{every_unknown_at_atol} steps against {as_the_study}"
    );
    let (chosen, stdout) = simulate("");
    assert!(
        stdout.contains("integrating with Radau IIA") && stdout.contains("co-rotating unknowns"),
        "{stdout}"
    );
    assert!(
        chosen <= 2 * as_the_study,
        "with no flags {chosen} steps, with the study's {as_the_study}:\n{stdout}"
    );
}
