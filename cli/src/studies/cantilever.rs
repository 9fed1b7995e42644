//! The rotating cantilever of the paper's section III.A (Fig. 6–8): the compiled
//! `rotating_cantilever` model's first bending frequency from its Jacobian, the struck shaft
//! spun at 7.0 and 7.2 rev/s (and a few percent either side of the first frequency), the tip
//! orbits as Fig. 7 and 8, and the growth rate of the whirl measured against the rate that the
//! rotating damping predicts.
//!
//! # The prediction: a Jeffcott rotor with rotating (internal) damping
//!
//! A disk of mass m on a massless shaft of stiffness k, spinning at Ω, with a damper c_i that
//! turns with the shaft. In inertial complex coordinates u = y + i z the damper sees the
//! velocity relative to the rotating frame, u̇ − iΩu (u_r = u e^{−iΩt}, u̇_r = (u̇ − iΩu)
//! e^{−iΩt}), so
//!
//! ```text
//! m ü + c_i (u̇ − iΩ u) + k u = 0,    u = e^{λt}:    m λ² + c_i λ − i c_i Ω + k = 0.
//! ```
//!
//! With λ = iω + σ and c_i small, to first order in c_i: m(−ω² + 2iωσ) + i c_i ω − i c_i Ω + k
//! = 0, so ω² = k/m = ω₁² and 2 i m ω σ = −i c_i (ω − Ω):
//!
//! ```text
//! σ = −(c_i / 2m) (1 − Ω/ω)     forward whirl  ω = +ω₁: changes sign at Ω = ω₁
//!                                backward whirl ω = −ω₁: σ = −(c_i/2m)(1 + Ω/ω₁), always decays
//! ```
//!
//! Stiffness-proportional damping c_i = β k gives c_i/m = β ω₁². The shaft's damping is β K on
//! every element's deformation rate in the element's (rotating) frame; the shaft is
//! axisymmetric, so each bending mode is a circular whirl and the same algebra holds mode by
//! mode with ω₁ the mode's frequency: σ = −(β ω₁²/2)(1 − Ω/ω₁). At rest both whirls decay at
//! β ω₁²/2 (damping ratio β ω₁/2 = 0.49 %). Left out: terms of second order in β (relative
//! size (β ω₁)² ≈ 1e-4) and the gyroscopic moments of the lumped nodes, which split the
//! forward and backward frequencies by ±0.0004 Hz at 7 rev/s; a linear analysis of the same
//! lumped shaft with them (complex coordinates, 40 degrees of freedom) gives σ = −0.003019
//! and +0.003145 1/s at 7.0 and 7.2 rev/s against this formula's −0.003005 and +0.003159.
//!
//! # The measurement: forward and backward whirl separated
//!
//! The strike is a straight-line impulse, so it starts a forward and a backward whirl of
//! about equal size; the orbit r(t) = |u| beats between A − B and A + B. The backward whirl
//! decays at ≈ 0.44 1/s, a hundred times faster than the forward whirl grows or decays, so
//! the per-period maxima of r (A + B) fall at both speeds for the first ten seconds or more:
//! they measure the backward whirl, not the stability. The study therefore fits the tip
//! signal u(t) over the window after the impact transient (the second mode, 44 Hz, decays at
//! about 7 1/s; the window starts at 2 s) with two damped complex exponentials (Prony's
//! method: u(n+2) = c₁ u(n+1) + c₀ u(n) by least squares, the roots of z² − c₁ z − c₀ are
//! e^{λ Δt}), which gives σ and the frequency of each whirl. It also reports the envelope's
//! midline (r_max + r_min)/2 per whirl period, which equals the forward amplitude A when the
//! two amplitudes are constant over a period, and the naive per-period maxima.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Args as ClapArgs;
use mbd_runtime::{Integrator, Model, Options, Solution};
use plotters::prelude::*;

use super::Output;
use crate::interrupt::Watched;

/// The model's name in `mbd_models::compiled`.
const MODEL: &str = "rotating_cantilever";

/// The spins of the paper's Fig. 7 and 8, rev/s.
pub const PAPER_SPINS: [f64; 2] = [7.0, 7.2];

/// The bracketing spins as fractions of the first bending frequency.
pub const BRACKET: [f64; 2] = [0.96, 1.04];

/// `mbd study cantilever`'s arguments.
#[derive(ClapArgs, Debug, Clone)]
pub struct Args {
    /// Where to write the CSV files and figures.
    #[command(flatten)]
    pub output: Output,
    /// The end time of each run, s (the fit window starts at 2 s).
    #[arg(long, value_name = "T", default_value_t = Settings::default().t_end)]
    pub t_end: f64,
    /// Relative tolerance of the integrator.
    #[arg(long, value_name = "R", default_value_t = Settings::default().rtol)]
    pub rtol: f64,
    /// Absolute tolerance of the integrator (the tip moves about 1 mm).
    #[arg(long, value_name = "A", default_value_t = Settings::default().atol)]
    pub atol: f64,
}

