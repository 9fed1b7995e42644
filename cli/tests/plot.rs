//! `mbd plot` as a user runs it: time histories and orbits written as SVG with a legend, and
//! clear errors for a missing file, an unknown column and a malformed row.

use std::path::Path;
use std::process::Command;

#[path = "common/scratch.rs"]
mod scratch;
use scratch::{Scratch, mbd};

/// A circle traced once: x = cos 2πt, y = sin 2πt, in the format `mbd simulate` writes.
fn circle() -> String {
    let mut text = String::from("t,gap_x,gap_y\n");
    for k in 0..=100 {
        let t = k as f64 / 100.0;
        let a = 2.0 * std::f64::consts::PI * t;
        text.push_str(&format!("{t:e},{:e},{:e}\n", a.cos(), a.sin()));
    }
    text
}

/// The texts of an SVG's `<text>` elements (plotters writes each on its own lines).
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|s| {
            let body = s.split_once('>')?.1;
            Some(body.split_once("</text>")?.0.trim().to_owned())
        })
        .collect()
}

#[test]
fn time_histories_are_drawn_with_a_legend_and_axis_labels() {
    let dir = Scratch::new("history");
    dir.write("run.csv", &circle());
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &["plot", "run.csv", "--y", "gap_x,gap_y", "-o", "run.svg"],
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("run.svg"), "{stdout}");
    let svg = dir.read("run.svg");
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
    let texts = texts(&svg);
    for wanted in ["run.csv", "t", "gap_x, gap_y", "gap_x", "gap_y", "0.5"] {
        assert!(
            texts.iter().any(|t| t == wanted),
            "`{wanted}` not among the SVG's texts {texts:?}"
        );
    }
    // Each series is one line of its own colour, plus its mark in the legend.
    for colour in ["#1F77B4", "#FF7F0E"] {
        let lines = svg
            .matches(&format!("stroke=\"{colour}\" stroke-width=\"2\""))
            .count();
        assert_eq!(lines, 2, "{colour}: a line and a legend mark");
    }
}

#[test]
fn an_orbit_puts_one_column_against_another() {
    let dir = Scratch::new("orbit");
    dir.write("run.csv", &circle());
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "plot",
            "run.csv",
            "--x",
            "gap_x",
            "--y",
            "gap_y",
            "-o",
            "orbit.svg",
            "--title",
            "orbit",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let texts = texts(&dir.read("orbit.svg"));
    for wanted in ["orbit", "gap_x", "gap_y"] {
        assert!(
            texts.iter().any(|t| t == wanted),
            "`{wanted}` not in {texts:?}"
        );
    }
    assert!(!texts.iter().any(|t| t == "t"), "no time axis: {texts:?}");
}

#[test]
fn an_unknown_column_lists_the_columns() {
    let dir = Scratch::new("column");
    dir.write("run.csv", &circle());
    let (code, _, stderr) = mbd(&dir.0, &["plot", "run.csv", "--y", "gap_z", "-o", "a.svg"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("no column `gap_z`; the columns are: t, gap_x, gap_y"),
        "{stderr}"
    );
    assert!(!dir.0.join("a.svg").exists());
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "plot", "run.csv", "--x", "time", "--y", "gap_x", "-o", "a.svg",
        ],
    );
    assert_eq!(code, 1);
    assert!(stderr.contains("no column `time`"), "{stderr}");
}

#[test]
fn a_malformed_row_is_reported_with_its_line() {
    let dir = Scratch::new("malformed");
    dir.write("run.csv", "t,x\n0,1\n0.1,2\n0.2,two\n");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "run.csv", "--y", "x", "-o", "a.svg"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("run.csv:4: `two` in column `x` is not a number"),
        "{stderr}"
    );
    dir.write("short.csv", "t,x\n0,1\n0.1\n");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "short.csv", "--y", "x", "-o", "a.svg"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("short.csv:3: expected 2 fields (as in the header), found 1"),
        "{stderr}"
    );
}

#[test]
fn a_missing_file_is_named() {
    let dir = Scratch::new("missing");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "nowhere.csv", "--y", "x", "-o", "a.svg"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("cannot read nowhere.csv"), "{stderr}");
}

#[test]
fn nan_rows_from_a_failed_run_do_not_break_the_plot() {
    let dir = Scratch::new("nan");
    dir.write("run.csv", "t,x\n0,1\n1,NaN\n2,3\n3,inf\n");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "run.csv", "--y", "x", "-o", "a.svg"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(dir.read("a.svg").contains("<svg"));
    dir.write("none.csv", "t,x\n0,NaN\n");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "none.csv", "--y", "x", "-o", "a.svg"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("nothing to plot"), "{stderr}");
}

#[test]
fn panels_give_each_column_its_own_axes() {
    // gap_x spans ±1, a column of micrometres beside it would be a flat line on shared axes.
    let dir = Scratch::new("panels");
    let mut text = String::from("t,big,small\n");
    for k in 0..=10 {
        text.push_str(&format!("{k},{},{:e}\n", 100 * k, 1e-6 * k as f64));
    }
    dir.write("run.csv", &text);
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "plot",
            "run.csv",
            "--y",
            "big,small",
            "--panels",
            "-o",
            "p.svg",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let texts = texts(&dir.read("p.svg"));
    // Each panel has its own vertical axis label and the tick labels of its own scale.
    for wanted in ["big", "small", "1000", "1e-5"] {
        assert!(
            texts.iter().any(|t| t == wanted),
            "`{wanted}` not in {texts:?}"
        );
    }
    assert_eq!(texts.iter().filter(|t| *t == "t").count(), 2, "{texts:?}");
}

