//! Compiling models from a build script ([`Builder`]), and why a compilation fails
//! ([`CompileError`]).
//!
//! In the `main` of the `build.rs` of a crate with `mbd-compiler` as a build-dependency and
//! `mbd-runtime` as a dependency:
//!
//! ```no_run
//! if let Err(e) = mbd_compiler::Builder::new().model("models/pendulum.mbd").compile() {
//!     eprintln!("{e}");
//!     std::process::exit(1);
//! }
//! ```
//!
//! and in its `src/lib.rs`: `pub mod pendulum { mbd_runtime::include_model!("pendulum"); }`.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::dae::LowerError;
use crate::emit::Target;
use crate::{Source, Style};

/// Why a model did not compile.
#[derive(Debug)]
pub enum CompileError {
    /// The model has errors; the diagnostics, rendered.
    Diagnostics(String),
    /// The model checks but cannot be lowered yet, or the compiler failed.
    Lower {
        /// The model's path.
        path: String,
        /// Why.
        error: LowerError,
    },
    /// A file could not be read or written.
    Io {
        /// Which.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// No output directory: neither `out_dir` nor the `OUT_DIR` variable.
    NoOutDir,
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CompileError::Diagnostics(text) => write!(f, "{text}"),
            CompileError::Lower { path, error } => write!(f, "{path}: {error}"),
            CompileError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            CompileError::NoOutDir => write!(
                f,
                "no output directory: set `out_dir` or run from a build script (OUT_DIR)"
            ),
        }
    }
}

impl std::error::Error for CompileError {}

/// Compiles models from a build script into `OUT_DIR/<file stem>.rs`, for
/// `mbd_runtime::include_model!("<file stem>")`.
#[derive(Clone, Debug)]
pub struct Builder {
    models: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
    target: Target,
}

impl Default for Builder {
    fn default() -> Self {
        Builder {
            models: Vec::new(),
            out_dir: None,
            target: Target::runtime(),
        }
    }
}

impl Builder {
    /// A builder with no models.
    pub fn new() -> Self {
        Builder::default()
    }

    /// Generates code for a crate that depends on `mbd-contract` alone
    /// ([`Target::Contract`]): each module has the model's `LAYOUT`, `CompiledKernels` and
    /// `Params`, and the crate's users assemble them (`mbd_runtime::Assembled`).
    pub fn contract_only(mut self) -> Self {
        self.target = Target::Contract("::mbd_contract".to_string());
        self
    }

    /// Adds a model, by its path relative to the crate (the build script's directory).
    pub fn model(mut self, path: impl Into<PathBuf>) -> Self {
        self.models.push(path.into());
        self
    }

    /// Writes to `dir` instead of `OUT_DIR`.
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Compiles every model. Prints `cargo:rerun-if-changed` for each file read; returns the
    /// files written, or the first failure (with every diagnostic of that model rendered).
    pub fn compile(self) -> Result<Vec<PathBuf>, CompileError> {
        let out_dir = self
            .out_dir
            .or_else(|| std::env::var_os("OUT_DIR").map(PathBuf::from))
            .ok_or(CompileError::NoOutDir)?;
        let mut written = Vec::new();
        for path in &self.models {
            println!("cargo:rerun-if-changed={}", path.display());
            let text = crate::read::read_text(path, crate::read::MODEL_LIMIT).map_err(|error| {
                CompileError::Io {
                    path: path.clone(),
                    error,
                }
            })?;
            let name = display(path);
            let (code, read) =
                crate::compile_reading(&Source::new(name, text), Style::Plain, &self.target)?;
            for file in read {
                println!("cargo:rerun-if-changed={}", file.display());
            }
            let stem = path
                .file_stem()
                .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned());
            let target = out_dir.join(format!("{stem}.rs"));
            std::fs::write(&target, code).map_err(|error| CompileError::Io {
                path: target.clone(),
                error,
            })?;
            written.push(target);
        }
        Ok(written)
    }
}

/// A path as written, with `/` separators (what generated headers show).
fn display(path: &Path) -> String {
    path.components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}