/// How a struck run is simulated and measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// End of the run, s.
    pub t_end: f64,
    /// Output interval, s (about 70 samples per whirl period).
    pub dt_out: f64,
    /// Start of the fit window, s: after the second mode has decayed (e^{−7·2}).
    pub window_start: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (all unknowns).
    pub atol: f64,
}

impl Default for Settings {
    /// 10 s (56 whirl periods in the window) at rtol 1e-9, atol 1e-10: σ converged to about
    /// 1e-5 1/s (the module's tests and the study's report give the figures).
    fn default() -> Self {
        Settings {
            t_end: 10.0,
            dt_out: 1.0 / 500.0,
            window_start: 2.0,
            rtol: 1e-9,
            atol: 1e-10,
        }
    }
}

impl Settings {
    fn validate(&self) -> Result<(), String> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(self.dt_out) && positive(self.rtol) && positive(self.atol)) {
            return Err(format!(
                "the output interval and tolerances must be positive numbers, got dt_out {}, \
                 rtol {}, atol {}",
                self.dt_out, self.rtol, self.atol
            ));
        }
        if !(self.window_start.is_finite() && self.window_start >= 0.0) {
            return Err(format!(
                "the fit window must start at t >= 0, got {}",
                self.window_start
            ));
        }
        // 20 whirl periods of the 7.1 Hz mode after the window start.
        let needed = self.window_start + 20.0 / 7.1;
        if !(self.t_end.is_finite() && self.t_end >= needed) {
            return Err(format!(
                "--t-end must be at least {needed:.2} s (the window starts at {} s and must hold \
                 20 whirl periods), got {}",
                self.window_start, self.t_end
            ));
        }
        if self.t_end / self.dt_out > 1e7 {
            return Err(format!(
                "{} s at an output interval of {} s is too many rows",
                self.t_end, self.dt_out
            ));
        }
        Ok(())
    }
}

/// The first bending mode at rest from the linearised model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Undamped frequency |λ|/2π, Hz.
    pub frequency: f64,
    /// Decay rate Re λ, 1/s.
    pub sigma: f64,
    /// The damping β that the decay rate implies, −2 Re λ / |λ|², s.
    pub beta: f64,
}

/// The first bending mode of the model at spin 0: the eigenvalue pair of the linearised DAE
/// with the smallest modulus (twice: the y and z planes).
pub fn first_mode() -> Result<Mode, String> {
    let mut m = compiled()?;
    m.set_param("spin", 0.0)
        .map_err(|e| format!("{MODEL}: {e}"))?;
    let (y, yp) = m
        .initial(0.0)
        .map_err(|e| format!("{MODEL}: no consistent initial state: {e}"))?;
    // Shift and bound as in compiler/tests/rotor.rs: the index-2 part's spurious eigenvalues
    // lie far beyond 1e4.
    let lambda = mbd_runtime::linearise::eigenvalues(&*m, 0.0, &y, &yp, 0.37, 1e4)
        .map_err(|e| format!("{MODEL}: linearisation failed: {e}"))?;
    let first = lambda
        .iter()
        .filter(|l| l.im > 1.0)
        .min_by(|a, b| a.norm().total_cmp(&b.norm()))
        .ok_or_else(|| format!("{MODEL}: the linearised model has no oscillating mode"))?;
    let modulus = first.norm();
    Ok(Mode {
        frequency: modulus / (2.0 * std::f64::consts::PI),
        sigma: first.re,
        beta: -2.0 * first.re / (modulus * modulus),
    })
}

/// The shaft's stiffness-proportional damping β, s, as the compiled model describes it (so
/// that the prediction cannot drift from the model).
pub fn model_damping() -> Result<f64, String> {
    let model = compiled()?;
    let shaft = model.description().and_then(|d| d.shafts.first().cloned());
    shaft
        .map(|s| s.damping)
        .ok_or_else(|| format!("{MODEL} describes no shaft"))
}

/// The growth rates of the forward and backward whirl, 1/s, that the rotating damping
/// predicts (module docs): −(β ω₁²/2)(1 ∓ Ω/ω₁) with ω₁ = 2π f₁ and Ω = 2π spin.
pub fn predicted_sigma(beta: f64, f1: f64, spin: f64) -> (f64, f64) {
    let omega1 = 2.0 * std::f64::consts::PI * f1;
    let rate = beta * omega1 * omega1 / 2.0;
    (-rate * (1.0 - spin / f1), -rate * (1.0 + spin / f1))
}

/// One struck run: the tip's motion sampled every `dt_out`.
#[derive(Debug, Clone, PartialEq)]
pub struct Strike {
    /// Hub speed, rev/s.
    pub spin: f64,
    /// Output times, s.
    pub t: Vec<f64>,
    /// Tip displacement along y, m.
    pub tip_y: Vec<f64>,
    /// Tip displacement along z, m.
    pub tip_z: Vec<f64>,
    /// Integration steps taken.
    pub steps: usize,
    /// Wall time of the run.
    pub wall: Duration,
}

