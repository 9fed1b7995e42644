//! `mbd study sdof` (paper III.B, Table 1, Eq. 14, 21, Fig. 10; issue 6 item 2): the compiled
//! state-space PID model matches the exact LTI response of the same loop, the equivalent
//! spring-damper model does not, the equivalent coefficients are Eq. 14's, and the files are
//! written. The exact responses are the independent Python references in `tests/reference/`
//! (sdof_amb.py, README.md there), read here from the repository at run time.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use mbd_cli::studies::sdof::{self, SdofReport};

/// The study, run once for all tests into a fresh directory under cargo's scratch directory
/// for integration tests (the tests read its files; the next run replaces it).
fn study() -> &'static (PathBuf, SdofReport) {
    static STUDY: OnceLock<(PathBuf, SdofReport)> = OnceLock::new();
    STUDY.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("study_sdof");
        let _ = std::fs::remove_dir_all(&dir);
        let report = sdof::run(&dir).unwrap_or_else(|e| panic!("the study fails: {e}"));
        (dir, report)
    })
}

/// A reference CSV of `tests/reference/`: the header and the rows, `#` comments skipped.
fn read_reference(name: &str) -> (String, Vec<Vec<f64>>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/reference")
        .join(name);
    read_csv(&path)
}

/// A CSV file: the header line and the rows of numbers.
fn read_csv(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().expect("a header line").to_owned();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    (header, rows)
}

/// Column `i` of the rows.
fn col(rows: &[Vec<f64>], i: usize) -> Vec<f64> {
    rows.iter().map(|r| r[i]).collect()
}

fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Issue 6: "the model matches the exact reference to 1e-3 of the peak". Recomputed here from
/// the CSV the study wrote and the reference file in the repository, so the check does not
/// rest on the study's own arithmetic.
#[test]
fn the_state_space_model_matches_the_exact_response_to_1e_3_of_the_peak() {
    let (dir, report) = study();
    let (_, exact) = read_reference("sdof_amb_response.csv");
    let (_, model) = read_csv(&dir.join(sdof::STATE_SPACE_CSV));
    // 0 … 0.2 s every 1e-4 s: 2001 rows, at the reference's times.
    assert_eq!(model.len(), 2001);
    assert_eq!(exact.len(), 2001);
    assert!(max_diff(&col(&model, 0), &col(&exact, 0)) < 1e-12);
    let x_exact = col(&exact, 1);
    // sdof_amb.toml: peak_x_exact = 6.0443076077111425e-05 m.
    assert!((peak(&x_exact) - 6.0443076077111425e-05).abs() < 1e-15);
    let relative = max_diff(&col(&model, 1), &x_exact) / peak(&x_exact);
    assert!(
        relative < 1e-3,
        "max |x_model - x_exact| is {relative:e} of the peak"
    );
    assert!((report.model_relative() - relative).abs() <= 1e-12);
    // The bearing's current and force columns follow the same loop: ic = Aa Gc As x and
    // F_b = kx x - ki ic (reference columns 3 and 4), to the same relative accuracy.
    for (i, name) in [(2, "ic"), (3, "f")] {
        let e = col(&exact, i + 1);
        let r = max_diff(&col(&model, i), &e) / peak(&e);
        assert!(r < 1e-3, "{name}: max difference {r:e} of its peak");
    }
}

/// The paper's point (III.B, Fig. 10): the equivalent spring-damper model differs visibly.
/// tests/reference/sdof_amb.toml: max |x_eq − x_exact| = 1.6259e-5 m at t = 0.0812 s, 26.9% of
/// the exact peak; more than 10% is the claim, and the interpreted equivalent model must
/// reproduce the reference's own figure.
#[test]
fn the_equivalent_model_differs_from_the_exact_response_by_more_than_10_percent() {
    let (dir, report) = study();
    let (_, exact) = read_reference("sdof_amb_response.csv");
    let (_, equivalent) = read_csv(&dir.join(sdof::EQUIVALENT_CSV));
    let x_exact = col(&exact, 1);
    let relative = max_diff(&col(&equivalent, 1), &x_exact) / peak(&x_exact);
    assert!(
        relative > 0.10,
        "the equivalent model is only {relative:e} of the peak away"
    );
    // relative_difference = 0.26898961880089184 in sdof_amb.toml, to the integration error.
    assert!((relative - 0.26898961880089184).abs() < 1e-4, "{relative}");
    assert!((report.equivalent_relative() - relative).abs() <= 1e-12);
    assert!((report.equivalent_difference.1 - 0.0812).abs() < 1e-9);
}

