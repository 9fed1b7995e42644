//! Param values set at run time obey the rules the checker applies to the model's text: random
//! admissible and inadmissible values through the library (`Model::set_params`,
//! `Assembled::with_params`) and through `mbd simulate --set`. No inadmissible value ever gets
//! to a run, and the refusal names a param that breaks a rule; no admissible value is refused.
//!
//! The oracle (`breaches`) is written here from the physics, independently of the compiler's
//! rule tables: a positive mass, an inertia tensor of a real body, Poisson's ratio in (−1, ½), a
//! bore smaller than the outside, a disk's ip ≤ 2 id, a touchdown clearance inside the air gap,
//! passive mounts, a transfer function that keeps its order.

use std::path::PathBuf;
use std::process::Command;

use mbd_runtime::{Assembled, Integrator, Model, Options, ParamError};

/// A rotor on four magnetic bearing axes in a casing on a mount, with every ruled field a
/// param (defaults: the pump's values, all admissible).
const MODEL: &str = "model admissible
param m = 120
param ix = 3.2
param iy = 9.7
param iz = 9.7
param youngs = 2.1e11
param nu = 0.3
param rho = 7850
param d = 0.05
param bore = 0.01
param md = 5
param ip = 0.02
param id = 0.012
param ki = 133
param kx = 8.9e5
param gap0 = 0.5e-3
param clear = 0.25e-3
param k = 3e5
param c = 600
param u = 1e-4
param Td = 0.0016

gravity [0, 0, -9.81]
material steel { E = youngs, rho = rho, nu = nu }
shaft rotor {
  material = steel
  start = [-0.2, 0, 0]
  axis = [1, 0, 0]
  section { length = 0.2, diameter = d, inner_diameter = bore, elements = 2 }
  section { length = 0.2, diameter = d, elements = 2 }
  disk j1 @ 0.0 { mass = 1, ip = 0.001, id = 0.001 }
  disk wheel @ 0.2 { mass = md, ip = ip, id = id }
  disk j2 @ 0.4 { mass = 1, ip = 0.001, id = 0.001 }
  spin = 100
}
body casing { mass = m, inertia = diag(ix, iy, iz) }
mount base = bushing(casing @ [0, 0, 0], ground @ [0, 0, 0]) {
  stiffness = [k, k, k]
  damping = [c, c, c]
}
transfer pid = 0.25 + 5/(1 + 1.59*s) + 0.001*s/(1 + Td*s)
bearing b1 = magnetic(j1, casing @ [-0.2, 0, 0], axis = [0, 0, 1]) {
  sensor = 3.33e4, controller = pid, amplifier = 4
  law = linear, ki = ki, kx = kx, air_gap = gap0, clearance = clear
}
bearing b2 = magnetic(j1, casing @ [-0.2, 0, 0], axis = [0, 1, 0]) {
  sensor = 3.33e4, controller = pid, amplifier = 4
  law = linear, ki = ki, kx = kx, air_gap = gap0, clearance = clear
}
bearing b3 = magnetic(j2, casing @ [0.2, 0, 0], axis = [0, 0, 1]) {
  sensor = 3.33e4, controller = pid, amplifier = 4
  law = linear, ki = ki, kx = kx, air_gap = gap0, clearance = clear
}
bearing b4 = magnetic(j2, casing @ [0.2, 0, 0], axis = [0, 1, 0]) {
  sensor = 3.33e4, controller = pid, amplifier = 4
  law = linear, ki = ki, kx = kx, air_gap = gap0, clearance = clear
}
unbalance imbalance on wheel { amount = u, phase = 0 }
output z = gap(b1)
";

const NAMES: [&str; 20] = [
    "m", "ix", "iy", "iz", "youngs", "nu", "rho", "d", "bore", "md", "ip", "id", "ki", "kx",
    "gap0", "clear", "k", "c", "u", "Td",
];
const DEFAULTS: [f64; 20] = [
    120.0, 3.2, 9.7, 9.7, 2.1e11, 0.3, 7850.0, 0.05, 0.01, 5.0, 0.02, 0.012, 133.0, 8.9e5, 0.5e-3,
    0.25e-3, 3e5, 600.0, 1e-4, 0.0016,
];