/// Simulates the struck cantilever at `spin` rev/s.
pub fn strike(spin: f64, settings: &Settings) -> Result<Strike, String> {
    settings.validate()?;
    if !(spin.is_finite() && spin >= 0.0) {
        return Err(format!("the spin must be a number >= 0 rev/s, got {spin}"));
    }
    let mut model = compiled()?;
    model
        .set_param("spin", spin)
        .map_err(|e| format!("{MODEL}: {e}"))?;
    let names = model.output_names();
    let index = |name: &str| {
        names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("{MODEL} has no output `{name}`"))
    };
    let (iy, iz) = (index("tip_y")?, index("tip_z")?);
    let n = (settings.t_end / settings.dt_out).round() as usize;
    let times: Vec<f64> = (0..=n)
        .map(|k| (k as f64 * settings.dt_out).min(settings.t_end))
        .collect();
    let options = Options {
        max_steps: 50_000_000,
        ..Options::with_tolerances(settings.rtol, settings.atol)
    };
    let started = Instant::now();
    let mut integrator = Integrator::new(model, 0.0, options)
        .map_err(|e| format!("{MODEL} at {spin} rev/s: cannot start: {e}"))?;
    // Ctrl-C stops the run (crate::interrupt); the study then reports where.
    let mut watched = Watched(Solution::new());
    integrator
        .run(&times, &mut watched, None)
        .map_err(|e| format!("{MODEL} at {spin} rev/s: {e}"))?;
    let solution = watched.0;
    let column = |i: usize| -> Vec<f64> { solution.outputs.iter().map(|row| row[i]).collect() };
    Ok(Strike {
        spin,
        t: solution.t.clone(),
        tip_y: column(iy),
        tip_z: column(iz),
        steps: integrator.stats().steps,
        wall: started.elapsed(),
    })
}

/// What the tip signal shows over the fit window.
#[derive(Debug, Clone, PartialEq)]
pub struct Whirl {
    /// Forward whirl: growth rate, 1/s (negative: decays).
    pub sigma_forward: f64,
    /// Forward whirl frequency, Hz.
    pub f_forward: f64,
    /// Forward whirl amplitude at the window start, m.
    pub a_forward: f64,
    /// Backward whirl: growth rate, 1/s.
    pub sigma_backward: f64,
    /// Backward whirl frequency, Hz (positive).
    pub f_backward: f64,
    /// Backward whirl amplitude at the window start, m.
    pub a_backward: f64,
    /// σ_forward fitted on the first and on the second half of the window: their difference
    /// bounds what the fit adds to the integrator's error.
    pub sigma_forward_halves: (f64, f64),
    /// Relative rms misfit of the two-whirl model over the window.
    pub misfit: f64,
    /// Growth rate of the envelope's midline (r_max + r_min)/2 per whirl period, 1/s.
    pub sigma_envelope: f64,
    /// The midline at the end of the window over the midline at its start.
    pub envelope_ratio: f64,
    /// Growth rate of the per-period maxima of r, 1/s (dominated by the backward whirl's
    /// decay early on).
    pub sigma_maxima: f64,
    /// Whirl periods in the window.
    pub periods: f64,
    /// The envelope's midline per whirl period: (centre time, s; (r_max + r_min)/2, m).
    pub envelope: Vec<(f64, f64)>,
}

/// Measures the whirl of `run` over `[window_start, end]`.
pub fn measure(run: &Strike, window_start: f64) -> Result<Whirl, String> {
    let first = run
        .t
        .iter()
        .position(|&t| t >= window_start)
        .ok_or_else(|| format!("no samples after t = {window_start} s"))?;
    let t = &run.t[first..];
    let u: Vec<C> = run.tip_y[first..]
        .iter()
        .zip(&run.tip_z[first..])
        .map(|(&y, &z)| C(y, z))
        .collect();
    if t.len() < 50 {
        return Err(format!(
            "too few samples ({}) in the fit window from {window_start} s",
            t.len()
        ));
    }
    let dt = t[1] - t[0];
    if t.windows(2)
        .any(|w| ((w[1] - w[0]) / dt - 1.0).abs() > 1e-6)
    {
        return Err("the samples are not equally spaced".into());
    }
    if u.iter().any(|z| !(z.0.is_finite() && z.1.is_finite())) {
        return Err("the tip signal has non-finite values".into());
    }
    let whole = prony2(&u, dt)?;
    let half = u.len() / 2;
    let early = prony2(&u[..half], dt)?;
    let late = prony2(&u[half..], dt)?;
    let (forward, backward) = split(whole)?;
    let sigma_forward_halves = (split(early)?.0.0, split(late)?.0.0);
    // Amplitudes by least squares on the two exponentials found.
    let (af, ab, misfit) = amplitudes(&u, dt, forward, backward)?;

    // The envelope per forward whirl period.
    let period = 1.0 / (forward.1 / (2.0 * std::f64::consts::PI));
    let per = (period / dt).round().max(4.0) as usize;
    let r: Vec<f64> = u.iter().map(|z| z.abs()).collect();
    let mut centres = Vec::new();
    let mut mids = Vec::new();
    let mut maxima = Vec::new();
    for k in 0..r.len() / per {
        let range = k * per..(k + 1) * per;
        let (hi, lo) = extremes(&r, range.clone());
        centres.push(t[range.start] + 0.5 * (per - 1) as f64 * dt);
        mids.push(0.5 * (hi + lo));
        maxima.push(hi);
    }
    if centres.len() < 4 {
        return Err("the fit window holds fewer than 4 whirl periods".into());
    }
    let log = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| x.ln()).collect() };
    let sigma_envelope = slope(&centres, &log(&mids));
    let sigma_maxima = slope(&centres, &log(&maxima));
    let envelope_ratio = mids[mids.len() - 1] / mids[0];
    let periods = (t[t.len() - 1] - t[0]) / period;
    Ok(Whirl {
        sigma_forward: forward.0,
        f_forward: forward.1 / (2.0 * std::f64::consts::PI),
        a_forward: af,
        sigma_backward: backward.0,
        f_backward: -backward.1 / (2.0 * std::f64::consts::PI),
        a_backward: ab,
        sigma_forward_halves,
        misfit,
        sigma_envelope,
        envelope_ratio,
        sigma_maxima,
        periods,
        envelope: centres.into_iter().zip(mids).collect(),
    })
}

