//! Signals through the whole pipeline: a frame driven by a recorded motion moves with the
//! record's interpolated accelerations, which for a sampled smooth motion approach the
//! motion's own (the cubic spline's s̈ error is O(h²)); a load that reads a harmonic signal
//! forces a base-excited oscillator exactly as the closed form says; a sea state's params
//! are set at run time and refused by the model's rules; a bad record is a located error.

use std::f64::consts::PI;

use mbd_runtime::{Integrator, Method, Model, Options, Solution};

type Interpreter = mbd_runtime::Assembled<mbd_compiler::interp::Tapes>;

/// The model `text`, written as `name` in `dir` (which holds its record files), interpreted.
fn interpreter(dir: &std::path::Path, text: &str) -> Interpreter {
    let source = mbd_compiler::Source::new(dir.join("model.mbd").display().to_string(), text);
    let checked = mbd_compiler::check_source(&source)
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&checked).unwrap_or_else(|e| panic!("{e}"));
    mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}"))
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mbd-signals-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A ship's heave and roll, recorded every `h` seconds: heave = H sin(ω t), roll =
/// Φ sin(ω t + 0.3).
const H: f64 = 1.5;
const PHI: f64 = 0.2;
const OMEGA: f64 = 2.0 * PI / 8.0;

fn heave(t: f64) -> [f64; 3] {
    let (s, c) = (OMEGA * t).sin_cos();
    [H * s, H * OMEGA * c, -H * OMEGA * OMEGA * s]
}

fn roll(t: f64) -> [f64; 3] {
    let (s, c) = (OMEGA * t + 0.3).sin_cos();
    [PHI * s, PHI * OMEGA * c, -PHI * OMEGA * OMEGA * s]
}

#[test]
fn a_frame_driven_by_a_record_moves_with_the_records_accelerations() {
    let dir = temp_dir("record");
    let h = 0.25;
    let mut csv = String::from("t,surge,sway,heave,roll,pitch,yaw\n");
    for k in 0..=400 {
        let t = k as f64 * h;
        csv += &format!("{t},0,0,{},{},0,0\n", heave(t)[0], roll(t)[0]);
    }
    std::fs::write(dir.join("voyage.csv"), csv).unwrap();
    let model = interpreter(
        &dir,
        r#"model voyage
signal heave = record { file = "voyage.csv", column = "heave" }
signal roll = record { file = "voyage.csv", column = "roll", offset = 2 }
frame ship {
  origin = [0, 0, heave]
  orientation = rot_x(roll)
}
"#,
    );
    // The spline's error bounds (Hall and Meyer 1976, for a complete spline; not-a-knot ends
    // are as good away from the first and last intervals): |s − f| ≤ 5/384 h⁴ ‖f⁗‖,
    // |s′ − f′| ≤ 1/24 h³ ‖f⁗‖, |s″ − f″| ≤ 3/8 h² ‖f⁗‖, with ‖f⁗‖ = H ω⁴ for the heave.
    let f4 = H * OMEGA.powi(4);
    let bounds = [5.0 / 384.0 * h.powi(4), h.powi(3) / 24.0, 3.0 / 8.0 * h * h].map(|b| b * f4);
    let mut worst = [0.0f64; 3];
    let mut motion = vec![0.0; 21 * 2];
    for k in 0..500 {
        // Off the knots, inside the record (the roll is played 2 s ahead).
        let t = 2.0 + k as f64 * 0.1537;
        model.frame_motion(t, &mut motion);
        let ship = &motion[21..];
        let z = [ship[2], ship[7 + 2], ship[14 + 2]];
        for (i, (got, want)) in z.iter().zip(heave(t)).enumerate() {
            worst[i] = worst[i].max((got - want).abs() / bounds[i]);
        }
        // rot_x(φ): λ = [cos φ/2, sin φ/2, 0, 0]; λ̈₁ = ½ cos(φ/2) φ̈ − ¼ sin(φ/2) φ̇².
        let [phi, dphi, ddphi] = roll(t + 2.0);
        let (s, c) = (phi / 2.0).sin_cos();
        let want = [s, 0.5 * c * dphi, 0.5 * c * ddphi - 0.25 * s * dphi * dphi];
        // λ₁'s errors are at most the roll's own bounds: each of λ₁, λ̇₁, λ̈₁ is ½ cos(φ/2)
        // times φ's, φ̇'s, φ̈'s error plus terms of higher order in them.
        let got = [ship[4], ship[7 + 4], ship[14 + 4]];
        for (i, (got, want)) in got.iter().zip(want).enumerate() {
            let bound = bounds[i] * PHI / H;
            assert!(
                (got - want).abs() <= bound,
                "{t}: λ₁ order {i}: {got} against {want}"
            );
        }
    }
    assert!(
        worst.iter().all(|w| *w <= 1.0),
        "errors over their bounds: {worst:?}"
    );
    // The bounds are tight within a few times, so the test would see a first-order error.
    assert!(worst[2] > 0.05, "{worst:?}");
    // Past the record's end the frame's motion is not a number, and a run there fails.
    model.frame_motion(100.5, &mut motion);
    assert!(motion[21 + 2].is_nan());
}

