//! Spins the spindle up to speed with its unbalance and prints the orbit at each bearing.

use mbd_runtime::{Integrator, Options, Solution};
use spindle::spindle;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = spindle::model(&spindle::Params::default())?;
    let times: Vec<f64> = (1..=2000).map(|k| k as f64 * 0.5 / 2000.0).collect();
    let mut integrator = Integrator::new(model, 0.0, Options::with_tolerances(1e-6, 1e-9))?;
    let mut solution = Solution::default();
    integrator.run(&times, &mut solution, None)?;
    println!("largest |gap| over the last 0.1 s of 0.5 s at 12000 rpm:");
    for (k, name) in solution.output_names.iter().enumerate() {
        let worst = solution
            .t
            .iter()
            .zip(&solution.outputs)
            .filter(|(t, _)| **t >= 0.4)
            .map(|(_, out)| out[k].abs())
            .fold(0.0, f64::max);
        println!("  {name:8} {:8.3} um", worst * 1e6);
    }
    let stats = integrator.stats();
    println!(
        "{} steps, {} Jacobians",
        stats.steps, stats.jacobian_evaluations
    );
    Ok(())
}
