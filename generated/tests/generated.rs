//! The compiled models against the interpreter (the same kernels from tapes), their Jacobians
//! against finite differences, and the emitter's output against its golden file and its
//! statistics under `emitted/`.

mod common;

use common::compiled;
use std::path::Path;

use mbd_runtime::Model;

/// A model interpreted from its tapes.
type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

fn source(name: &str) -> mbd_compiler::Source {
    let path = format!("models/{name}.mbd");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(&path))
        .unwrap_or_default();
    mbd_compiler::Source::new(path, text)
}

fn interpreted(name: &str) -> Interpreter {
    let model = mbd_compiler::check_source(&source(name))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&model).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

const MODELS: &[&str] = mbd_models::COMPILED;

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().chain(b).fold(1e-300_f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[test]
fn compiled_models_equal_the_interpreter() {
    for name in MODELS {
        let (c, i) = (compiled(name), interpreted(name));
        let n = c.n_unknowns();
        assert_eq!(n, i.n_unknowns());
        assert_eq!(c.unknown_names(), i.unknown_names());
        assert_eq!(c.output_names(), i.output_names());
        assert_eq!(c.pattern(), i.pattern());
        let mut rng = mbd_runtime::Lcg(3);
        for _ in 0..5 {
            let y: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let yp: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let (t, cj) = (rng.next(), 20.0 + rng.next());
            let (mut rc, mut ri) = (vec![0.0; n], vec![0.0; n]);
            c.residual(t, &y, &yp, &mut rc);
            i.residual(t, &y, &yp, &mut ri);
            assert!(
                rel_diff(&rc, &ri) <= 1e-12,
                "{name}: residuals differ by {:e}",
                rel_diff(&rc, &ri)
            );
            let (mut jc, mut ji) = (vec![0.0; c.pattern().nnz()], vec![0.0; c.pattern().nnz()]);
            c.jacobian(t, &y, &yp, cj, &mut jc);
            i.jacobian(t, &y, &yp, cj, &mut ji);
            assert!(
                rel_diff(&jc, &ji) <= 1e-12,
                "{name}: Jacobians differ by {:e}",
                rel_diff(&jc, &ji)
            );
            let (mut oc, mut oi) = (vec![0.0; c.n_outputs()], vec![0.0; c.n_outputs()]);
            c.outputs(t, &y, &yp, &mut oc);
            i.outputs(t, &y, &yp, &mut oi);
            assert!(rel_diff(&oc, &oi) <= 1e-12, "{name}: outputs differ");
        }
        let (yc, ypc) = c.initial(0.0).expect("initial values");
        let (yi, ypi) = i.initial(0.0).expect("initial values");
        assert!(
            rel_diff(&yc, &yi) <= 1e-12 && rel_diff(&ypc, &ypi) <= 1e-12,
            "{name}: initial values differ"
        );
    }
}

#[test]
fn compiled_jacobians_equal_central_differences() {
    for name in MODELS {
        let m = compiled(name);
        let n = m.n_unknowns();
        let mut rng = mbd_runtime::Lcg(5);
        let y: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let yp: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let check = mbd_runtime::check_jacobian(&m, 0.2, &y, &yp, 15.0, &vec![1e-3; n], 1e-9);
        assert!(
            check.missing.is_empty(),
            "{name}: missing from the pattern: {:?}",
            check.missing
        );
        assert!(
            check.error <= 1e-6,
            "{name}: Jacobian vs differences {:e} at {:?}",
            check.error,
            check.at
        );
    }
}

/// The model whose generated code is checked in whole, as a readable golden file; the
/// others are pinned by [`STATISTICS`].
const GOLDEN: &str = "double_pendulum";

/// Per model: the generated code's lines, bytes and hash, and each kernel's size.
const STATISTICS: &str = "emitted/statistics.txt";

/// FNV-1a, 64 bits: a content hash that is the same on every machine and Rust version.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A change to the emitter shows here as a readable diff: the golden file's lines, and for
/// every model its code's size and hash and each kernel's instructions and entries.
#[test]
fn emission_is_deterministic_and_matches_the_golden_file_and_the_statistics() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut statistics = String::new();
    let mut golden = None;
    for name in MODELS {
        let emit = || {
            mbd_compiler::compile_source(&source(name), mbd_compiler::Style::Plain)
                .unwrap_or_else(|e| panic!("{e}"))
        };
        let code = emit();
        assert!(code == emit(), "{name}: two emissions differ");
        let model = mbd_compiler::check_source(&source(name))
            .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
        let dae = mbd_compiler::symbolic(&model).unwrap_or_else(|e| panic!("{e}"));
        let schedule = mbd_compiler::cse::cse(&dae);
        statistics += &format!(
            "{name}: {} lines, {} bytes, fnv1a {:016x}\n    {}\n",
            code.lines().count(),
            code.len(),
            fnv1a(code.as_bytes()),
            mbd_compiler::emit::KernelSize::HEADER
        );
        for size in mbd_compiler::emit::kernel_sizes(&dae, &schedule) {
            statistics += &format!("    {size}\n");
        }
        if *name == GOLDEN {
            golden = Some(code);
        }
    }
    let golden = golden.expect("the golden model is compiled");
    let files = [
        (format!("emitted/{GOLDEN}.rs"), golden),
        (STATISTICS.to_string(), statistics),
    ];
    let mut stale = Vec::new();
    for (path, text) in files {
        if std::env::var_os("MBD_BLESS").is_some() {
            std::fs::write(dir.join(&path), &text).unwrap_or_else(|e| panic!("{path}: {e}"));
        } else if std::fs::read_to_string(dir.join(&path)).ok().as_deref() != Some(text.as_str()) {
            stale.push(format!("generated/{path}"));
        }
    }
    assert!(
        stale.is_empty(),
        "stale: {}. Review the change, then refresh with `MBD_BLESS=1 cargo test -p mbd-models`.",
        stale.join(", ")
    );
}