#[test]
fn a_load_reading_a_harmonic_signal_forces_a_base_excited_oscillator() {
    // m z̈ = −k (z − x_b), x_b = A sin(ω t) from rest: z = A ωₙ²/(ωₙ² − ω²) (sin ω t −
    // (ω/ωₙ) sin ωₙ t).
    let (m, k, a, f): (f64, f64, f64, f64) = (2.0, 800.0, 0.01, 1.3);
    let text = format!(
        "model base
gravity [0, 0, 0]
signal base = harmonic {{ amplitude = {a}, frequency = {f} }}
body b {{ mass = {m}, inertia = diag(1, 1, 1) }}
force spring on b = [0, 0, -{k}*(position(b).z - base)]
output z = position(b).z
"
    );
    let dir = temp_dir("harmonic");
    let model = interpreter(&dir, &text);
    let mut options = Options::with_tolerances(1e-10, 1e-12);
    options.method = Method::Bdf(Default::default());
    let mut run = Integrator::new(model, 0.0, options).unwrap();
    let times: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    let mut sol = Solution::new();
    run.run(&times, &mut sol, None).unwrap();
    let (wn, w) = ((k / m).sqrt(), 2.0 * PI * f);
    for (t, out) in sol.t.iter().zip(&sol.outputs) {
        let want = a * wn * wn / (wn * wn - w * w) * ((w * t).sin() - w / wn * (wn * t).sin());
        assert!(
            (out[0] - want).abs() < 1e-7 * a,
            "{t}: {} against {want}",
            out[0]
        );
    }
}

#[test]
fn a_sea_states_params_are_set_at_run_time_within_its_rules() {
    let dir = temp_dir("sea");
    let mut model = interpreter(
        &dir,
        "model sea
param hs = 2
param tp = 9
param seed = 7
signal sea_roll = jonswap { significant_amplitude = hs/10, peak_period = tp, seed = seed }
frame deck { orientation = rot_x(sea_roll) }
",
    );
    let roll_at = |model: &Interpreter, t: f64| {
        let mut motion = vec![0.0; 42];
        model.frame_motion(t, &mut motion);
        2.0 * motion[21 + 4].asin()
    };
    let first = roll_at(&model, 100.0);
    model.set_params(&[("seed", 8.0)]).unwrap();
    let other = roll_at(&model, 100.0);
    assert!(first.is_finite() && other.is_finite() && first != other);
    model.set_params(&[("seed", 7.0)]).unwrap();
    assert_eq!(
        roll_at(&model, 100.0),
        first,
        "the same seed gives the same sea"
    );
    let refused = model.set_params(&[("seed", 1.5)]).unwrap_err().to_string();
    assert!(
        refused.contains("`seed` must be a whole number") && refused.contains("signal `sea_roll`"),
        "{refused}"
    );
    let refused = model.set_params(&[("tp", -1.0)]).unwrap_err().to_string();
    assert!(
        refused.contains("`peak_period` must be positive"),
        "{refused}"
    );
    // A band's one end set by a param is held against the other's default.
    let mut model = interpreter(
        &dir,
        "model band
param lo = 0.6
signal sea = jonswap { significant_amplitude = 1, peak_period = 8, band_low = lo }
frame deck { origin = [0, 0, sea] }
",
    );
    let refused = model.set_params(&[("lo", 4.0)]).unwrap_err().to_string();
    assert!(
        refused.contains("`band_low` = 4 must be less than `band_high` = 3"),
        "{refused}"
    );
}

