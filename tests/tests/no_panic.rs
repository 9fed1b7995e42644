//! Whatever the text, the parser and the checker return diagnostics and never panic: random
//! token soup, and the reference models cut, spliced and corrupted at random places.

use proptest::prelude::*;

use mbd_tests::{mbd_files, repo_root};

fn run(text: &str) {
    let source = mbd_compiler::Source::new("fuzz.mbd", text);
    match mbd_compiler::check_source(&source) {
        Ok(model) => {
            let _ = model.summary.to_string();
        }
        Err(failed) => {
            assert!(
                failed.diagnostics.iter().any(|d| d.is_error()),
                "rejected without an error"
            );
            // Rendering must cope with every span the checker produced.
            let _ = failed.render(mbd_compiler::Style::Plain);
        }
    }
}

fn corpus() -> Vec<String> {
    let mut files = mbd_files("generated/models");
    files.extend(mbd_files("tests/pass"));
    files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap_or_default())
        .collect()
}

const TOKENS: &[&str] = &[
    "model",
    "param",
    "const",
    "body",
    "shaft",
    "bearing",
    "joint",
    "beam",
    "mount",
    "frame",
    "force",
    "torque",
    "unbalance",
    "output",
    "transfer",
    "material",
    "gravity",
    "section",
    "disk",
    "on",
    "=",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ",",
    "@",
    "+",
    "-",
    "*",
    "/",
    "^",
    ".",
    "x",
    "s",
    "t",
    "pi",
    "ground",
    "0",
    "1e3",
    "1e999",
    "-0.5",
    "diag",
    "sin",
    "rot_x",
    "magnetic",
    "bushing",
    "fixed",
    "mass",
    "inertia",
    "axis",
    "\n",
    " ",
    "//",
    "é",
    "\u{0}",
    "\"",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(TOKENS), 0..80).prop_map(|t| t.join(" "))
}

/// A reference model with one random edit: a cut, a duplicated stretch, or an inserted token.
fn mutated() -> impl Strategy<Value = String> {
    let files = corpus();
    (
        0..files.len(),
        any::<prop::sample::Index>(),
        any::<prop::sample::Index>(),
        0..3usize,
        prop::sample::select(TOKENS),
    )
        .prop_map(move |(f, a, b, kind, token)| {
            let text = &files[f];
            let cut = |i: prop::sample::Index| {
                let mut k = i.index(text.len() + 1);
                while !text.is_char_boundary(k) {
                    k -= 1;
                }
                k
            };
            let (x, y) = (cut(a), cut(b));
            let (lo, hi) = (x.min(y), x.max(y));
            match kind {
                0 => format!("{}{}", &text[..lo], &text[hi..]),
                1 => format!("{}{}{}", &text[..hi], &text[lo..hi], &text[hi..]),
                _ => format!("{}{token}{}", &text[..lo], &text[lo..]),
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(text in soup()) {
        run(&text);
    }

    #[test]
    fn mutated_models_never_panic(text in mutated()) {
        run(&text);
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        run(&text);
    }
}

#[test]
fn corpus_is_found() {
    assert!(
        repo_root()
            .join("generated/models/maglev_pump.mbd")
            .exists()
    );
    assert!(corpus().len() >= 4);
}