/// The params named by Rust's keywords and their neighbours (`build.rs`) are distinct fields:
/// setting each by its name changes that param alone, as `values` and the layout's names say.
#[test]
fn params_named_by_rust_keywords_are_distinct_fields() {
    use mbd_models::adversarial_names::{LAYOUT, Params};
    let names: Vec<&str> = LAYOUT.description.params.iter().map(|p| &*p.name).collect();
    assert_eq!(names, Params::NAMES);
    assert!(names.contains(&"gen") && names.contains(&"self__") && names.contains(&"_"));
    let mut params = Params::default();
    for (k, name) in names.iter().enumerate() {
        params.set(name, 10.0 + k as f64).unwrap();
    }
    let expected: Vec<f64> = (0..names.len()).map(|k| 10.0 + k as f64).collect();
    assert_eq!(params.values(), expected);
}

/// The pump's unbalances switched off (`Model::switch_unbalances`) leave it as if their
/// amounts were zero: the interpreted pump off equals, in its initial values, residual,
/// Jacobian and outputs, the pump text with `amount = 0`; the compiled pump's residual off
/// differs from its residual on by each unbalance's force m e Ω² alone, at the translational
/// rows of its disk's node, along the node's y at phase 0. Switched back on, each model is
/// itself again; the box, the co-rotating and the finite-difference wrappers pass the switch
/// on, a borrowed model and a model without unbalances say they have none to switch.
#[test]
fn unbalances_switched_off_are_unbalances_of_zero_amount() {
    use mbd_runtime::{CoRotating, FiniteDifference};
    let residual = |m: &dyn Model, y: &[f64], yp: &[f64]| {
        let mut r = vec![0.0; m.n_unknowns()];
        m.residual(0.0, y, yp, &mut r);
        r
    };
    let jacobian = |m: &dyn Model, y: &[f64], yp: &[f64]| {
        let mut values = vec![0.0; m.pattern().nnz()];
        m.jacobian(0.0, y, yp, 50.0, &mut values);
        values
    };
    let outputs = |m: &dyn Model, y: &[f64], yp: &[f64]| {
        let mut out = vec![0.0; m.n_outputs()];
        m.outputs(0.0, y, yp, &mut out);
        out
    };

    // The interpreted pump off against the pump without unbalance amounts.
    let mut off = interpreted("maglev_pump");
    let text = source("maglev_pump")
        .text
        .replace("amount = U/2", "amount = 0");
    assert_eq!(text.matches("amount = 0").count(), 2);
    let zero = mbd_compiler::check_source(&mbd_compiler::Source::new("zero.mbd", text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let zero = mbd_compiler::interpretable(&zero).unwrap_or_else(|e| panic!("{e}"));
    let zero = mbd_runtime::Assembled::new(zero.layout, zero.kernels).expect("a valid layout");
    let on = off.initial(0.0).expect("consistent");
    assert!(off.switch_unbalances(false));
    let (y, yp) = off.initial(0.0).expect("consistent");
    assert_eq!(
        (y.clone(), yp.clone()),
        zero.initial(0.0).expect("consistent")
    );
    assert_ne!(on.1, yp, "the unbalances accelerate the rotor at the start");
    assert_eq!(off.pattern(), zero.pattern());
    // At the start and at a state moved off it.
    let mut rng = mbd_runtime::Lcg(5);
    let moved: Vec<f64> = y.iter().map(|v| v + 1e-6 * rng.next()).collect();
    for y in [&y, &moved] {
        assert_eq!(residual(&off, y, &yp), residual(&zero, y, &yp));
        assert_eq!(jacobian(&off, y, &yp), jacobian(&zero, y, &yp));
        assert_eq!(outputs(&off, y, &yp), outputs(&zero, y, &yp));
    }
    assert!(off.switch_unbalances(true));
    assert_eq!(off.initial(0.0).expect("consistent"), on);

    // The compiled pump: on − off is −P of each unbalance, m e Ω² along its node's y.
    let mut pump = compiled("maglev_pump");
    let (y, yp) = pump.initial(0.0).expect("consistent");
    let r_on = residual(&*pump, &y, &yp);
    let out_on = outputs(&*pump, &y, &yp);
    assert!(pump.switch_unbalances(false));
    let r_off = residual(&*pump, &y, &yp);
    assert_eq!(
        outputs(&*pump, &y, &yp),
        out_on,
        "no output reads an unbalance"
    );
    let d = pump.description().expect("described").clone();
    let names: Vec<&str> = d.unbalances.iter().map(|u| &*u.name).collect();
    assert_eq!(names, ["impeller_unbalance", "motor_unbalance"]);
    // models/maglev_pump.mbd: U = 2.5e-3 M/Ω_design with M the rotor's 40.3 kg, half of it on
    // each of the impeller's and the motor's nodes (0 and 8), at 3000 rpm.
    let omega = 3000.0 * 2.0 * std::f64::consts::PI / 60.0;
    let rotor_mass = 7850.0 * std::f64::consts::PI / 4.0 * 0.05_f64.powi(2) * 0.8 + 28.0;
    let force = 2.5e-3 * rotor_mass / omega / 2.0 * omega * omega;
    let rotor = &d.shafts[0];
    let mut expected = vec![0.0; y.len()];
    for (unbalance, node) in d.unbalances.iter().zip([0, 8]) {
        assert_eq!(unbalance.body, rotor.nodes[node].body);
        expected[d[unbalance.body].unknowns.velocity().start + 1] = -force;
    }
    for (i, ((a, b), e)) in r_on.iter().zip(&r_off).zip(&expected).enumerate() {
        assert!(
            (a - b - e).abs() <= 1e-9 * force,
            "row {}: on − off = {:e}, expected {e:e}",
            d.unknowns[i].name,
            a - b
        );
    }
    assert!(pump.switch_unbalances(true));
    assert_eq!(residual(&*pump, &y, &yp), r_on);

    // The wrappers that own their model pass the switch on; a borrowed model cannot switch.
    let mut co = CoRotating::described(compiled("maglev_pump"), Some("deck")).expect("described");
    let (yc, ypc) = co.initial(0.0).expect("consistent");
    let before = residual(&co, &yc, &ypc);
    assert!(co.switch_unbalances(false));
    assert_ne!(residual(&co, &yc, &ypc), before);
    assert!(co.switch_unbalances(true));
    assert_eq!(residual(&co, &yc, &ypc), before);
    let mut fd = FiniteDifference::new(compiled("maglev_pump"));
    assert!(fd.switch_unbalances(false));
    assert_eq!(residual(&fd, &y, &yp), r_off);
    let mut borrowed: &dyn Model = &*pump;
    assert!(!Model::switch_unbalances(&mut borrowed, false));
    assert_eq!(residual(&*pump, &y, &yp), r_on);
    let mut sdof = compiled("sdof_amb");
    assert!(sdof.description().is_some_and(|d| d.unbalances.is_empty()));
    assert!(!sdof.switch_unbalances(false));
}

/// A co-rotating wrapper at another speed that takes its Jacobian's pattern from one at the
/// first (`CoRotating::described_reusing`, the sweeps' operating points) shares it and
/// evaluates as a wrapper made afresh; a model at rest, whose rotor does not spin, has another
/// pattern and gets its own.
#[test]
fn a_wrapper_at_another_speed_reuses_the_pattern_and_evaluates_alike() {
    use mbd_runtime::CoRotating;
    let residual = |m: &dyn Model, y: &[f64], yp: &[f64]| {
        let mut r = vec![0.0; m.n_unknowns()];
        m.residual(0.0, y, yp, &mut r);
        r
    };
    let at = |rpm: f64| {
        let mut m = compiled("maglev_pump");
        m.set_params(&[("speed_rpm", rpm)]).expect("speed");
        let (y, _) = m.initial(0.0).expect("initial");
        (m, y)
    };
    let (m, y) = at(3000.0);
    let first = CoRotating::described_at(m, None, &y).expect("described");
    let (m, y) = at(4000.0);
    let fresh = CoRotating::described_at(m, None, &y).expect("described");
    let (m, y) = at(4000.0);
    let shared = first.expansion();
    let reused = CoRotating::described_reusing(m, None, &y, Some(&shared)).expect("described");
    assert!(std::sync::Arc::ptr_eq(&reused.expansion(), &shared));
    assert!(!std::sync::Arc::ptr_eq(&fresh.expansion(), &shared));
    let (yc, ypc) = fresh.initial(0.0).expect("initial");
    assert_eq!(residual(&reused, &yc, &ypc), residual(&fresh, &yc, &ypc));
    let nnz = fresh.pattern().nnz();
    assert_eq!(reused.pattern(), fresh.pattern());
    let (mut a, mut b) = (vec![0.0; nnz], vec![0.0; nnz]);
    fresh.jacobian(0.1, &yc, &ypc, 3.0, &mut a);
    reused.jacobian(0.1, &yc, &ypc, 3.0, &mut b);
    assert_eq!(a, b);
    let (m, y) = at(0.0);
    let rest = CoRotating::described_reusing(m, None, &y, Some(&shared)).expect("described");
    assert!(!std::sync::Arc::ptr_eq(&rest.expansion(), &shared));
}
