//! End-to-end tests of mbd. The tests live in `tests/`; this library holds their shared helpers:
//! where the repository's model files are, and the expected-output files that tests compare
//! against (refreshed with `MBD_BLESS=1 cargo test -p mbd-tests`).

use std::path::{Path, PathBuf};

/// The repository's root directory.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The `.mbd` files directly in `dir` (relative to the repository root), sorted.
pub fn mbd_files(dir: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join(dir))
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "mbd"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// The path relative to the repository root, with `/` separators (for names shown in
/// diagnostics and snapshots, which must not depend on the machine).
pub fn relative(path: &Path) -> String {
    let rel = path.strip_prefix(repo_root()).unwrap_or(path);
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}

/// Compares `actual` with the file `expected`; with `MBD_BLESS=1` in the environment, writes
/// it instead. Returns a description of the mismatch, if any.
pub fn compare_or_bless(expected: &Path, actual: &str) -> Result<(), String> {
    if std::env::var_os("MBD_BLESS").is_some() {
        return std::fs::write(expected, actual)
            .map_err(|e| format!("cannot write {}: {e}", expected.display()));
    }
    let want = std::fs::read_to_string(expected).unwrap_or_default();
    if want == actual {
        return Ok(());
    }
    Err(format!(
        "{} is stale or missing.\n--- expected\n{want}\n--- actual\n{actual}\nIf the new output is right, refresh it with `MBD_BLESS=1 cargo test -p mbd-tests`.",
        relative(expected)
    ))
}

/// Checks a model file, returning the rendered diagnostics (plain) and whether it checked.
pub fn check_file(path: &Path) -> (bool, String, Vec<mbd_dsl::Diagnostic>) {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let source = mbd_compiler::Source::new(relative(path), text);
    match mbd_compiler::check_source(&source) {
        Ok(model) => {
            let rendered = mbd_compiler::render(
                &source.name,
                &source.text,
                &model.warnings,
                mbd_compiler::Style::Plain,
            );
            (true, rendered, model.warnings)
        }
        Err(failed) => (
            false,
            failed.render(mbd_compiler::Style::Plain),
            failed.diagnostics,
        ),
    }
}

/// The ```mbd blocks of a Markdown text: (the info string after `mbd`, the text, the line of the
/// opening fence).
pub fn examples(doc: &str) -> Vec<(String, String, usize)> {
    let mut out = Vec::new();
    let mut current: Option<(String, String, usize)> = None;
    for (n, line) in doc.lines().enumerate() {
        match current.as_mut() {
            None => {
                if let Some(info) = line.strip_prefix("```mbd") {
                    current = Some((info.trim().to_string(), String::new(), n + 1));
                }
            }
            Some(_) if line.starts_with("```") => out.extend(current.take()),
            Some((_, text, _)) => {
                text.push_str(line);
                text.push('\n');
            }
        }
    }
    out
}
