//! The `mbd` command: checks models and prints the simulators generated for them (simulate,
//! plot and the pump study follow).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mbd_compiler::{Source, Style};

/// mbd: a model compiler and simulator for rotating machinery on magnetic bearings.
///
/// Write a model in a `.mbd` file (see docs/language.md), then check it with `mbd check`.
#[derive(Parser)]
#[command(name = "mbd", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check models; print a one-line summary per model, or every error found.
    ///
    /// Exits with 0 when every file checks (warnings are printed), 1 otherwise.
    Check {
        /// The .mbd files to check.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Plain ASCII diagnostics without colour, even on a terminal.
        #[arg(long)]
        plain: bool,
    },
    /// Print the Rust simulator generated for a model (what build.rs and the proc-macro
    /// compile).
    Emit {
        /// The .mbd file.
        file: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { files, plain } => check(&files, plain),
        Command::Emit { file } => emit(&file),
    }
}

fn emit(path: &std::path::Path) -> ExitCode {
    let source = match Source::read(path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    };
    let style = if std::io::stderr().is_terminal() {
        Style::Fancy
    } else {
        Style::Plain
    };
    match mbd_compiler::compile_source(&source, style) {
        Ok(code) => {
            print!("{code}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprint!("{e}");
            if !e.to_string().ends_with('\n') {
                eprintln!();
            }
            ExitCode::FAILURE
        }
    }
}

fn check(files: &[PathBuf], plain: bool) -> ExitCode {
    let style = if plain || !std::io::stderr().is_terminal() {
        Style::Plain
    } else {
        Style::Fancy
    };
    let mut ok = true;
    for path in files {
        let source = match Source::read(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", path.display());
                ok = false;
                continue;
            }
        };
        match mbd_compiler::check_source(&source) {
            Ok(model) => {
                if !model.warnings.is_empty() {
                    eprint!(
                        "{}",
                        mbd_compiler::render(&source.name, &source.text, &model.warnings, style)
                    );
                }
                println!("{}: model {}: {}", source.name, model.name, model.summary);
            }
            Err(failed) => {
                eprint!("{}", failed.render(style));
                let errors = failed.diagnostics.iter().filter(|d| d.is_error()).count();
                eprintln!(
                    "{}: {errors} error{}",
                    source.name,
                    if errors == 1 { "" } else { "s" }
                );
                ok = false;
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
