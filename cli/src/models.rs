//! The models the commands run: compiled into `mbd-models` (by name), or a `.mbd` file checked,
//! lowered and run by the interpreter.

use std::io::IsTerminal;
use std::path::Path;

use mbd_compiler::{Source, Style};
use mbd_runtime::Model;

use crate::error::Error;

/// The model behind MODEL: a file if one exists at that path, otherwise a compiled model of
/// that name. Returns the name for the default output file too.
pub fn load(model: &str) -> Result<(String, Box<dyn Model>), Error> {
    let (name, recipe) = Recipe::of(model)?;
    Ok((name, recipe.build()?))
}

/// How to build the model behind MODEL ([`load`]) again and again, one per thread of a sweep:
/// a compiled model by its name, or a file read and checked once (its warnings printed once)
/// and lowered at each build.
pub enum Recipe {
    /// A model compiled into mbd.
    Compiled(String),
    /// A `.mbd` file, checked.
    Checked {
        /// The source's name (its path), for errors.
        source: String,
        /// The checked model.
        model: Box<mbd_compiler::CheckedModel>,
    },
}

impl Recipe {
    /// The recipe of MODEL, as [`load`] resolves it, and the name for output files.
    pub fn of(model: &str) -> Result<(String, Recipe), Error> {
        let path = Path::new(model);
        // A path that exists but is no regular file (a device, a FIFO) is refused by `read`,
        // with the reason, unless a compiled model has that name.
        if path.is_file() || (path.exists() && mbd_models::source(model).is_none()) {
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "model".into());
            let source = read(path)?;
            let checked = check(&source)?;
            return Ok((
                name,
                Recipe::Checked {
                    source: source.name,
                    model: Box::new(checked),
                },
            ));
        }
        match compiled(model) {
            Some(m) => {
                m?;
                Ok((model.to_owned(), Recipe::Compiled(model.to_owned())))
            }
            None if model.ends_with(".mbd") || model.contains(std::path::MAIN_SEPARATOR) => {
                Err(Error::read(
                    model,
                    std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
                ))
            }
            None => Err(Error::Usage(format!(
                "`{model}` is neither a file nor a compiled model; the compiled models are: {}",
                mbd_models::COMPILED.join(", ")
            ))),
        }
    }

    /// A new model, with its default params.
    pub fn build(&self) -> Result<Box<dyn Model>, Error> {
        match self {
            Recipe::Compiled(name) => compiled(name)
                .unwrap_or_else(|| Err(Error::Model(format!("no compiled model is named {name}")))),
            Recipe::Checked { source, model } => {
                let built = |e: &dyn std::fmt::Display| Error::Model(format!("{source}: {e}"));
                let i = mbd_compiler::interpretable(model).map_err(|e| built(&e))?;
                let model =
                    mbd_runtime::Assembled::new(i.layout, i.kernels).map_err(|e| built(&e))?;
                Ok(Box::new(model))
            }
        }
    }
}

/// The model compiled into mbd under `name` with its default params; `None` when no compiled
/// model has that name.
pub fn compiled(name: &str) -> Option<Result<Box<dyn Model>, Error>> {
    mbd_models::compiled(name, &Boxed).map(|m| {
        m.map_err(|e| {
            Error::Model(format!(
                "the compiled model {name} has an invalid layout (a compiler bug): {e}"
            ))
        })
    })
}

/// Assembles a compiled model ([`mbd_models::Assemble`]) behind a `Box<dyn Model>`.
struct Boxed;

impl mbd_models::Assemble for Boxed {
    type Model = Result<Box<dyn Model>, mbd_runtime::LayoutError>;
    fn assemble<K: mbd_runtime::contract::Kernels + 'static>(
        &self,
        layout: mbd_runtime::contract::Layout,
        kernels: K,
    ) -> Self::Model {
        Ok(Box::new(mbd_runtime::Assembled::new(layout, kernels)?))
    }
}

/// A `.mbd` file checked, lowered and made into an interpreter.
pub fn interpreted(path: &Path) -> Result<Box<dyn Model>, Error> {
    interpret(&read(path)?)
}

/// The model file at `path` as a source named by the path: a regular file of at most
/// [`crate::files::MODEL_LIMIT`] bytes ([`crate::files::read_text`]).
pub fn read(path: &Path) -> Result<Source, Error> {
    let text = crate::files::read_text(path, crate::files::MODEL_LIMIT)
        .map_err(|e| Error::read(path, e))?;
    Ok(Source::new(path.display().to_string(), text))
}

/// A source checked ([`check`]), lowered and made into an interpreter.
pub fn interpret(source: &Source) -> Result<Box<dyn Model>, Error> {
    let checked = check(source)?;
    let built = |e: &dyn std::fmt::Display| Error::Model(format!("{}: {e}", source.name));
    let i = mbd_compiler::interpretable(&checked).map_err(|e| built(&e))?;
    let model = mbd_runtime::Assembled::new(i.layout, i.kernels).map_err(|e| built(&e))?;
    Ok(Box::new(model))
}

/// A source checked, its errors rendered into the message and its warnings printed.
pub fn check(source: &Source) -> Result<mbd_compiler::CheckedModel, Error> {
    let style = if std::io::stderr().is_terminal() {
        Style::Fancy
    } else {
        Style::Plain
    };
    let checked = mbd_compiler::check_source(source).map_err(|failed| {
        let rendered = failed.render(style);
        let errors = failed.diagnostics.iter().filter(|d| d.is_error()).count();
        Error::Diagnostics(format!(
            "{}: {errors} error{} (run `mbd check` for the same report):\n{}",
            source.name,
            if errors == 1 { "" } else { "s" },
            rendered.trim_end()
        ))
    })?;
    if !checked.warnings.is_empty() {
        eprint!(
            "{}",
            mbd_compiler::render(&source.name, &source.text, &checked.warnings, style)
        );
    }
    Ok(checked)
}

/// Writes the units file beside the CSV file `csv` of `model`'s outputs
/// ([`crate::plot::units_path`]): `t` in s, each output in its description's unit. Nothing for
/// a model without a description.
pub fn write_units(model: &dyn Model, csv: &Path) -> Result<(), Error> {
    let Some(description) = model.description() else {
        return Ok(());
    };
    let outputs = description.outputs.iter();
    let (names, units): (Vec<String>, Vec<String>) = std::iter::once(("t".into(), "s".into()))
        .chain(outputs.map(|o| (o.name.to_string(), o.unit.to_string())))
        .unzip();
    crate::plot::write_units(csv, &names, &units)
}