/// The interpreted equivalent model (a bushing of k_b, c_b) solves m ẍ + c_b ẋ + k_b x = f:
/// against the exact solution of that equation (tests/reference/sdof_amb_equivalent.csv), the
/// bushing's sign convention and the integration are right to 1e-3 of the peak.
#[test]
fn the_equivalent_model_solves_the_spring_damper_equation() {
    let (dir, _) = study();
    let (_, reference) = read_reference("sdof_amb_equivalent.csv");
    let (_, equivalent) = read_csv(&dir.join(sdof::EQUIVALENT_CSV));
    let x_ref = col(&reference, 1);
    // sdof_amb.toml: peak_x_equivalent = 4.460168928118288e-05 m.
    assert!((peak(&x_ref) - 4.460168928118288e-05).abs() < 1e-15);
    for (i, name) in [(1, "x"), (2, "xdot")] {
        let r = col(&reference, i);
        let d = max_diff(&col(&equivalent, i), &r) / peak(&r);
        assert!(d < 1e-3, "{name}: max difference {d:e} of its peak");
    }
}

/// Eq. 14 at ω = 2π·50 rad/s with Table 1: k_b = ki As Aa (Kp + Ki/(1+Ti²ω²) +
/// Kd Td ω²/(1+Td²ω²)) − kx = 5.7725e6 N/m and c_b = ki As Aa (Kd/(1+Td²ω²) −
/// Ki Ti/(1+Ti²ω²)) = 1.3578e4 N s/m (sdof_amb.toml: 5772526.9185048165, 13578.443541881908;
/// the paper prints 5.779e6 and 1.359e4, which follow from As = 1e5/3).
#[test]
fn the_equivalent_coefficients_are_eq_14_at_50_hz() {
    let (_, report) = study();
    let four_digits = |x: f64| format!("{x:.4e}");
    assert_eq!(four_digits(report.stiffness), "5.7725e6");
    assert_eq!(four_digits(report.damping), "1.3578e4");
    assert!((report.stiffness / 5772526.9185048165 - 1.0).abs() < 1e-12);
    assert!((report.damping / 13578.443541881908 - 1.0).abs() < 1e-12);
}

/// The files: the two CSVs with `t` and the models' outputs, the equivalent model's text, the
/// figure as SVG with its three series.
#[test]
fn the_study_writes_its_csv_files_model_and_figure() {
    let (dir, report) = study();
    let (header, _) = read_csv(&dir.join(sdof::STATE_SPACE_CSV));
    // generated/models/sdof_amb.mbd: output x = gap(amb), ic = current(amb), f = force(amb).
    assert_eq!(header, "t,x,ic,f");
    let (header, _) = read_csv(&dir.join(sdof::EQUIVALENT_CSV));
    assert_eq!(header, "t,x,xdot");
    let mbd = std::fs::read_to_string(dir.join(sdof::EQUIVALENT_MBD)).expect("the model text");
    assert!(mbd.contains("mount bearing = bushing(rotor, ground)"));
    let svg = std::fs::read_to_string(dir.join(sdof::FIGURE_SVG)).expect("the figure");
    assert!(svg.starts_with("<svg"));
    assert!(svg.contains("state-space PID model"));
    assert!(svg.contains("equivalent k_b"));
    assert!(svg.contains("exact LTI response"));
    for name in [
        sdof::STATE_SPACE_CSV,
        sdof::EQUIVALENT_CSV,
        sdof::EQUIVALENT_MBD,
        sdof::FIGURE_SVG,
    ] {
        assert!(
            report.files.contains(&dir.join(name)),
            "{name} is not in the report's files"
        );
    }
}

/// An output directory that cannot be created is an error, not a panic.
#[test]
fn an_unusable_output_directory_is_reported() {
    let file = Path::new(env!("CARGO_TARGET_TMPDIR")).join("study_sdof_not_a_directory");
    std::fs::write(&file, "not a directory").expect("a file");
    let result = sdof::run(&file.join("out"));
    let _ = std::fs::remove_file(&file);
    assert!(result.is_err_and(|e| e.contains("cannot create")));
}
