//! The language reference (`docs/language.md`) and the compiler agree: its examples check (or
//! fail with the code they say), and it documents every item, field, function and code.

use mbd_dsl::ast::ItemKind;
use mbd_tests::{examples, repo_root};

fn reference() -> String {
    std::fs::read_to_string(repo_root().join("docs/language.md")).unwrap_or_default()
}

#[test]
fn every_example_checks_or_fails_as_it_says() {
    let doc = reference();
    let blocks = examples(&doc);
    assert!(blocks.len() >= 10, "found {} examples", blocks.len());
    for (info, text, line) in blocks {
        let name = format!("docs/language.md:{line}");
        let result = mbd_compiler::check_source(&mbd_compiler::Source::new(&name, text));
        match info.strip_prefix("fail") {
            None => {
                if let Err(failed) = result {
                    panic!(
                        "the example at {name} does not check:\n{}",
                        failed.render(mbd_compiler::Style::Plain)
                    );
                }
            }
            Some(code) => {
                let code = code.trim();
                let failed = result
                    .err()
                    .unwrap_or_else(|| panic!("the example at {name} should fail with {code}"));
                assert!(
                    failed
                        .diagnostics
                        .iter()
                        .any(|d| d.is_error() && d.code.id == code),
                    "the example at {name} should fail with {code}:\n{}",
                    failed.render(mbd_compiler::Style::Plain)
                );
            }
        }
    }
}

#[test]
fn every_item_field_function_and_code_is_documented() {
    let doc = reference();
    let mut missing = Vec::new();
    for kind in ItemKind::ALL {
        if !doc.contains(&format!("### `{}", kind.keyword())) {
            missing.push(format!("item `{}`", kind.keyword()));
        }
        for field in mbd_compiler::check::fields_of(kind) {
            if !doc.contains(&format!("`{}`", field.name)) {
                missing.push(format!("field `{}` of {}", field.name, kind.keyword()));
            }
        }
    }
    for field in mbd_compiler::check::SECTION
        .iter()
        .chain(mbd_compiler::check::DISK)
    {
        if !doc.contains(&format!("`{}`", field.name)) {
            missing.push(format!("section/disk field `{}`", field.name));
        }
    }
    for f in mbd_compiler::check::FUNCTIONS {
        if !doc.contains(&format!("`{}(", f.name)) {
            missing.push(format!("function `{}`", f.name));
        }
    }
    for (_, kind) in mbd_compiler::check::ELEMENT_KINDS {
        if !doc.contains(&format!("`{kind}(")) && !doc.contains(&format!("{kind}(")) {
            missing.push(format!("element kind `{kind}`"));
        }
    }
    for code in mbd_compiler::diagnostics::all_codes() {
        if !doc.contains(&format!("| {} | {} |", code.id, code.title)) {
            missing.push(format!("code {} ({})", code.id, code.title));
        }
    }
    for (name, _) in mbd_compiler::resolve::BUILTIN_NAMES {
        if !doc.contains(&format!("| `{name}` |")) {
            missing.push(format!("built-in `{name}`"));
        }
    }
    assert!(
        missing.is_empty(),
        "docs/language.md does not document: {}",
        missing.join(", ")
    );
}