/// One spin of the study: what was run, measured and predicted.
#[derive(Debug, Clone, PartialEq)]
pub struct SpinResult {
    /// Hub speed, rev/s.
    pub spin: f64,
    /// The measurement.
    pub whirl: Whirl,
    /// Predicted forward and backward growth rates, 1/s.
    pub predicted: (f64, f64),
    /// Integration steps.
    pub steps: usize,
    /// Wall time of the run.
    pub wall: Duration,
}

impl SpinResult {
    /// Whether the forward whirl, which decides stability, decays.
    pub fn decays(&self) -> bool {
        self.whirl.sigma_forward < 0.0
    }
}

/// Simulates and measures one spin.
pub fn spin_result(
    spin: f64,
    beta: f64,
    f1: f64,
    settings: &Settings,
) -> Result<SpinResult, String> {
    let run = strike(spin, settings)?;
    spin_result_of(&run, beta, f1, settings)
}

fn spin_result_of(
    run: &Strike,
    beta: f64,
    f1: f64,
    settings: &Settings,
) -> Result<SpinResult, String> {
    let whirl = measure(run, settings.window_start)
        .map_err(|e| format!("{MODEL} at {} rev/s: {e}", run.spin))?;
    Ok(SpinResult {
        spin: run.spin,
        whirl,
        predicted: predicted_sigma(beta, f1, run.spin),
        steps: run.steps,
        wall: run.wall,
    })
}

/// What the whole study found.
#[derive(Debug, Clone, PartialEq)]
pub struct CantileverReport {
    /// The first bending mode at rest, from the Jacobian.
    pub mode: Mode,
    /// The shaft's damping β as the model declares it, s.
    pub beta: f64,
    /// The paper's spins, then the bracketing spins (`BRACKET` × f₁).
    pub spins: Vec<SpinResult>,
    /// The files written.
    pub files: Vec<PathBuf>,
    /// The settings used.
    pub settings: Settings,
}

impl CantileverReport {
    /// The table the command prints.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let m = &self.mode;
        let _ = writeln!(
            s,
            "first bending frequency at rest (Jacobian eigenvalues): {:.4} Hz (paper 7.1 Hz); \
             decay {:.5} 1/s, i.e. beta = {:.4e} s (model: {:.4e} s)",
            m.frequency, m.sigma, m.beta, self.beta
        );
        let _ = writeln!(
            s,
            "struck at the tip; window {} s to {} s; rtol {:e}, atol {:e}",
            self.settings.window_start, self.settings.t_end, self.settings.rtol, self.settings.atol
        );
        let _ = writeln!(
            s,
            "{:>8} {:>8} | {:>11} {:>11} {:>6} | {:>9} {:>9} | {:>11} {:>9} {:>11} | {:>7} {:>5}",
            "spin",
            "spin/f1",
            "sigma_f",
            "predicted",
            "decays",
            "sigma_b",
            "predicted",
            "sigma_env",
            "env ratio",
            "sigma_max",
            "steps",
            "wall"
        );
        let _ = writeln!(
            s,
            "{:>8} {:>8} | {:>11} {:>11} {:>6} | {:>9} {:>9} | {:>11} {:>9} {:>11} | {:>7} {:>5}",
            "rev/s", "", "1/s", "1/s", "", "1/s", "1/s", "1/s", "", "1/s", "", "s"
        );
        for r in &self.spins {
            let w = &r.whirl;
            let _ = writeln!(
                s,
                "{:>8.4} {:>8.4} | {:>+11.6} {:>+11.6} {:>6} | {:>+9.5} {:>+9.5} | {:>+11.6} {:>9.5} \
                 {:>+11.6} | {:>7} {:>5.1}",
                r.spin,
                r.spin / m.frequency,
                w.sigma_forward,
                r.predicted.0,
                if r.decays() { "yes" } else { "no" },
                w.sigma_backward,
                r.predicted.1,
                w.sigma_envelope,
                w.envelope_ratio,
                w.sigma_maxima,
                r.steps,
                r.wall.as_secs_f64()
            );
        }
        let _ = writeln!(
            s,
            "sigma_f, sigma_b: forward and backward whirl fitted together (two damped complex \
             exponentials); sigma_env: midline (r_max + r_min)/2 per whirl period; sigma_max: \
             per-period maxima of r, which follow the backward whirl's decay while it lasts."
        );
        for r in &self.spins {
            let w = &r.whirl;
            let _ = writeln!(
                s,
                "  {:.4} rev/s: forward {:.5} Hz, backward {:.5} Hz; amplitudes {:.3e} m and \
                 {:.3e} m at {} s; sigma_f on the window's halves {:+.6} and {:+.6}; misfit \
                 {:.1e}; {:.1} whirl periods",
                r.spin,
                w.f_forward,
                w.f_backward,
                w.a_forward,
                w.a_backward,
                self.settings.window_start,
                w.sigma_forward_halves.0,
                w.sigma_forward_halves.1,
                w.misfit,
                w.periods
            );
        }
        s
    }
}

