//! Every model in the repository checks, and the pretty printer round-trips every file that
//! parses: `parse(print(parse(text))) == parse(text)`, and printing is idempotent.

use mbd_tests::{check_file, mbd_files, relative, repo_root};

/// The models that must check: the reference models, the textbook rotors and the `pass/`
/// corpus.
fn passing_models() -> Vec<std::path::PathBuf> {
    let mut files = mbd_files("generated/models");
    files.extend(mbd_files("tests/rotors"));
    files.extend(mbd_files("tests/pass"));
    files
}

#[test]
fn reference_and_pass_models_check_without_errors() {
    let files = passing_models();
    assert!(files.len() >= 4);
    for path in files {
        let (ok, rendered, _) = check_file(&path);
        assert!(ok, "{} does not check:\n{rendered}", relative(&path));
    }
}

#[test]
fn reference_models_have_the_expected_size() {
    // Counts derived by hand from the files:
    // sdof_amb: 1 body (14 unknowns), constraints 1 (quaternion) + 5 (prismatic) = 6 (12
    //   unknowns: mu and eta), the PID's 2 states and the bearing's control signal -> 29.
    // rotating_cantilever: 21 nodes (20 elements), 21 + 6 (fixed clamp) = 27 constraints
    //   -> 21*14 + 27*2 = 348.
    // maglev_pump: 18 nodes + casing = 19 bodies, 17 elements, 19 constraints (no joints),
    //   5 bearings with 2 PID states, a control signal and the hold of its command after a
    //   power loss each, 3 touchdown bearings with a race each -> 19*14 + 19*2 + 20 + 3 = 327.
    let expect = [
        (
            "sdof_amb",
            "1 bodies, 0 beams, 1 bearings, 2 transfer-function states, 6 constraints, 29 unknowns",
        ),
        (
            "rotating_cantilever",
            "21 bodies, 20 beams, 0 bearings, 0 transfer-function states, 27 constraints, 348 unknowns",
        ),
        (
            "maglev_pump",
            "19 bodies, 17 beams, 5 bearings, 10 transfer-function states, 19 constraints, 327 unknowns",
        ),
    ];
    for (name, summary) in expect {
        let path = repo_root().join(format!("generated/models/{name}.mbd"));
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let model = mbd_compiler::check_source(&mbd_compiler::Source::new(name, text));
        let model = model.unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
        assert_eq!(model.summary.to_string(), summary, "{name}");
    }
}

#[test]
fn pretty_printer_round_trips_every_model_in_the_repository() {
    let mut files = passing_models();
    files.extend(mbd_files("tests/fail"));
    let mut texts: Vec<(String, String)> = files
        .iter()
        .map(|p| (relative(p), std::fs::read_to_string(p).unwrap_or_default()))
        .collect();
    let doc = std::fs::read_to_string(repo_root().join("docs/language.md")).unwrap_or_default();
    texts.extend(
        mbd_tests::examples(&doc)
            .into_iter()
            .map(|(_, text, line)| (format!("docs/language.md:{line}"), text)),
    );
    let mut checked = 0;
    for (path, text) in texts {
        let first = mbd_dsl::parse(&text);
        if !first.diagnostics.is_empty() {
            continue; // files with syntax errors have no complete tree to print
        }
        let printed = mbd_dsl::print_file(&first.file);
        let second = mbd_dsl::parse(&printed);
        assert!(
            second.diagnostics.is_empty(),
            "{}: the printed text does not parse:\n{printed}",
            &path
        );
        assert_eq!(
            first.file, second.file,
            "{}: the tree changed through printing:\n{printed}",
            &path
        );
        assert_eq!(
            mbd_dsl::print_file(&second.file),
            printed,
            "{}: printing is not idempotent",
            &path
        );
        checked += 1;
    }
    assert!(checked >= 50, "only {checked} files round-tripped");
}

#[test]
fn spans_point_at_the_source_text() {
    // Spans take no part in equality, so check them directly: every item's keyword span
    // covers its keyword, and every name's span its text.
    for path in passing_models() {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        for item in mbd_dsl::parse(&text).file.items {
            assert_eq!(
                &text[item.keyword_span.range()],
                item.kind.keyword(),
                "{}",
                relative(&path)
            );
            if let Some(name) = item.name {
                assert_eq!(&text[name.span.range()], name.text, "{}", relative(&path));
            }
        }
    }
}

/// Regression: the checker merged the denominators of `1/(1 + Ti*s) + 1/(1 + Td*s)` because
/// they were equal at the params' defaults, and counted one state where the realisation has two.
#[test]
fn equal_default_denominators_of_different_params_are_two_states() {
    let text = "model lags
param Ti = 1
param Td = 1
transfer two_lags = 1/(1 + Ti*s) + 1/(1 + Td*s)
transfer one_lag = 1/(1 + 2*s) + 3/(1 + 2*s)
body b { mass = 1, inertia = diag(1, 1, 1) }
joint slide = prismatic(ground, b, axis = [1, 0, 0])
bearing a1 = magnetic(b, ground, axis = [1, 0, 0]) { controller = two_lags, ki = 1, kx = 1 }
bearing a2 = magnetic(b, ground @ [0, 0, 1], axis = [1, 0, 0]) { controller = one_lag, ki = 1, kx = 1 }
";
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new("lags.mbd", text));
    let model = model.unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    // two_lags: denominators (1 + Ti s)(1 + Td s), 2 states; one_lag: constant (1 + 2s) shared, 1.
    assert_eq!(
        model.bearings.iter().map(|b| b.states).collect::<Vec<_>>(),
        [2, 1]
    );
}