/// The params each broken rule involves (empty: admissible). Values are drawn away from the
/// rules' boundaries, so no tolerance matters here.
fn breaches(v: &[f64; 20]) -> Vec<Vec<&'static str>> {
    let p = |name: &str| v[NAMES.iter().position(|n| *n == name).expect("a param")];
    let mut broken = Vec::new();
    let mut rule = |ok: bool, params: &[&'static str]| {
        if !ok {
            broken.push(params.to_vec());
        }
    };
    let (ix, iy, iz) = (p("ix"), p("iy"), p("iz"));
    rule(p("m") > 0.0, &["m"]);
    rule(ix > 0.0 && iy > 0.0 && iz > 0.0, &["ix", "iy", "iz"]);
    rule(
        ix + iy >= iz && iy + iz >= ix && iz + ix >= iy,
        &["ix", "iy", "iz"],
    );
    rule(p("youngs") > 0.0, &["youngs"]);
    rule(p("rho") > 0.0, &["rho"]);
    rule(p("nu") > -1.0 && p("nu") < 0.5, &["nu"]);
    rule(p("d") > 0.0, &["d"]);
    rule(p("bore") >= 0.0, &["bore"]);
    rule(p("bore") < p("d"), &["bore", "d"]);
    rule(p("md") > 0.0, &["md"]);
    rule(p("ip") >= 0.0, &["ip"]);
    rule(p("id") >= 0.0, &["id"]);
    rule(p("ip") <= 2.0 * p("id"), &["ip", "id"]);
    rule(p("ki") > 0.0, &["ki"]);
    rule(p("kx") >= 0.0, &["kx"]);
    rule(p("gap0") > 0.0, &["gap0"]);
    rule(p("clear") > 0.0, &["clear"]);
    rule(p("clear") < p("gap0"), &["clear", "gap0"]);
    rule(p("k") >= 0.0, &["k"]);
    rule(p("c") >= 0.0, &["c"]);
    rule(p("u") >= 0.0, &["u"]);
    rule(p("Td") != 0.0, &["Td"]);
    broken
}

/// SplitMix64: a seeded, reproducible stream of numbers in [0, 1).
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A value for a param of default `x`: mostly a plausible one (x times 0.6 to 1.6), now
    /// and then zero, negative, or far off.
    fn value(&mut self, x: f64) -> f64 {
        let scale = 0.6 + self.next();
        match self.next() {
            r if r < 0.04 => 0.0,
            r if r < 0.08 => -x * scale,
            r if r < 0.10 => x * 40.0 * scale,
            _ => x * scale,
        }
    }

    /// A few params changed from their defaults (`Some` for those set).
    fn case(&mut self) -> [Option<f64>; 20] {
        let mut set = [None; 20];
        let n = 1 + (self.next() * 4.0) as usize;
        for _ in 0..n {
            let k = ((self.next() * 20.0) as usize).min(19);
            set[k] = Some(self.value(DEFAULTS[k]));
        }
        set
    }
}

fn values_of(set: &[Option<f64>; 20]) -> [f64; 20] {
    std::array::from_fn(|k| set[k].unwrap_or(DEFAULTS[k]))
}

type Interpreted = Assembled<mbd_compiler::interp::Tapes>;

fn checked() -> mbd_compiler::CheckedModel {
    mbd_compiler::check_source(&mbd_compiler::Source::new("admissible.mbd", MODEL))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)))
}

/// The interpreted model with these param values (in the order of `NAMES`).
fn interpreted(checked: &mbd_compiler::CheckedModel, values: &[f64]) -> Interpreted {
    let i = mbd_compiler::interpretable(checked).unwrap_or_else(|e| panic!("{e}"));
    Assembled::with_params(i.layout, i.kernels, values).expect("the layout fits")
}

/// Checks one refusal: it names a param that takes part in a broken rule, and says why in the
/// model's terms (an item and its line).
fn assert_names_a_culprit(err: &ParamError, broken: &[Vec<&str>], case: &str) {
    let ParamError::Invalid { name, reason, .. } = err else {
        panic!("{case}: refused as {err:?}, not by a rule");
    };
    assert!(
        broken.iter().any(|params| params.contains(&name.as_str())),
        "{case}: blames `{name}`, but the broken rules involve {broken:?} ({reason})"
    );
    assert!(reason.contains("(line "), "{case}: {reason}");
}

