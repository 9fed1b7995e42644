//! `mbd check` as a user runs it: exit codes, the summary line, rendered diagnostics.

use std::path::Path;
use std::process::Command;

fn mbd(args: &[&str]) -> (i32, String, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO_BIN_EXE_mbd"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("the mbd binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn reference_models_check_with_a_summary_line_each() {
    let (code, stdout, stderr) = mbd(&[
        "check",
        "generated/models/sdof_amb.mbd",
        "generated/models/rotating_cantilever.mbd",
        "generated/models/maglev_pump.mbd",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 3, "{stdout}");
    assert!(
        lines[0].starts_with(
            "generated/models/sdof_amb.mbd: model sdof_amb: 1 bodies, 0 beams, 1 bearings"
        ),
        "{stdout}"
    );
    assert!(lines[2].contains("19 bodies, 17 beams, 5 bearings, 10 transfer-function states, 19 constraints, 314 unknowns"), "{stdout}");
}

#[test]
fn a_file_with_several_mistakes_fails_with_each_located() {
    let (code, stdout, stderr) = mbd(&["check", "tests/fail/several_mistakes.mbd"]);
    assert_eq!(code, 1);
    assert!(stdout.is_empty(), "{stdout}");
    for at in [
        "several_mistakes.mbd:6:13",
        "several_mistakes.mbd:7:3",
        "several_mistakes.mbd:9:47",
        "several_mistakes.mbd:15:16",
    ] {
        assert!(stderr.contains(at), "{at} missing from:\n{stderr}");
    }
    assert!(
        stderr.contains("tests/fail/several_mistakes.mbd: 6 errors"),
        "{stderr}"
    );
    assert!(
        !stderr.contains('\u{1b}'),
        "no colour when stderr is not a terminal"
    );
}

#[test]
fn a_missing_file_is_an_error_not_a_panic() {
    let (code, _, stderr) = mbd(&["check", "no/such/file.mbd"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("cannot read no/such/file.mbd"), "{stderr}");
}

#[test]
fn no_file_is_a_usage_error() {
    let (code, _, stderr) = mbd(&["check"]);
    assert_eq!(code, 2, "clap's usage error");
    assert!(stderr.contains("FILES"), "{stderr}");
}
