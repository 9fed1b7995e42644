//! The paper's studies end to end (DESIGN §6): each runs its compiled model, writes CSV files
//! and SVG figures into an output directory, and returns what it measured, so the command
//! prints it and the tests check it against the independent references.

pub mod cantilever;
pub mod drop;
pub mod pump;

use std::path::PathBuf;

use clap::{Args as ClapArgs, Subcommand};

pub mod sdof;

/// `mbd study`'s arguments.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Which study.
    #[command(subcommand)]
    pub study: Study,
}

/// The studies.
#[derive(Subcommand, Debug)]
pub enum Study {
    /// The SDOF magnetic bearing (paper III.B, Table 1, Eq. 21, Fig. 10): the state-space PID
    /// model against the exact response and the equivalent spring-damper model.
    Sdof(Output),
    /// The rotating cantilever (paper III.A, Fig. 6-8): first bending frequency, the struck
    /// shaft at 7.0 and 7.2 rev/s, its whirl's growth rate against the rotating damping's.
    Cantilever(cantilever::Args),
}

/// Where a study writes its files (created if missing).
#[derive(ClapArgs, Debug, Clone)]
pub struct Output {
    /// Directory for the CSV files and figures.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
}

/// The compiled model a study runs.
fn compiled(name: &str) -> Result<Box<dyn mbd_runtime::Model>, String> {
    match crate::models::compiled(name) {
        Some(model) => Ok(model?),
        None => Err(format!("{name} is not among the compiled models")),
    }
}

/// The text of a compiled model, as a source named after its file.
fn source(name: &str) -> Result<mbd_compiler::Source, String> {
    let text = mbd_models::source(name)
        .ok_or_else(|| format!("{name} is not among the compiled models"))?;
    Ok(mbd_compiler::Source::new(
        format!("generated/models/{name}.mbd"),
        text,
    ))
}

/// Runs a study.
pub fn run(args: &Args) -> Result<(), crate::error::Error> {
    match &args.study {
        Study::Sdof(output) => sdof::command(output),
        Study::Cantilever(args) => cantilever::command(args),
    }
    .map_err(|e| match crate::interrupt::requested() {
        true => crate::error::Error::Interrupted(format!("the study was stopped by Ctrl-C: {e}")),
        false => crate::error::Error::Run(e),
    })
}