#[test]
fn a_bad_record_is_a_located_error() {
    let dir = temp_dir("bad");
    std::fs::write(dir.join("short.csv"), "t,x\n0,1\n1,2\n2,3\n").unwrap();
    std::fs::write(dir.join("ok.csv"), "t,x\n0,1\n1,2\n2,3\n3,4\n").unwrap();
    let check = |text: &str| {
        let source = mbd_compiler::Source::new(dir.join("m.mbd").display().to_string(), text);
        let failed = mbd_compiler::check_source(&source).unwrap_err();
        failed.render(mbd_compiler::Style::Plain)
    };
    let short = check("model m\nsignal sig = record { file = \"short.csv\", column = \"x\" }\n");
    assert!(
        short.contains("E0420") && short.contains("3 rows"),
        "{short}"
    );
    let missing =
        check("model m\nsignal sig = record { file = \"nowhere.csv\", column = \"x\" }\n");
    assert!(
        missing.contains("cannot read the record `nowhere.csv`"),
        "{missing}"
    );
    let column = check("model m\nsignal sig = record { file = \"ok.csv\", column = \"roll\" }\n");
    assert!(
        column.contains("no column `roll`") && column.contains("t, x"),
        "{column}"
    );
    let field =
        check("model m\nsignal sig = harmonic { amplitude = 1, frequency = 1, seed = 2 }\n");
    assert!(
        field.contains("a `harmonic` signal takes no `seed`"),
        "{field}"
    );
    let kind = check("model m\nsignal sig = jonswop { peak_period = 1 }\n");
    assert!(kind.contains("did you mean `jonswap`?"), "{kind}");
    let band = check(
        "model m\nsignal sig = jonswap { significant_amplitude = 1, peak_period = 1, band_low = 4 }\n",
    );
    assert!(
        band.contains("E0419") && band.contains("`band_low` = 4 must be less than `band_high` = 3"),
        "{band}"
    );
    let required = check("model m\nsignal sig = jonswap { peak_period = 1 }\n");
    assert!(
        required.contains("needs `significant_amplitude`"),
        "{required}"
    );
    // A signal varies in time: a param field cannot read it.
    let var = check(
        "model m\nsignal sig = harmonic { amplitude = 1, frequency = 1 }\nbody b { mass = 1 + sig, inertia = diag(1, 1, 1) }\n",
    );
    assert!(var.contains("E0202"), "{var}");
}

#[test]
fn a_run_past_its_records_end_stops_naming_the_signal() {
    let dir = temp_dir("past");
    let csv: String = std::iter::once("t,heave\n".to_string())
        .chain((0..=20).map(|k| format!("{},{}\n", k as f64 * 0.1, 0.01 * (k as f64).sin())))
        .collect();
    std::fs::write(dir.join("short.csv"), csv).unwrap();
    let model = interpreter(
        &dir,
        r#"model past
gravity [0, 0, 0]
signal heave = record { file = "short.csv", column = "heave" }
body b { mass = 1, inertia = diag(1, 1, 1) }
force spring on b = [0, 0, -100*(position(b).z - heave)]
"#,
    );
    let mut run = Integrator::new(model, 0.0, Options::with_tolerances(1e-8, 1e-10)).unwrap();
    let mut sol = Solution::new();
    let error = run
        .run(&[0.0, 1.0, 3.0], &mut sol, None)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("signal `heave` (line 3): t = ")
            && error.contains("is outside its record, which covers t = 0 … 2 s"),
        "{error}"
    );
    // The rows before the record's end are kept.
    assert_eq!(sol.t[..2], [0.0, 1.0]);
}
