//! Rust identifiers and comment text for what the model names, valid in every edition a user's
//! crate may compile the generated code with.
//!
//! The language's names are ASCII identifiers (`[A-Za-z_][A-Za-z0-9_]*`), so the only names
//! that are not Rust identifiers as they stand are Rust's keywords. A keyword becomes a raw
//! identifier (`type` → `r#type`), which names the same thing as `type` would and cannot
//! collide with another name. The five words that cannot be raw (`self`, `Self`, `super`,
//! `crate`, `_`) get trailing underscores, as many as keep them apart from every other name
//! in their namespace, so that two names never map to one identifier.

use proc_macro2::Span;
use syn::Ident;
use syn::ext::IdentExt;

/// The keywords of Rust 2015 to 2024 that cannot be identifiers: the strict ones, those that
/// became strict in 2018 (`async`, `await`, `dyn`) and the reserved ones (`gen` from 2024,
/// `try` from 2018). The weak keywords (`union`, `macro_rules`, `raw`, `safe`) are
/// identifiers where a name can stand.
pub const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

/// The words that are not identifiers and cannot be raw identifiers either.
const NOT_RAW: &[&str] = &["self", "Self", "super", "crate", "_"];

/// `name` as an identifier, raw where it is a keyword; `None` where it can be neither (a name
/// that cannot be raw, `self`, `Self`, `super`, `crate` and `_`, or one with a character no
/// identifier has).
pub fn rust_ident(name: &str) -> Option<Ident> {
    let well_formed = name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !well_formed || NOT_RAW.contains(&name) {
        None
    } else if KEYWORDS.contains(&name) {
        Some(Ident::new_raw(name, Span::call_site()))
    } else {
        Some(Ident::new(name, Span::call_site()))
    }
}

/// Identifiers for names that share one namespace (the fields of a struct), distinct whenever
/// the names are: each name's own ([`rust_ident`]), or for a name without one, the name with
/// other characters as `_` and as many `_` appended as make it differ from every name and from
/// every identifier given before it.
pub fn unique_idents<'a>(names: impl IntoIterator<Item = &'a str> + Clone) -> Vec<Ident> {
    let taken: std::collections::HashSet<String> =
        names.clone().into_iter().map(str::to_string).collect();
    let mut given = std::collections::HashSet::new();
    names
        .into_iter()
        .map(|name| {
            let ident = rust_ident(name).unwrap_or_else(|| {
                let mut stem: String = name
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                if stem.is_empty() || stem.starts_with(|c: char| c.is_ascii_digit()) {
                    stem.insert(0, '_');
                }
                loop {
                    stem.push('_');
                    if !taken.contains(&stem)
                        && !given.contains(&stem)
                        && let Some(ident) = rust_ident(&stem)
                    {
                        break ident;
                    }
                }
            });
            given.insert(ident.unraw().to_string());
            ident
        })
        .collect()
}

/// `text` fit for a `//` comment: line breaks and other control characters escaped (`\n`),
/// so that nothing in a model's path or text ends the comment.
pub fn comment_text(text: &str) -> String {
    escape_controls(text, |_| true)
}

/// `text` fit for a doc string of many lines: control characters other than line feeds
/// escaped (a carriage return in a doc comment is an error).
pub fn doc_text(text: &str) -> String {
    escape_controls(text, |c| c != '\n')
}

fn escape_controls(text: &str, escape: impl Fn(char) -> bool) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() && escape(c) {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every keyword, each with one and two trailing underscores beside it, and the words
    /// that cannot be raw: each gets an identifier that parses as one, and no two the same.
    #[test]
    fn keywords_and_their_neighbours_map_to_distinct_identifiers() {
        let names: Vec<String> = KEYWORDS
            .iter()
            .chain(&["_"])
            .flat_map(|k| [k.to_string(), format!("{k}_"), format!("{k}__")])
            .collect();
        let idents = unique_idents(names.iter().map(String::as_str));
        let mut seen = std::collections::HashSet::new();
        for (name, ident) in names.iter().zip(&idents) {
            let text = ident.to_string();
            syn::parse_str::<Ident>(&text)
                .unwrap_or_else(|e| panic!("`{name}` became `{text}`, no identifier: {e}"));
            assert!(
                seen.insert(ident.unraw().to_string()),
                "`{name}` → `{text}` twice"
            );
        }
        assert_eq!(
            rust_ident("gen").map(|i| i.to_string()),
            Some("r#gen".into())
        );
    }

    /// A model's path and doc comment with line breaks and carriage returns stay inside
    /// their comment and doc string: the generated file parses, and no line of it is the
    /// path's code.
    #[test]
    fn nothing_from_the_model_breaks_out_of_a_comment() {
        let path = "models/a\nfn injected() {}\r\n//.mbd";
        let text = "model m\n/// first \r line\nparam p = 1\n\
                    body b { mass = p inertia = diag(1, 1, 1) }\n";
        let code = crate::compile(
            &crate::Source::new(path, text),
            crate::Style::Plain,
            &crate::Target::runtime(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            code.lines().next().unwrap().ends_with("Do not edit."),
            "{code}"
        );
        assert!(
            !code.lines().any(|l| l.starts_with("fn injected")),
            "{code}"
        );
        assert!(!code.contains('\r'), "a carriage return in the code");
        syn::parse_file(&code).unwrap_or_else(|e| panic!("{e}:\n{code}"));
    }

    #[test]
    fn comments_keep_to_their_line() {
        assert_eq!(comment_text("a\nb\r*/c"), "a\\nb\\r*/c");
        assert_eq!(doc_text("a\nb\rc"), "a\nb\\rc");
    }
}