#[test]
fn no_inadmissible_value_reaches_a_run_through_the_library() {
    let mut random = Random(20261223);
    let checked = checked();
    let (mut refused, mut accepted) = (0, 0);
    for trial in 0..300 {
        let set = random.case();
        let values = values_of(&set);
        let broken = breaches(&values);
        let pairs: Vec<(&str, f64)> = (0..20)
            .filter_map(|k| set[k].map(|v| (NAMES[k], v)))
            .collect();
        let case = format!("trial {trial}: {pairs:?}");
        // Through `set_params` on a model at its defaults.
        let mut model = interpreted(&checked, &DEFAULTS);
        match (model.set_params(&pairs), broken.is_empty()) {
            (Ok(()), true) => {
                accepted += 1;
                model
                    .initial(0.0)
                    .unwrap_or_else(|e| panic!("{case}: admissible, but {e}"));
            }
            (Ok(()), false) => panic!("{case}: accepted, but it breaks {broken:?}"),
            (Err(e), false) => {
                refused += 1;
                assert_names_a_culprit(&e, &broken, &case);
                // The model keeps its defaults, and still starts.
                assert!(
                    model.initial(0.0).is_ok(),
                    "{case}: the refusal changed the model"
                );
            }
            (Err(e), true) => panic!("{case}: admissible, but refused: {e}"),
        }
        // Through `with_params`, which the generated `model(&Params)` uses: the integrator
        // does not start.
        let model = interpreted(&checked, &values);
        let started = Integrator::new(model, 0.0, Options::default());
        match (started, broken.is_empty()) {
            (Ok(_), true) => {}
            (Ok(_), false) => panic!("{case}: a run starts, but it breaks {broken:?}"),
            (Err(e), false) => {
                let text = e.to_string();
                assert!(
                    text.contains("(line ") && text.contains("depends on param"),
                    "{case}: {text}"
                );
            }
            (Err(e), true) => panic!("{case}: admissible, but {e}"),
        }
    }
    // The draw covers both sides well.
    assert!(
        refused > 60 && accepted > 60,
        "{refused} refused, {accepted} accepted"
    );
}

#[test]
fn no_inadmissible_value_reaches_a_run_through_the_command_line() {
    let dir = std::env::temp_dir().join(format!("mbd-cli-{}-admissible", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    let model: PathBuf = dir.join("admissible.mbd");
    std::fs::write(&model, MODEL).expect("the model is written");
    let mut random = Random(7);
    let (mut refused, mut accepted) = (0, 0);
    let mut trial = 0;
    while refused < 8 || accepted < 4 {
        trial += 1;
        assert!(trial < 200, "the draw should give both kinds quickly");
        let set = random.case();
        let broken = breaches(&values_of(&set));
        if (broken.is_empty() && accepted >= 4) || (!broken.is_empty() && refused >= 8) {
            continue;
        }
        let csv = format!("case{trial}.csv");
        let mut args: Vec<String> = [
            "simulate",
            "admissible.mbd",
            "--t-end",
            "1e-4",
            "--dt-out",
            "1e-4",
            "--out",
            &csv,
        ]
        .map(String::from)
        .to_vec();
        for k in 0..20 {
            if let Some(v) = set[k] {
                args.push("--set".into());
                args.push(format!("{}={v}", NAMES[k]));
            }
        }
        let out = Command::new(env!("CARGO_BIN_EXE_mbd"))
            .args(&args)
            .current_dir(&dir)
            .output()
            .expect("the mbd binary runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        let case = format!("mbd {}", args.join(" "));
        if broken.is_empty() {
            accepted += 1;
            assert_eq!(out.status.code(), Some(0), "{case}: {stderr}");
        } else {
            refused += 1;
            assert_eq!(out.status.code(), Some(1), "{case}: {stderr}");
            let blamed = broken
                .iter()
                .flatten()
                .any(|name| stderr.contains(&format!("error: --set {name}=")));
            assert!(
                blamed,
                "{case}: the error names none of {broken:?}: {stderr}"
            );
            assert!(stderr.contains("(line "), "{case}: {stderr}");
            assert!(!dir.join(&csv).exists(), "{case}: wrote a CSV");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