/// The whole study: the first mode, the struck runs at the paper's spins and the bracketing
/// spins; writes `cantilever_<spin>.csv` for each and the orbits of Fig. 7 and 8 as
/// `cantilever_orbit_7.0.svg` and `cantilever_orbit_7.2.svg`, and the envelopes of every run as
/// `cantilever_envelope.svg` into `out`.
pub fn run(out: &Path, settings: &Settings) -> Result<CantileverReport, String> {
    settings.validate()?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mode = first_mode()?;
    let beta = model_damping()?;
    let mut spins: Vec<f64> = PAPER_SPINS.to_vec();
    spins.extend(BRACKET.iter().map(|f| f * mode.frequency));
    let mut results = Vec::new();
    let mut files = Vec::new();
    for spin in spins {
        let run = strike(spin, settings)?;
        let result = spin_result_of(&run, beta, mode.frequency, settings)?;
        let label = spin_label(spin);
        let csv = out.join(format!("cantilever_{label}.csv"));
        write_csv(&run, &csv)?;
        files.push(csv);
        if PAPER_SPINS.contains(&spin) {
            let svg = out.join(format!("cantilever_orbit_{label}.svg"));
            draw_orbit(&run, &result, &svg)?;
            files.push(svg);
        }
        results.push(result);
    }
    let svg = out.join("cantilever_envelope.svg");
    draw_envelopes(&results, &svg)?;
    files.push(svg);
    Ok(CantileverReport {
        mode,
        beta,
        spins: results,
        files,
        settings: *settings,
    })
}

/// `mbd study cantilever`.
pub fn command(args: &Args) -> Result<(), String> {
    let settings = Settings {
        t_end: args.t_end,
        rtol: args.rtol,
        atol: args.atol,
        ..Settings::default()
    };
    let report = run(&args.output.out, &settings)?;
    crate::stdout::say_text(&report.table());
    for f in &report.files {
        crate::say!("wrote {}", f.display());
    }
    Ok(())
}

/// `7.0` for the paper's spins, three decimals otherwise.
fn spin_label(spin: f64) -> String {
    if ((spin * 10.0).round() - spin * 10.0).abs() < 1e-9 {
        format!("{spin:.1}")
    } else {
        format!("{spin:.3}")
    }
}

fn compiled() -> Result<Box<dyn Model>, String> {
    super::compiled(MODEL)
}

fn write_csv(run: &Strike, path: &Path) -> Result<(), String> {
    let mut text = String::with_capacity(run.t.len() * 64);
    text.push_str("t,tip_y,tip_z\n");
    for ((t, y), z) in run.t.iter().zip(&run.tip_y).zip(&run.tip_z) {
        let _ = writeln!(text, "{t:e},{y:e},{z:e}");
    }
    crate::files::write_whole(path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The tip orbit, tip_z against tip_y on equal scales (a circle looks like one), as the
/// paper's Fig. 7 and 8. `mbd plot --x tip_y` draws the same from the CSV on a wide frame.
fn draw_orbit(run: &Strike, result: &SpinResult, path: &Path) -> Result<(), String> {
    let failed = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let mm = 1e3;
    let reach = run
        .tip_y
        .iter()
        .zip(&run.tip_z)
        .map(|(y, z)| y.abs().max(z.abs()))
        .fold(0.0, f64::max)
        * mm
        * 1.08;
    let reach = if reach > 0.0 { reach } else { 1.0 };
    let mut svg_text = String::new();
    let root = SVGBackend::with_string(&mut svg_text, (760, 785)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| failed(&e))?;
    let w = &result.whirl;
    let title = format!(
        "free end at {} rev/s: forward whirl {} ({:+.4} 1/s)",
        spin_label(run.spin),
        if result.decays() { "decays" } else { "grows" },
        w.sigma_forward
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-reach..reach, -reach..reach)
        .map_err(|e| failed(&e))?;
    chart
        .configure_mesh()
        .x_desc("tip_y, mm")
        .y_desc("tip_z, mm")
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| failed(&e))?;
    // Before the fit window (the strike and the backward whirl) lighter than the window.
    let split = run.t.iter().position(|&t| t >= 2.0).unwrap_or(run.t.len());
    let points = |range: std::ops::Range<usize>| {
        range
            .map(|i| (run.tip_y[i] * mm, run.tip_z[i] * mm))
            .collect::<Vec<_>>()
    };
    let early = RGBColor(170, 200, 230);
    let late = RGBColor(31, 119, 180);
    chart
        .draw_series(LineSeries::new(
            points(0..split.min(run.t.len())),
            early.stroke_width(1),
        ))
        .map_err(|e| failed(&e))?
        .label("t < 2 s: forward + backward whirl")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], early.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            points(split.saturating_sub(1).min(run.t.len())..run.t.len()),
            late.stroke_width(1),
        ))
        .map_err(|e| failed(&e))?
        .label(format!(
            "2 s to {} s: the fit window",
            run.t.last().copied().unwrap_or(0.0)
        ))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], late.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| failed(&e))?;
    root.present().map_err(|e| failed(&e))?;
    drop(chart);
    drop(root);
    // Drawn in memory and written whole: a failed figure leaves no half file.
    crate::files::write_whole(path, svg_text.as_bytes()).map_err(|e| failed(&e))
}

