//! The diagnostics corpus: every `tests/fail/*.mbd` is rejected with exactly the rendered
//! diagnostics in its `.stderr` file, and every diagnostic code is exercised by some file.

use std::collections::BTreeSet;

use mbd_tests::{check_file, compare_or_bless, mbd_files, relative};

#[test]
fn every_fail_file_is_rejected_with_its_snapshot() {
    let files = mbd_files("tests/fail");
    assert!(files.len() >= 30, "the corpus has {} files", files.len());
    let mut problems = Vec::new();
    for path in &files {
        let (ok, rendered, diagnostics) = check_file(path);
        if ok || !diagnostics.iter().any(|d| d.is_error()) {
            problems.push(format!("{} was accepted", relative(path)));
            continue;
        }
        if let Err(e) = compare_or_bless(&path.with_extension("stderr"), &rendered) {
            problems.push(e);
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n\n"));
}

#[test]
fn every_diagnostic_code_is_exercised_by_the_corpus() {
    let mut seen = BTreeSet::new();
    for path in mbd_files("tests/fail") {
        for d in check_file(&path).2 {
            seen.insert(d.code.id);
        }
    }
    let missing: Vec<String> = mbd_compiler::diagnostics::all_codes()
        .filter(|c| !seen.contains(c.id))
        .map(|c| format!("{} {}", c.id, c.title))
        .collect();
    assert!(
        missing.is_empty(),
        "no fail/ file produces: {}",
        missing.join(", ")
    );
}

#[test]
fn a_file_with_several_mistakes_reports_each_with_its_position() {
    let path = mbd_tests::repo_root().join("tests/fail/several_mistakes.mbd");
    let (ok, rendered, diagnostics) = check_file(&path);
    assert!(!ok);
    // Expected, one per mistake (line:col of the primary span):
    //  3:7  W0001 `spare` never used        6:13 E0403 diag(1, 1, 5)
    //  7:3  E0301 posiion                   9:47 E0409 zero joint axis
    // 10:15 E0407 1 + 0.001*s improper     11:1  E0302 kx missing (the bearing's item)
    // 15:16 E0103 amb2 unknown
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let found: Vec<(usize, usize, &str)> = diagnostics
        .iter()
        .map(|d| {
            let (l, c) = mbd_dsl::line_col(&text, d.span().start);
            (l, c, d.code.id)
        })
        .collect();
    for want in [
        (3, 7, "W0001"),
        (6, 13, "E0403"),
        (7, 3, "E0301"),
        (9, 47, "E0409"),
        (10, 15, "E0407"),
        (15, 16, "E0103"),
    ] {
        assert!(
            found.contains(&want),
            "{want:?} not in {found:?}\n{rendered}"
        );
    }
    assert!(
        found.iter().any(|&(l, _, c)| l == 11 && c == "E0302"),
        "{found:?}"
    );
    for (l, c, _) in &found {
        assert!(
            rendered.contains(&format!("several_mistakes.mbd:{l}:{c}")),
            "{l}:{c} not rendered:\n{rendered}"
        );
    }
}
