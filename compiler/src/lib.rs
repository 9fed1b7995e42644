//! The mbd compiler: from `.mbd` text to a checked model, and (to come) to the symbolic DAE and
//! the Rust simulator.
//!
//! The pipeline, one stage per module:
//!
//! ```text
//! parse (mbd-dsl) → resolve → check → [elaborate → lower → differentiate → cse → emit]
//! ```
//!
//! The bracketed stages land with code generation. [`check_source`] runs the stages that exist
//! and returns a [`CheckedModel`] — the only input later stages accept — or every diagnostic of
//! the file.
//!
//! ```
//! let source = mbd_compiler::Source::new("m.mbd", "model m\nbody b { mass = 1, inertia = diag(1, 1, 1) }\n");
//! let model = mbd_compiler::check_source(&source).expect("a valid model");
//! assert_eq!(model.summary.bodies, 1);
//! assert_eq!(model.summary.unknowns, 16); // q and w (7 + 7), the quaternion's μ and η
//! ```

pub mod analysis;
mod build;
pub mod check;
pub mod dag;
pub mod diagnostics;
pub mod emit;
pub mod interp;
pub mod lower;
pub mod model;
pub mod resolve;

use mbd_dsl::Diagnostic;

pub use build::{Builder, CompileError, compile_source, compile_source_in};
pub use check::check;
pub use diagnostics::{Style, render};
pub use model::CheckedModel;
pub use resolve::resolve;

/// A model's text and the name to show for it in diagnostics (usually its path).
#[derive(Clone, Debug)]
pub struct Source {
    /// Shown in diagnostics.
    pub name: String,
    /// The text.
    pub text: String,
}

impl Source {
    /// A source from a name and text.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Self {
        Source {
            name: name.into(),
            text: text.into(),
        }
    }

    /// Reads a file; the name is the path as given.
    pub fn read(path: &std::path::Path) -> std::io::Result<Self> {
        Ok(Source::new(
            path.display().to_string(),
            std::fs::read_to_string(path)?,
        ))
    }
}

/// The diagnostics of a file that did not check, with the file, ready to render.
#[derive(Clone, Debug)]
pub struct Failed {
    /// The file.
    pub source: Source,
    /// Every diagnostic, errors and warnings, in source order.
    pub diagnostics: Vec<Diagnostic>,
}

impl Failed {
    /// The diagnostics rendered against the file.
    pub fn render(&self, style: Style) -> String {
        render(
            &self.source.name,
            &self.source.text,
            &self.diagnostics,
            style,
        )
    }
}

/// Parses, resolves and checks a model. Never panics, whatever the text.
///
/// Syntax errors stop the pipeline before `resolve` (a half-parsed file would only produce
/// follow-on errors); otherwise every resolve and check diagnostic is reported.
pub fn check_source(source: &Source) -> Result<CheckedModel, Box<Failed>> {
    let parse = mbd_dsl::parse(&source.text);
    let failed = |diagnostics| {
        Box::new(Failed {
            source: source.clone(),
            diagnostics,
        })
    };
    if parse.diagnostics.iter().any(Diagnostic::is_error) {
        return Err(failed(parse.diagnostics));
    }
    let mut diagnostics = parse.diagnostics;
    let symbols = resolve(&parse.file, &mut diagnostics);
    let (model, mut more) = check(&parse.file, &symbols);
    diagnostics.append(&mut more);
    diagnostics.sort_by_key(|d| d.span().start);
    match model {
        Some(mut model) if !diagnostics.iter().any(Diagnostic::is_error) => {
            model.warnings = diagnostics;
            Ok(model)
        }
        _ => Err(failed(diagnostics)),
    }
}
