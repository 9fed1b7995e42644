//! The paper's studies end to end (DESIGN §6): each runs its compiled model, writes CSV files
//! and SVG figures into an output directory, and returns what it measured, so the command
//! prints it and the tests check it against the independent references.

pub mod cantilever;

use std::path::PathBuf;

use clap::{Args as ClapArgs, Subcommand};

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

/// Runs a study.
pub fn run(args: &Args) -> Result<(), String> {
    match &args.study {
        Study::Cantilever(args) => cantilever::command(args),
    }
}