/// `mbd simulate` writes the outputs' units beside its CSV, from the model's description
/// (`sdof_amb`: the gap in m, the control current in A, the bearing force in N), and `mbd plot`
/// labels its axes with them; a units file whose header is not the CSV's is ignored.
#[test]
fn units_from_the_model_label_the_axes() {
    let dir = Scratch::new("units");
    let (code, _, stderr) = mbd(
        &dir.0,
        &[
            "simulate", "sdof_amb", "--t-end", "0.01", "--out", "run.csv",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(dir.read("run.units.csv"), "t,x,ic,f\ns,m,A,N\n");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "run.csv", "--y", "x,ic", "-o", "run.svg"]);
    assert_eq!(code, 0, "{stderr}");
    let labels = texts(&dir.read("run.svg"));
    assert!(labels.iter().any(|t| t == "t [s]"), "{labels:?}");
    assert!(labels.iter().any(|t| t == "x [m], ic [A]"), "{labels:?}");
    dir.write("run.units.csv", "t,x\ns,m\n");
    let (code, _, stderr) = mbd(&dir.0, &["plot", "run.csv", "--y", "x", "-o", "bare.svg"]);
    assert_eq!(code, 0, "{stderr}");
    let labels = texts(&dir.read("bare.svg"));
    assert!(
        labels.iter().any(|t| t == "x") && !labels.iter().any(|t| t == "t [s]"),
        "{labels:?}"
    );
}

/// A figure that cannot be drawn (no finite value to plot) leaves no file behind, not even a
/// temporary one (the commit before left half an SVG); a drawn one appears whole.
#[test]
fn a_failed_figure_leaves_no_file_behind() {
    let dir = Scratch::new("no-half-figure");
    std::fs::write(dir.0.join("nan.csv"), "t,x\n0,NaN\n1,NaN\n").unwrap();
    let (code, _, stderr) = mbd(
        &dir.0,
        &["plot", "nan.csv", "--y", "x", "--output", "nan.svg"],
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("nothing to plot"), "{stderr}");
    let names = |dir: &Path| -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    assert_eq!(names(&dir.0), ["nan.csv"]);
    std::fs::write(dir.0.join("ok.csv"), "t,x\n0,1\n1,2\n").unwrap();
    let (code, _, stderr) = mbd(
        &dir.0,
        &["plot", "ok.csv", "--y", "x", "--output", "nan.svg"],
    );
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(names(&dir.0), ["nan.csv", "nan.svg", "ok.csv"]);
    assert!(
        std::fs::read_to_string(dir.0.join("nan.svg"))
            .unwrap()
            .ends_with("</svg>\n")
    );
}

/// Extreme and degenerate data, each drawn or refused with a reason within seconds, never a
/// panic or a hang (the commit before hung on ±1e308 values and panicked on ±1e308 times):
/// values near ±f64::MAX on either axis, infinities among finite values, one row, a flat
/// column, subnormal values and times, an orbit whose x does not move.
#[test]
fn extreme_and_degenerate_ranges_are_drawn_or_refused_clearly() {
    let dir = Scratch::new("extreme");
    let cases: &[(&str, &str, &[&str], bool)] = &[
        ("huge values", "t,x\n0,1e308\n1,-1e308\n", &[], false),
        ("huge times", "t,x\n1e308,1\n-1e308,2\n", &[], false),
        ("large values", "t,x\n0,8e307\n1,-8e307\n", &[], true),
        ("an infinity", "t,x\n0,inf\n1,2\n2,-inf\n3,1\n", &[], true),
        ("one row", "t,x\n0,1\n", &[], true),
        ("a flat column", "t,x\n0,5\n1,5\n", &[], true),
        ("subnormal values", "t,x\n0,1e-320\n1,2e-320\n", &[], true),
        ("subnormal times", "t,x\n1e-310,1\n2e-310,2\n", &[], true),
        ("a still orbit", "a,x\n0,1\n0,2\n", &["--x", "a"], true),
    ];
    for (k, (what, csv, extra, drawn)) in cases.iter().enumerate() {
        let (data, svg) = (format!("case{k}.csv"), format!("case{k}.svg"));
        dir.write(&data, csv);
        let mut child = Command::new(env!("CARGO_BIN_EXE_mbd"))
            .args(["plot", &data, "--y", "x", "--output", &svg])
            .args(*extra)
            .current_dir(&dir.0)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("mbd runs");
        let started = std::time::Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().expect("mbd is waited for") {
                break status;
            }
            if started.elapsed() > std::time::Duration::from_secs(60) {
                let _ = child.kill();
                panic!("{what}: mbd plot hangs");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        if *drawn {
            assert_eq!(status.code(), Some(0), "{what}: {stderr}");
            assert!(dir.read(&svg).ends_with("</svg>\n"), "{what}: no whole SVG");
        } else {
            assert_eq!(status.code(), Some(1), "{what}: {stderr}");
            assert!(
                stderr.contains("more than an axis can hold"),
                "{what}: {stderr}"
            );
            assert!(
                !dir.0.join(&svg).exists(),
                "{what}: a figure was left behind"
            );
        }
    }
}
