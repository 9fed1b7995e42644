//! The mbd compiler: from `.mbd` text to a checked model, its symbolic DAE and the Rust
//! simulator, one stage per module:
//!
//! ```text
//! parse (mbd-dsl) → resolve → check → lower (elaborate, lower) → differentiate → cse → emit
//!                                                                                    ↘ interp
//! ```
//!
//! [`compile`] runs them all for one model and reads as the pipeline, one line per stage;
//! [`check_source`] runs the front end and returns a [`CheckedModel`] — the only input later
//! stages accept — or every diagnostic of the file; [`interpretable`] stops before `emit` for
//! the interpreter. The IR between `lower` and `emit` is the module [`dae`].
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
pub mod cse;
pub mod dae;
pub mod dag;
pub mod diagnostics;
pub mod differentiate;
pub mod emit;
pub mod interp;
pub mod lower;
pub mod model;
pub mod read;
pub mod resolve;

use mbd_dsl::Diagnostic;

pub use build::{Builder, CompileError};
pub use check::check;
pub use diagnostics::{Style, render};
pub use emit::Target;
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
            read::read_text(path, read::MODEL_LIMIT)?,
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
    let dir = std::path::Path::new(&source.name)
        .parent()
        .unwrap_or(std::path::Path::new(""));
    let (model, mut more) = check(&source.text, &parse.file, &symbols, dir);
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

/// A model's source → the Rust module that simulates it, referring to `target` (`::mbd_runtime`,
/// `::mbd::runtime` through the facade crate, or the contract alone); the diagnostics of a
/// model with errors rendered in `style`.
pub fn compile(source: &Source, style: Style, target: &Target) -> Result<String, CompileError> {
    compile_reading(source, style, target).map(|(code, _)| code)
}

/// [`compile`], with the files the model read besides its text (its signals' records).
pub fn compile_reading(
    source: &Source,
    style: Style,
    target: &Target,
) -> Result<(String, Vec<std::path::PathBuf>), CompileError> {
    let lowering = |error| CompileError::Lower {
        path: source.name.clone(),
        error,
    };
    let origin = emit::Origin {
        path: &source.name,
        text: &source.text,
    };
    let checked =
        check_source(source).map_err(|failed| CompileError::Diagnostics(failed.render(style)))?; // parse → resolve → check
    let lowered = lower::lower(&checked).map_err(lowering)?; // elaborate → lower
    let dae = differentiate::differentiate(lowered); // the kernels' Jacobians
    let schedule = cse::cse(&dae); // the kernels' instruction tapes
    let code = emit::emit(&dae, &schedule, &origin, target).map_err(lowering)?; // Rust
    Ok((code, checked.files_read().map(Into::into).collect()))
}

/// [`compile`] for a crate that depends on `mbd-runtime`.
pub fn compile_source(source: &Source, style: Style) -> Result<String, CompileError> {
    compile(source, style, &Target::runtime())
}

/// The symbolic DAE of a checked model: lowered, then differentiated.
pub fn symbolic(checked: &CheckedModel) -> Result<dae::Dae, dae::LowerError> {
    Ok(differentiate::differentiate(lower::lower(checked)?))
}

/// What the interpreter runs: a model's layout and its tapes, assembled by the runtime
/// (`mbd_runtime::Assembled::new(i.layout, i.kernels)`).
pub struct Interpretable {
    /// The index tables, the pattern and the description.
    pub layout: mbd_contract::Layout,
    /// The kernels, as tapes.
    pub kernels: interp::Tapes,
}

/// Every stage but `emit`, for the interpreter.
pub fn interpretable(checked: &CheckedModel) -> Result<Interpretable, dae::LowerError> {
    let dae = symbolic(checked)?; // lower → differentiate
    let schedule = cse::cse(&dae); // the kernels' instruction tapes
    Ok(Interpretable {
        layout: lower::layout(&dae)?,
        kernels: interp::Tapes::new(&dae, &schedule),
    })
}