/// The envelope midline of every run over the window, divided by its first value, with the
/// predicted e^{σ (t − t₀)} dashed: the one figure where 7.0 and 7.2 rev/s look different.
fn draw_envelopes(results: &[SpinResult], path: &Path) -> Result<(), String> {
    let failed = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let series: Vec<(&SpinResult, Vec<(f64, f64)>)> = results
        .iter()
        .filter_map(|r| {
            let &(_, m0) = r.whirl.envelope.first()?;
            let points = r.whirl.envelope.iter().map(|&(t, m)| (t, m / m0)).collect();
            Some((r, points))
        })
        .filter(|(_, p): &(_, Vec<(f64, f64)>)| p.iter().all(|q| q.1.is_finite()))
        .collect();
    let all = || series.iter().flat_map(|(_, p)| p.iter());
    let (Some(t_lo), Some(t_hi)) = (
        all().map(|p| p.0).reduce(f64::min),
        all().map(|p| p.0).reduce(f64::max),
    ) else {
        return Err(format!("{}: no envelope to draw", path.display()));
    };
    let lo = all().map(|p| p.1).fold(1.0, f64::min);
    let hi = all().map(|p| p.1).fold(1.0, f64::max);
    let pad = 0.08 * (hi - lo).max(1e-3);
    let mut svg_text = String::new();
    let root = SVGBackend::with_string(&mut svg_text, (1024, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| failed(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "rotating cantilever: whirl envelope after the strike (solid: simulated midline \
             (r_max + r_min)/2 per period; dashed: predicted)",
            ("sans-serif", 18),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(t_lo..t_hi, (lo - pad)..(hi + pad))
        .map_err(|e| failed(&e))?;
    chart
        .configure_mesh()
        .x_desc("t, s")
        .y_desc("envelope / envelope at window start")
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| failed(&e))?;
    let colours = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
    ];
    for (i, (r, points)) in series.iter().enumerate() {
        let colour = colours[i % colours.len()];
        let style = colour.stroke_width(2);
        chart
            .draw_series(LineSeries::new(points.iter().copied(), style))
            .map_err(|e| failed(&e))?
            .label(format!(
                "{} rev/s: measured {:+.5} 1/s, predicted {:+.5} 1/s",
                spin_label(r.spin),
                r.whirl.sigma_forward,
                r.predicted.0
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        let t0 = points[0].0;
        let predicted: Vec<(f64, f64)> = (0..=40)
            .map(|k| {
                let t = t0 + (t_hi - t0) * k as f64 / 40.0;
                (t, (r.predicted.0 * (t - t0)).exp())
            })
            .collect();
        chart
            .draw_series(DashedLineSeries::new(
                predicted,
                6,
                4,
                colour.stroke_width(1),
            ))
            .map_err(|e| failed(&e))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| failed(&e))?;
    root.present().map_err(|e| failed(&e))?;
    drop(chart);
    drop(root);
    // Drawn in memory and written whole: a failed figure leaves no half file.
    crate::files::write_whole(path, svg_text.as_bytes()).map_err(|e| failed(&e))
}

// ---------------------------------------------------------------------------------------------
// The fit: complex numbers, Prony's method for two exponentials, amplitudes, envelope.

/// A complex number (re, im): the few operations the fit needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct C(f64, f64);

impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn conj(self) -> C {
        C(self.0, -self.1)
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn scale(self, s: f64) -> C {
        C(self.0 * s, self.1 * s)
    }
    fn sqrt(self) -> C {
        let r = self.abs();
        let re = ((r + self.0) / 2.0).max(0.0).sqrt();
        let im = ((r - self.0) / 2.0).max(0.0).sqrt();
        C(re, if self.1 < 0.0 { -im } else { im })
    }
    fn ln(self) -> C {
        C(self.abs().ln(), self.1.atan2(self.0))
    }
    fn exp(self) -> C {
        let m = self.0.exp();
        C(m * self.1.cos(), m * self.1.sin())
    }
}

/// An exponent λ as (Re λ, Im λ).
type Lambda = (f64, f64);

/// Solves the 2×2 complex system [[a, b], [c, d]] x = [e, f].
fn solve2(a: C, b: C, c: C, d: C, e: C, f: C) -> Result<(C, C), String> {
    let det = a.mul(d).sub(b.mul(c));
    let scale = a.abs() * d.abs() + b.abs() * c.abs();
    if det.abs().is_nan() || det.abs() <= 1e-14 * scale {
        return Err("the fit is singular (the signal is not two distinct whirls)".into());
    }
    Ok((
        e.mul(d).sub(b.mul(f)).div(det),
        a.mul(f).sub(c.mul(e)).div(det),
    ))
}

/// Prony's method for two damped complex exponentials: u[n+2] = c₁ u[n+1] + c₀ u[n] in the
/// least-squares sense; the roots z of z² − c₁ z − c₀ give λ = ln z / Δt. Returns the two λ as
/// (Re, Im) pairs.
fn prony2(u: &[C], dt: f64) -> Result<[(f64, f64); 2], String> {
    if u.len() < 8 {
        return Err("too few samples for the fit".into());
    }
    // Normal equations of min Σ |u2 − c1 u1 − c0 u0|².
    let (mut s11, mut s10, mut s00, mut r1, mut r0) = (
        C(0.0, 0.0),
        C(0.0, 0.0),
        C(0.0, 0.0),
        C(0.0, 0.0),
        C(0.0, 0.0),
    );
    for w in u.windows(3) {
        let (u0, u1, u2) = (w[0], w[1], w[2]);
        s11 = s11.add(u1.conj().mul(u1));
        s10 = s10.add(u1.conj().mul(u0));
        s00 = s00.add(u0.conj().mul(u0));
        r1 = r1.add(u1.conj().mul(u2));
        r0 = r0.add(u0.conj().mul(u2));
    }
    let (c1, c0) = solve2(s11, s10, s10.conj(), s00, r1, r0)?;
    let disc = c1.mul(c1).add(c0.scale(4.0)).sqrt();
    let roots = [c1.add(disc).scale(0.5), c1.sub(disc).scale(0.5)];
    let mut lambda = [(0.0, 0.0); 2];
    for (l, z) in lambda.iter_mut().zip(roots) {
        if z.abs().is_nan() || z.abs() == 0.0 {
            return Err("the fit found a vanishing root".into());
        }
        let s = z.ln();
        *l = (s.0 / dt, s.1 / dt);
    }
    Ok(lambda)
}

/// The forward (positive frequency: whirl in the direction of spin, y towards z) and backward
/// exponentials of a fit.
fn split(l: [Lambda; 2]) -> Result<(Lambda, Lambda), String> {
    let (f, b) = if l[0].1 > l[1].1 {
        (l[0], l[1])
    } else {
        (l[1], l[0])
    };
    if !(f.1 > 0.0 && b.1 < 0.0) {
        return Err(format!(
            "the fit did not find a forward and a backward whirl (frequencies {:.4} and {:.4} \
             Hz)",
            f.1 / (2.0 * std::f64::consts::PI),
            b.1 / (2.0 * std::f64::consts::PI)
        ));
    }
    Ok((f, b))
}

/// Least-squares amplitudes of u ≈ a e^{λ_f (t − t₀)} + b e^{λ_b (t − t₀)}, and the relative
/// rms misfit.
fn amplitudes(u: &[C], dt: f64, f: (f64, f64), b: (f64, f64)) -> Result<(f64, f64, f64), String> {
    let basis = |l: (f64, f64), n: usize| C(l.0, l.1).scale(n as f64 * dt).exp();
    let (mut ff, mut fb, mut bb, mut rf, mut rb) = (
        C(0.0, 0.0),
        C(0.0, 0.0),
        C(0.0, 0.0),
        C(0.0, 0.0),
        C(0.0, 0.0),
    );
    for (n, &z) in u.iter().enumerate() {
        let (ef, eb) = (basis(f, n), basis(b, n));
        ff = ff.add(ef.conj().mul(ef));
        fb = fb.add(ef.conj().mul(eb));
        bb = bb.add(eb.conj().mul(eb));
        rf = rf.add(ef.conj().mul(z));
        rb = rb.add(eb.conj().mul(z));
    }
    let (a, c) = solve2(ff, fb, fb.conj(), bb, rf, rb)?;
    let (mut err, mut norm) = (0.0, 0.0);
    for (n, &z) in u.iter().enumerate() {
        let model = a.mul(basis(f, n)).add(c.mul(basis(b, n)));
        err += z.sub(model).abs().powi(2);
        norm += z.abs().powi(2);
    }
    Ok((a.abs(), c.abs(), (err / norm.max(f64::MIN_POSITIVE)).sqrt()))
}

/// The largest and smallest value of `r` over `range`, each refined by a parabola through the
/// sample and its neighbours (when it has both).
fn extremes(r: &[f64], range: std::ops::Range<usize>) -> (f64, f64) {
    let pick = |better: &dyn Fn(f64, f64) -> bool| {
        let mut k = range.start;
        for i in range.clone() {
            if better(r[i], r[k]) {
                k = i;
            }
        }
        if k == 0 || k + 1 >= r.len() {
            return r[k];
        }
        let (a, b, c) = (r[k - 1], r[k], r[k + 1]);
        let d = a - 2.0 * b + c;
        if d == 0.0 {
            return b;
        }
        let x = 0.5 * (a - c) / d;
        if x.abs() > 1.0 {
            return b;
        }
        b - 0.25 * (a - c) * x
    };
    (pick(&|x, y| x > y), pick(&|x, y| x < y))
}

/// The least-squares slope of y over x.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a e^{λ_f t} + b e^{λ_b t} on [0, T].
    fn signal(lf: (f64, f64), lb: (f64, f64), a: f64, b: f64, n: usize, dt: f64) -> Vec<C> {
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                C(lf.0, lf.1)
                    .scale(t)
                    .exp()
                    .scale(a)
                    .add(C(lb.0, lb.1).scale(t).exp().scale(b))
            })
            .collect()
    }

    #[test]
    fn prony_recovers_two_whirls() {
        let w = 2.0 * std::f64::consts::PI * 7.1;
        let (lf, lb) = ((0.0031, w), (-0.44, -0.999 * w));
        let u = signal(lf, lb, 6e-4, 4e-4, 4000, 2e-3);
        let (f, b) = split(prony2(&u, 2e-3).expect("fit")).expect("split");
        assert!(
            (f.0 - lf.0).abs() < 1e-7 && (f.1 - lf.1).abs() < 1e-7,
            "{f:?}"
        );
        assert!(
            (b.0 - lb.0).abs() < 1e-7 && (b.1 - lb.1).abs() < 1e-7,
            "{b:?}"
        );
        let (a, c, misfit) = amplitudes(&u, 2e-3, f, b).expect("amplitudes");
        assert!((a - 6e-4).abs() < 1e-10 && (c - 4e-4).abs() < 1e-10 && misfit < 1e-8);
    }

    #[test]
    fn the_envelope_midline_follows_the_forward_whirl_and_the_maxima_do_not() {
        // A forward whirl growing at 0.003/s under a backward one decaying at 0.44/s: the
        // midline (r_max + r_min)/2 grows at about 0.003/s (within 20%: the backward whirl's
        // decay within each period biases it, measured 0.0026/s), the maxima fall.
        let w = 2.0 * std::f64::consts::PI * 7.1;
        let dt = 2e-3;
        let u = signal((0.003, w), (-0.44, -w), 6e-4, 2e-4, 3000, dt);
        let t: Vec<f64> = (0..u.len()).map(|k| k as f64 * dt).collect();
        let run = Strike {
            spin: 7.2,
            t,
            tip_y: u.iter().map(|z| z.0).collect(),
            tip_z: u.iter().map(|z| z.1).collect(),
            steps: 0,
            wall: Duration::ZERO,
        };
        let m = measure(&run, 0.0).expect("measure");
        assert!((m.sigma_forward - 0.003).abs() < 1e-7, "{m:?}");
        assert!((m.sigma_envelope - 0.003).abs() < 6e-4, "{m:?}");
        assert!(m.sigma_maxima < -0.01, "{m:?}");
    }

    #[test]
    fn the_prediction_changes_sign_at_the_first_frequency() {
        let (f, b) = predicted_sigma(2.2e-4, 7.0975, 7.0975);
        assert_eq!(f, 0.0);
        assert!(b < 0.0);
        // The brief's figures: -0.0030 and +0.0031 1/s at 7.0 and 7.2 rev/s.
        assert!((predicted_sigma(2.2e-4, 7.0975, 7.0).0 + 0.003005).abs() < 1e-6);
        assert!((predicted_sigma(2.2e-4, 7.0975, 7.2).0 - 0.003159).abs() < 1e-6);
    }

    #[test]
    fn bad_settings_and_signals_are_errors_not_panics() {
        let short = Settings {
            t_end: 3.0,
            ..Settings::default()
        };
        assert!(strike(7.0, &short).is_err());
        assert!(strike(f64::NAN, &Settings::default()).is_err());
        let bad = Settings {
            rtol: -1.0,
            ..Settings::default()
        };
        assert!(bad.validate().is_err());
        let empty = Strike {
            spin: 7.0,
            t: vec![],
            tip_y: vec![],
            tip_z: vec![],
            steps: 0,
            wall: Duration::ZERO,
        };
        assert!(measure(&empty, 2.0).is_err());
        let zeros = Strike {
            t: (0..1000).map(|k| k as f64 * 0.01).collect(),
            tip_y: vec![0.0; 1000],
            tip_z: vec![0.0; 1000],
            ..empty
        };
        assert!(measure(&zeros, 2.0).is_err());
    }

    #[test]
    fn the_damping_is_read_from_the_model() {
        assert_eq!(model_damping(), Ok(2.2e-4));
        assert_eq!(spin_label(7.0), "7.0");
        assert_eq!(spin_label(7.2), "7.2");
        assert_eq!(spin_label(6.81361), "6.814");
    }
}
