//! `mbd bearing-coefficients`: the equivalent stiffness and damping of magnetic bearings at
//! given frequencies (Eq. 14, [`mbd_compiler::analysis`]).

use std::path::{Path, PathBuf};

use clap::Args as ClapArgs;
use mbd_compiler::Source;

use crate::error::Error;
use crate::flags::parse_assignment;
use crate::models::check;

/// The command's arguments.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// A `.mbd` file, or the name of a model compiled into mbd (its source is built in).
    #[arg(value_name = "MODEL")]
    pub model: String,
    /// The bearing (every bearing of the model when left out).
    #[arg(long, value_name = "NAME")]
    pub bearing: Option<String>,
    /// Frequencies in Hz (repeat the flag, or separate them with commas).
    #[arg(
        long,
        value_name = "HZ",
        required = true,
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub freq: Vec<f64>,
    /// Set a param for the analysis (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
}

/// Examples for `--help`.
pub const EXAMPLES: &str = "\
Examples:
  mbd bearing-coefficients sdof_amb --freq 50
  mbd bearing-coefficients maglev_pump --bearing amb_front_y --freq 10,50,100
  mbd bearing-coefficients generated/models/sdof_amb.mbd --freq 50 --set Kd=0.002

The coefficients are those of the bearing linearised at its centre: the restoring force
for a gap x = X e^(i 2 pi f t) is (k_b + i 2 pi f c_b) x, with k_b + i w c_b = k_i H(i w) - k_x
and H the product of sensor, controller and amplifier (the paper's Eq. 14 for a PID).";

/// Runs the command: a table of f, k_b, c_b per bearing.
pub fn run(args: &Args) -> Result<(), Error> {
    let path = Path::new(&args.model);
    let source = if path.is_file() || (path.exists() && mbd_models::source(&args.model).is_none()) {
        crate::models::read(path)?
    } else {
        match mbd_models::source(&args.model) {
            Some(text) => Source::new(
                PathBuf::from("generated/models")
                    .join(format!("{}.mbd", args.model))
                    .display()
                    .to_string(),
                text,
            ),
            None => {
                return Err(Error::Usage(format!(
                    "`{}` is neither a file nor a compiled model; the compiled models are: {}",
                    args.model,
                    mbd_models::COMPILED.join(", ")
                )));
            }
        }
    };
    let model = check(&source)?;
    let bearings: Vec<String> = match &args.bearing {
        Some(b) => vec![b.clone()],
        None => model.bearings.iter().map(|b| b.name.clone()).collect(),
    };
    if bearings.is_empty() {
        return Err(Error::Usage(format!("{} has no bearings", source.name)));
    }
    let mut rows = Vec::new();
    for name in &bearings {
        let at = mbd_compiler::analysis::bearing_coefficients(&model, name, &args.freq, &args.set)
            .map_err(|e| Error::Usage(format!("{}: {e}", source.name)))?;
        rows.extend(at.into_iter().map(|c| (name, c)));
    }
    crate::say!(
        "{:<16} {:>10} {:>14} {:>14} {:>10} {:>12}",
        "bearing",
        "f [Hz]",
        "k_b [N/m]",
        "c_b [N s/m]",
        "k_i [N/A]",
        "k_x [N/m]"
    );
    for (name, c) in rows {
        crate::say!(
            "{:<16} {:>10} {:>14.6e} {:>14.6e} {:>10.4} {:>12.6e}",
            name,
            c.freq,
            c.stiffness,
            c.damping,
            c.ki,
            c.kx
        );
    }
    Ok(())
}
