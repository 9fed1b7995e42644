//! The Campbell diagram: a rotor's modes against its speed, with its critical speeds and its
//! stability threshold.
//!
//! # The sweep
//!
//! At each speed Ω of an even range (rpm; the model's speed param set through
//! [`SpeedParam`]) the model is taken to its operating point, reduced and its modes found
//! ([`OperatingPoint::find_with`], its steadiness checked at the first and last speeds only;
//! [`Reduction::new`], [`crate::lowest_modes`]): the speeds are
//! independent, so threads share them (each with a model of its own from the caller's
//! factory, taking the next speed not yet taken). At each speed the modes kept are the `2N`
//! of lowest natural frequency |λ| that oscillate (ω above round-off: a real mode has no
//! frequency to draw and crosses no excitation line) and are not free motions: a band twice
//! the `N` lines asked for, so that a mode that enters the lowest `N` at some speed is
//! followed from the speeds where it is above them.
//!
//! # Tracking
//!
//! A line of the diagram is one mode followed from speed to speed, not the k-th frequency:
//! lines cross (a forward whirl rising through a backward one falling) and the k-th
//! frequency would jump from one to the other. Modes of consecutive speeds are paired by
//! their shapes, the modal assurance criterion over the differential unknowns
//!
//! ```text
//! MAC(φ_a, φ_b) = |φ_aᴴ φ_b|² / (|φ_a|² |φ_b|²)   (1 for the same shape, 0 for orthogonal ones),
//! ```
//!
//! by the assignment of least total cost 1 − MAC + 10⁻³ |f_a − f_b| / (f_a + f_b) (the
//! Hungarian method; the frequency term only breaks ties, such as a degenerate pair at rest,
//! whose shapes are any two of their plane). A pair continues a line when its MAC is at
//! least 0.2 or its frequencies agree to 10⁻³ (a cluster of equal frequencies has no unique
//! shapes): a split pair at rest pairs with MAC 0.5 (a line of one plane against a circle), a
//! mode entering the band at its top with one leaving it near 0. A line is drawn if its mode
//! is among the `N` lowest at one speed at least.
//!
//! # Critical speeds and the stability threshold
//!
//! A critical speed is where a line's damped frequency f(Ω) meets an excitation line n × Ω
//! (n = 1 the unbalance, 2 a misalignment or a crack), a root of g(Ω) = f(Ω) − n Ω/60 (f in
//! Hz, Ω in rpm); a stability threshold is where a line's real part σ(Ω) changes sign (the
//! onset of a whirl that grows, or its end). Each is bracketed by the sweep, where g changes
//! sign between consecutive speeds of a line (a σ within 1e-8 of |λ| counts as zero: an
//! undamped mode's σ is round-off of either sign), and refined on the speed: the root of the
//! linear interpolation in the bracket, then a probe half the tolerance past it on the side
//! the root lies (which closes the bracket to half the tolerance when the interpolation was
//! that good), and a bisection whenever two steps have not halved the bracket; at each new
//! speed the model is taken to its operating point again and the line's mode is the one
//! whose shape is nearest (MAC) the bracket's ends': first the one eigenvalue nearest the
//! ends' interpolated (Rayleigh-quotient iteration, no other eigenvalue computed), taken if
//! its MAC with an end is at least 0.9 and it lies no farther from the estimate than the
//! ends' eigenvalues from each other, else the band's nearest. It stops when the bracket is narrower
//! than the tolerance, and the speed reported is the interpolation's root in the last
//! bracket, so that the crossing lies in the bracket reported and within the tolerance of
//! the speed.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use mbd_runtime::Model;

use crate::modes::{Select, Whirl, analyse};
use crate::operating::{Guess, OperatingPoint, SpeedParam, Steadiness};
use crate::reduce::Reduction;
use crate::{Complex, Error};

/// The most speeds a sweep takes: a guard against a typo's days of work.
pub const MAX_SPEEDS: usize = 1_000_000;

/// The speeds of a sweep, rpm: `count` evenly from `from` to `to`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Speeds {
    from: f64,
    to: f64,
    count: usize,
}

impl Speeds {
    /// `count` speeds from `from` to `to` (rpm), both included: an error unless both are
    /// finite and zero or more, `from < to` and `2 ≤ count ≤ MAX_SPEEDS`.
    pub fn new(from: f64, to: f64, count: usize) -> Result<Speeds, Error> {
        if !(from.is_finite() && to.is_finite()) {
            return Err(Error::new(format!(
                "the speeds {from} to {to} rpm are not finite numbers"
            )));
        }
        if from < 0.0 || to < 0.0 {
            return Err(Error::new(format!(
                "the speeds {from} to {to} rpm: a speed must be zero or more (a shaft that spins the other way is a shaft whose axis points the other way)"
            )));
        }
        if from >= to {
            return Err(Error::new(format!(
                "the speed range {from} to {to} rpm is empty: the first speed must be below the last"
            )));
        }
        if count < 2 {
            return Err(Error::new(format!(
                "{count} speed{}: a sweep needs at least two",
                if count == 1 { "" } else { "s" }
            )));
        }
        if count > MAX_SPEEDS {
            return Err(Error::new(format!(
                "{count} speeds: a sweep takes at most {MAX_SPEEDS}"
            )));
        }
        Ok(Speeds { from, to, count })
    }

    /// The first speed, rpm.
    pub fn from(&self) -> f64 {
        self.from
    }

    /// The last speed, rpm.
    pub fn to(&self) -> f64 {
        self.to
    }

    /// The number of speeds.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The speeds, rpm, the last exactly `to`.
    pub fn values(&self) -> Vec<f64> {
        let step = (self.to - self.from) / (self.count - 1) as f64;
        (0..self.count)
            .map(|i| {
                if i + 1 == self.count {
                    self.to
                } else {
                    self.from + step * i as f64
                }
            })
            .collect()
    }
}

/// What a sweep computes.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The speeds.
    pub speeds: Speeds,
    /// The number of lines N: the modes of lowest natural frequency that oscillate and are not
    /// free (module docs).
    pub modes: usize,
    /// The orders n of the excitation lines n × Ω.
    pub harmonics: Vec<f64>,
    /// The width, rpm, to which each critical speed and threshold is bracketed.
    pub tolerance: f64,
    /// The threads the speeds are shared by.
    pub threads: usize,
}

impl Settings {
    /// The sweep over `speeds` with the defaults: 12 lines, the 1× line, a tolerance of 1e-4
    /// of the range ([`Settings::default_tolerance`]) and a thread per core.
    pub fn new(speeds: Speeds) -> Settings {
        Settings {
            speeds,
            modes: 12,
            harmonics: vec![1.0],
            tolerance: Settings::default_tolerance(&speeds),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }

    /// 1e-4 of the speed range, rpm: for 0–6000 rpm, 0.6 rpm.
    pub fn default_tolerance(speeds: &Speeds) -> f64 {
        1e-4 * (speeds.to - speeds.from)
    }

    /// An error unless there is a line at least, every harmonic is positive and the
    /// tolerance is a positive number.
    pub fn validate(&self) -> Result<(), Error> {
        if self.modes == 0 {
            return Err(Error::new(
                "a Campbell diagram of no mode: ask for one at least",
            ));
        }
        if let Some(h) = self
            .harmonics
            .iter()
            .find(|h| !(h.is_finite() && **h > 0.0))
        {
            return Err(Error::new(format!(
                "the harmonic {h}: an excitation line n × Ω needs a positive n"
            )));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(Error::new(format!(
                "the tolerance {} rpm must be a positive number",
                self.tolerance
            )));
        }
        Ok(())
    }
}

/// The Campbell diagram of a model (module docs).
#[derive(Clone, Debug)]
pub struct Campbell {
    /// The speeds of the sweep, rpm.
    pub speeds: Vec<f64>,
    /// The lines, by the speed they start at, then by frequency there.
    pub lines: Vec<Line>,
    /// The orders of the excitation lines.
    pub harmonics: Vec<f64>,
    /// The critical speeds, ascending.
    pub criticals: Vec<Critical>,
    /// The speeds where a line's σ changes sign, ascending.
    pub thresholds: Vec<Threshold>,
    /// The tolerance the crossings were refined to, rpm.
    pub tolerance: f64,
    /// The number of states at the first speed.
    pub states: usize,
    /// The speeds taken to refine the crossings.
    pub refinements: usize,
    /// The wall time of the sweep and of the refinement.
    pub timing: Timing,
    /// What the diagram should say besides: the operating point's notes at the first and last
    /// speeds, modes outside the lines that grow, crossings that could not be followed.
    pub notes: Vec<String>,
}

/// Where a sweep's time went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    /// The speeds of the sweep (their operating points, reductions and modes, in parallel).
    pub sweep: Duration,
    /// The crossings' refinement (in parallel).
    pub refinement: Duration,
}

impl Campbell {
    /// The lowest speed where a line becomes unstable, if any.
    pub fn onset(&self) -> Option<&Threshold> {
        self.thresholds.iter().find(|t| t.onset)
    }
}

/// One mode followed over the speeds.
#[derive(Clone, Debug)]
pub struct Line {
    /// Its points, speed ascending (a line may start and end inside the range).
    pub points: Vec<LinePoint>,
}

impl Line {
    /// The whirl it has at most of its points (forward before backward before the others on
    /// a tie).
    pub fn whirl(&self) -> Whirl {
        let order = [Whirl::Forward, Whirl::Backward, Whirl::Mixed, Whirl::None];
        let count = |w: Whirl| self.points.iter().filter(|p| p.whirl == w).count();
        order
            .into_iter()
            .max_by(|a, b| count(*a).cmp(&count(*b)).then(rank(*b).cmp(&rank(*a))))
            .unwrap_or(Whirl::None)
    }
}

fn rank(w: Whirl) -> usize {
    match w {
        Whirl::Forward => 0,
        Whirl::Backward => 1,
        Whirl::Mixed => 2,
        Whirl::None => 3,
    }
}

/// A line's mode at one speed of the sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinePoint {
    /// The speed's index in [`Campbell::speeds`].
    pub speed: usize,
    /// The speed, rpm.
    pub rpm: f64,
    /// λ = σ + iω, 1/s.
    pub eigenvalue: Complex,
    /// ζ = −σ/|λ|.
    pub damping_ratio: f64,
    /// The whirl there.
    pub whirl: Whirl,
    /// Whether it is among the `N` lowest there.
    pub kept: bool,
}

impl LinePoint {
    /// The damped frequency, Hz.
    pub fn hz(&self) -> f64 {
        self.eigenvalue.im / std::f64::consts::TAU
    }
}

/// A critical speed: a line crossing an excitation line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Critical {
    /// The line's index in [`Campbell::lines`].
    pub line: usize,
    /// The excitation's order n.
    pub harmonic: f64,
    /// The speed, rpm.
    pub rpm: f64,
    /// The frequency there, n Ω/60, Hz.
    pub hz: f64,
    /// The mode's whirl there.
    pub whirl: Whirl,
    /// Its damping ratio there.
    pub damping_ratio: f64,
    /// The bracket the crossing lies in, rpm.
    pub bracket: [f64; 2],
}

/// A speed where a line's real part changes sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Threshold {
    /// The line's index in [`Campbell::lines`].
    pub line: usize,
    /// The speed, rpm.
    pub rpm: f64,
    /// The mode's damped frequency there, Hz.
    pub hz: f64,
    /// The mode's whirl there.
    pub whirl: Whirl,
    /// Unstable above it (σ rises through zero), or stable again above it.
    pub onset: bool,
    /// The bracket the crossing lies in, rpm.
    pub bracket: [f64; 2],
}

/// A mode at one speed, as tracking sees it.
#[derive(Clone, Debug)]
struct Tracked {
    eigenvalue: Complex,
    damping_ratio: f64,
    whirl: Whirl,
    /// The shape over the differential unknowns, and its squared norm.
    shape: Vec<Complex>,
    norm: f64,
}

impl Tracked {
    fn hz(&self) -> f64 {
        self.eigenvalue.im / std::f64::consts::TAU
    }
}

/// The modes of one speed.
#[derive(Clone, Debug)]
struct Point {
    /// The band (module docs), by natural frequency.
    band: Vec<Tracked>,
    /// The eigenvalues that grow (σ > 0, not free), of all modes.
    unstable: Vec<Complex>,
    notes: Vec<String>,
    states: usize,
}

/// The least MAC of a pair that continues a line (module docs).
const MAC_CONTINUES: f64 = 0.2;
/// Frequencies this close (relatively) continue a line whatever their shapes.
const SAME_FREQUENCY: f64 = 1e-3;
/// The weight of the frequencies in the cost of a pairing.
const TIE_BREAK: f64 = 1e-3;
/// A real part within this of |λ| is zero to round-off (the balanced eigenvalues' error on
/// the pump, a perturbation of one ulp, is 1e-8 of |λ| at most; an undamped rotor's 1e-13).
const SIGMA_NOISE: f64 = 1e-8;

/// The Campbell diagram of the models `factory` makes (one per thread, their params set but
/// the speed), their speed set through `speed` (module docs).
pub fn campbell<M, F>(
    factory: F,
    speed: &SpeedParam,
    settings: &Settings,
) -> Result<Campbell, Error>
where
    M: Model,
    F: Fn() -> Result<M, Error> + Sync,
{
    settings.validate()?;
    let speeds = settings.speeds.values();
    let band = 2 * settings.modes;
    let start = Instant::now();
    let indices: Vec<usize> = (0..speeds.len()).collect();
    let points = parallel(settings.threads, &indices, &factory, |model, &i| {
        // Steadiness does not depend on the speed: checked at the ends of the range.
        let steadiness = if i == 0 || i + 1 == speeds.len() {
            Steadiness::Check
        } else {
            Steadiness::Assume
        };
        point(model, speed, speeds[i], band, steadiness)
    })?;
    let sweep = start.elapsed();
    let lines = track(&points, settings.modes);
    // The brackets: where g changes sign along a line, between consecutive points whose
    // g is not zero (to its noise).
    let mut tasks: Vec<Task> = Vec::new();
    let kinds: Vec<Kind> = settings
        .harmonics
        .iter()
        .map(|&h| Kind::Critical(h))
        .chain([Kind::Threshold])
        .collect();
    for (l, line) in lines.iter().enumerate() {
        for &kind in &kinds {
            let mut last: Option<End> = None;
            for &(s, m) in line {
                let mode = &points[s].band[m];
                let g = kind.g(mode, speeds[s]);
                if kind.is_zero(mode, g) {
                    continue;
                }
                let end = End {
                    rpm: speeds[s],
                    mode: mode.clone(),
                    g,
                };
                if let Some(lo) = last.take().filter(|lo| (lo.g < 0.0) != (g < 0.0)) {
                    tasks.push(Task {
                        line: l,
                        kind,
                        lo,
                        hi: end.clone(),
                    });
                }
                last = Some(end);
            }
        }
    }
    let tolerance = settings.tolerance;
    let start = Instant::now();
    let refined = if tasks.is_empty() {
        Vec::new()
    } else {
        parallel(settings.threads, &tasks, &factory, |model, task| {
            refine(model, speed, band, task, tolerance)
        })?
    };
    let refinement = start.elapsed();
    let mut criticals = Vec::new();
    let mut thresholds = Vec::new();
    let mut notes = Vec::new();
    let mut refinements = 0;
    for (task, found) in tasks.iter().zip(refined) {
        refinements += found.evaluations;
        if let Some(note) = found.note {
            notes.push(note);
        }
        match task.kind {
            Kind::Critical(h) => criticals.push(Critical {
                line: task.line,
                harmonic: h,
                rpm: found.rpm,
                hz: h * found.rpm / 60.0,
                whirl: found.whirl,
                damping_ratio: found.damping_ratio,
                bracket: found.bracket,
            }),
            Kind::Threshold => thresholds.push(Threshold {
                line: task.line,
                rpm: found.rpm,
                hz: found.hz,
                whirl: found.whirl,
                onset: task.lo.g < 0.0,
                bracket: found.bracket,
            }),
        }
    }
    criticals.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
    thresholds.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
    // Modes outside the lines that grow: the lines' eigenvalues are the band's own values.
    let mut outside: Vec<(f64, Complex)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let on_lines = |l: &Complex| {
            lines
                .iter()
                .flatten()
                .any(|&(s, m)| s == i && p.band[m].eigenvalue == *l)
        };
        if let Some(l) = p.unstable.iter().find(|l| !on_lines(l)) {
            outside.push((speeds[i], *l));
        }
    }
    if let (Some(first), Some(last)) = (outside.first(), outside.last()) {
        notes.push(format!(
            "a mode outside the {} lines grows at {} of the speeds, from {} to {} rpm (at {} rpm: σ = {:.4e} 1/s, {:.4} Hz): more lines (--modes) would show it",
            settings.modes,
            outside.len(),
            shown(first.0),
            shown(last.0),
            shown(first.0),
            first.1.re,
            first.1.im / std::f64::consts::TAU
        ));
    }
    let (first, last) = (&points[0], &points[points.len() - 1]);
    for (p, rpm) in [(first, speeds[0]), (last, speeds[speeds.len() - 1])] {
        for note in &p.notes {
            notes.push(format!("at {} rpm: {note}", shown(rpm)));
        }
    }
    let lines = lines
        .iter()
        .map(|line| Line {
            points: line
                .iter()
                .map(|&(s, m)| {
                    let t = &points[s].band[m];
                    LinePoint {
                        speed: s,
                        rpm: speeds[s],
                        eigenvalue: t.eigenvalue,
                        damping_ratio: t.damping_ratio,
                        whirl: t.whirl,
                        kept: m < settings.modes,
                    }
                })
                .collect(),
        })
        .collect();
    Ok(Campbell {
        speeds,
        lines,
        harmonics: settings.harmonics.clone(),
        criticals,
        thresholds,
        tolerance,
        states: first.states,
        refinements,
        timing: Timing { sweep, refinement },
        notes,
    })
}

use mbd_runtime::contract::rules::shown;

/// A thread's model, and the correction of its last operating point: the start of the next
/// search, a speed or two away ([`OperatingPoint::find_from`]).
struct Worker<M> {
    model: M,
    guess: Option<Guess>,
}

/// `f` of each item, in `threads` threads that each take the next item not yet taken, with a
/// model of their own. The first error by item wins; the others stop at their next item.
fn parallel<M, F, I, T>(
    threads: usize,
    items: &[I],
    factory: &F,
    f: impl Fn(&mut Worker<M>, &I) -> Result<T, Error> + Sync,
) -> Result<Vec<T>, Error>
where
    M: Model,
    F: Fn() -> Result<M, Error> + Sync,
    I: Sync,
    T: Send,
{
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<T, Error>>>> =
        Mutex::new((0..items.len()).map(|_| None).collect());
    let threads = threads.clamp(1, items.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let store = |i: usize, r: Result<T, Error>| {
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                };
                let mut worker = match factory() {
                    Ok(model) => Worker { model, guess: None },
                    Err(e) => {
                        failed.store(true, Ordering::Relaxed);
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i < items.len() {
                            store(i, Err(e));
                        }
                        return;
                    }
                };
                while !failed.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else {
                        break;
                    };
                    store(i, f(&mut worker, item));
                }
            });
        }
    });
    let results = results
        .into_inner()
        .map_err(|_| Error::new("a thread of the sweep panicked"))?;
    // The first error by item; items after a failure may be missing.
    let mut out = Vec::with_capacity(items.len());
    for r in results {
        match r {
            Some(Ok(t)) => out.push(t),
            Some(Err(e)) => return Err(e),
            None => {}
        }
    }
    if out.len() != items.len() {
        return Err(Error::new(
            "a thread of the sweep stopped before its work was done",
        ));
    }
    Ok(out)
}

/// The modes of the model at `rpm`: its band (module docs) and the eigenvalues that grow.
fn point<M: Model>(
    worker: &mut Worker<M>,
    speed: &SpeedParam,
    rpm: f64,
    band: usize,
    steadiness: Steadiness,
) -> Result<Point, Error> {
    let (op, reduction) = linearised(worker, speed, rpm, steadiness)?;
    described(&op, &reduction, rpm, Select::Lowest(band))
}

/// The model at `rpm` at its operating point, and reduced; the point's correction kept as the
/// worker's next guess.
fn linearised<'m, M: Model>(
    worker: &'m mut Worker<M>,
    speed: &SpeedParam,
    rpm: f64,
    steadiness: Steadiness,
) -> Result<(OperatingPoint<&'m M>, Reduction), Error> {
    let at = |e: Error| Error::new(format!("at {} rpm: {e}", shown(rpm)));
    worker
        .model
        .set_param(&speed.name, speed.value_for_rpm(rpm))
        .map_err(|e| at(Error::new(e.to_string())))?;
    let op =
        OperatingPoint::find_from(&worker.model, steadiness, worker.guess.as_ref()).map_err(at)?;
    worker.guess = Some(op.guess());
    let reduction = Reduction::new(&op).map_err(at)?;
    Ok((op, reduction))
}

/// The modes `select` asks for at an operating point, as a [`Point`].
fn described<M: Model>(
    op: &OperatingPoint<M>,
    reduction: &Reduction,
    rpm: f64,
    select: Select,
) -> Result<Point, Error> {
    let at = |e: Error| Error::new(format!("at {} rpm: {e}", shown(rpm)));
    let analysed = analyse(op, reduction, select).map_err(at)?;
    let differential = op.model.differential();
    let band = analysed
        .modes
        .into_iter()
        .map(|m| {
            let shape: Vec<Complex> = m
                .shape
                .iter()
                .zip(differential)
                .filter(|(_, d)| **d)
                .map(|(x, _)| *x)
                .collect();
            let norm = shape.iter().map(|x| x.norm_sqr()).sum();
            Tracked {
                eigenvalue: m.eigenvalue,
                damping_ratio: m.damping_ratio,
                whirl: m.whirl,
                shape,
                norm,
            }
        })
        .collect();
    Ok(Point {
        band,
        unstable: analysed
            .eigenvalues
            .into_iter()
            .filter(|l| l.re > 0.0)
            .collect(),
        notes: op.notes.clone(),
        states: reduction.states(),
    })
}

/// MAC(a, b) (module docs).
fn mac(a: &Tracked, b: &Tracked) -> f64 {
    if a.norm == 0.0 || b.norm == 0.0 {
        return 0.0;
    }
    let dot = a
        .shape
        .iter()
        .zip(&b.shape)
        .fold(Complex::new(0.0, 0.0), |acc, (x, y)| acc + x.conj() * y);
    dot.norm_sqr() / (a.norm * b.norm)
}

/// The cost of pairing a with b (module docs).
fn cost(a: &Tracked, b: &Tracked) -> f64 {
    let (fa, fb) = (a.hz(), b.hz());
    1.0 - mac(a, b) + TIE_BREAK * (fa - fb).abs() / (fa + fb).max(f64::MIN_POSITIVE)
}

/// Whether the pair continues a line (module docs).
fn continues(a: &Tracked, b: &Tracked) -> bool {
    let (fa, fb) = (a.hz(), b.hz());
    mac(a, b) >= MAC_CONTINUES || (fa - fb).abs() <= SAME_FREQUENCY * fa.max(fb)
}

/// The lines: chains of (speed, mode in its band) by the pairings of consecutive speeds, kept
/// when among the `n` lowest somewhere, by the speed they start at and their frequency there
/// (of a pair of one frequency, the more forward first).
fn track(points: &[Point], n: usize) -> Vec<Vec<(usize, usize)>> {
    let mut lines: Vec<Vec<(usize, usize)>> = Vec::new();
    // The line each mode of the previous speed is on.
    let mut previous: Vec<usize> = Vec::new();
    for (s, p) in points.iter().enumerate() {
        let mut current = vec![usize::MAX; p.band.len()];
        if s > 0 {
            let before = &points[s - 1].band;
            let costs: Vec<Vec<f64>> = before
                .iter()
                .map(|a| p.band.iter().map(|b| cost(a, b)).collect())
                .collect();
            for (a, b) in assignment(&costs) {
                if continues(&before[a], &p.band[b]) {
                    let line = previous[a];
                    lines[line].push((s, b));
                    current[b] = line;
                }
            }
        }
        for (m, slot) in current.iter_mut().enumerate() {
            if *slot == usize::MAX {
                *slot = lines.len();
                lines.push(vec![(s, m)]);
            }
        }
        previous = current;
    }
    let mut kept: Vec<Vec<(usize, usize)>> = lines
        .into_iter()
        .filter(|line| line.iter().any(|&(_, m)| m < n))
        .collect();
    kept.sort_by(|a, b| {
        let (sa, ma) = a[0];
        let (sb, mb) = b[0];
        sa.cmp(&sb).then(
            points[sa].band[ma]
                .hz()
                .total_cmp(&points[sb].band[mb].hz()),
        )
    });
    // Of a pair that starts at one frequency (at rest), the more forward first.
    let forward = |line: &[(usize, usize)]| {
        let count = |w: Whirl| {
            line.iter()
                .filter(|&&(s, m)| points[s].band[m].whirl == w)
                .count() as isize
        };
        count(Whirl::Forward) - count(Whirl::Backward)
    };
    for i in 1..kept.len() {
        let ((sa, ma), (sb, mb)) = (kept[i - 1][0], kept[i][0]);
        let (fa, fb) = (points[sa].band[ma].hz(), points[sb].band[mb].hz());
        if sa == sb && (fb - fa) <= 1e-9 * fb && forward(&kept[i]) > forward(&kept[i - 1]) {
            kept.swap(i - 1, i);
        }
    }
    kept
}

/// The pairs (row, column) of least total cost, each row and column in one pair at most
/// (as many pairs as the smaller side has).
fn assignment(costs: &[Vec<f64>]) -> Vec<(usize, usize)> {
    let rows = costs.len();
    let cols = costs.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    if rows <= cols {
        hungarian(costs, cols).into_iter().enumerate().collect()
    } else {
        let transposed: Vec<Vec<f64>> = (0..cols)
            .map(|c| (0..rows).map(|r| costs[r][c]).collect())
            .collect();
        hungarian(&transposed, rows)
            .into_iter()
            .enumerate()
            .map(|(c, r)| (r, c))
            .collect()
    }
}

/// The Hungarian method (Kuhn–Munkres with potentials, O(n² m)): each of the n rows of
/// `cost` assigned a distinct column of the m ≥ n, with the least total cost.
fn hungarian(cost: &[Vec<f64>], m: usize) -> Vec<usize> {
    let n = cost.len();
    // 1-based, column 0 a sentinel: p[j] the row on column j, u and v the potentials.
    let (mut u, mut v) = (vec![0.0; n + 1], vec![0.0; m + 1]);
    let (mut p, mut way) = (vec![0usize; m + 1], vec![0usize; m + 1]);
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut least = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let (mut delta, mut j1) = (f64::INFINITY, 0);
            for j in 1..=m {
                if !used[j] {
                    let reduced = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if reduced < least[j] {
                        least[j] = reduced;
                        way[j] = j0;
                    }
                    if least[j] < delta {
                        delta = least[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    least[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut row_to = vec![0; n];
    for j in 1..=m {
        if p[j] != 0 {
            row_to[p[j] - 1] = j - 1;
        }
    }
    row_to
}

/// What a crossing is of.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// The excitation line of this order: g = f − n Ω/60.
    Critical(f64),
    /// The real part: g = σ.
    Threshold,
}

impl Kind {
    fn g(self, mode: &Tracked, rpm: f64) -> f64 {
        match self {
            Kind::Critical(n) => mode.hz() - n * rpm / 60.0,
            Kind::Threshold => mode.eigenvalue.re,
        }
    }

    /// Whether g is zero to its noise: σ within [`SIGMA_NOISE`] of |λ| (an undamped mode's
    /// σ is round-off of either sign, which is no threshold); a frequency's g exactly.
    fn is_zero(self, mode: &Tracked, g: f64) -> bool {
        match self {
            Kind::Critical(_) => g == 0.0,
            Kind::Threshold => g.abs() <= SIGMA_NOISE * mode.eigenvalue.norm(),
        }
    }
}

/// One end of a bracket.
#[derive(Clone, Debug)]
struct End {
    rpm: f64,
    mode: Tracked,
    g: f64,
}

/// A crossing to refine.
#[derive(Clone, Debug)]
struct Task {
    line: usize,
    kind: Kind,
    lo: End,
    hi: End,
}

/// A crossing refined.
#[derive(Clone, Debug)]
struct Refined {
    rpm: f64,
    hz: f64,
    whirl: Whirl,
    damping_ratio: f64,
    bracket: [f64; 2],
    evaluations: usize,
    note: Option<String>,
}

/// The crossing of `task` refined to a bracket narrower than `tolerance` (module docs).
fn refine<M: Model>(
    model: &mut Worker<M>,
    speed: &SpeedParam,
    band: usize,
    task: &Task,
    tolerance: f64,
) -> Result<Refined, Error> {
    let (mut lo, mut hi) = (task.lo.clone(), task.hi.clone());
    let mut evaluations = 0;
    let mut note = None;
    // The bracket's width two steps ago, to see whether interpolation stalls.
    let mut widths: [f64; 2] = [f64::INFINITY; 2];
    // The end the last interpolation step moved, which the next step probes past.
    let mut probe: Option<bool> = None;
    while hi.rpm - lo.rpm > tolerance {
        let width = hi.rpm - lo.rpm;
        let x = if widths[0] <= 2.0 * width {
            // Two steps without halving: bisect.
            probe = None;
            0.5 * (lo.rpm + hi.rpm)
        } else if let Some(moved_lo) = probe.take() {
            if moved_lo {
                lo.rpm + 0.5 * tolerance
            } else {
                hi.rpm - 0.5 * tolerance
            }
        } else {
            let root = lo.rpm - lo.g * (hi.rpm - lo.rpm) / (hi.g - lo.g);
            probe = Some(true);
            root.clamp(lo.rpm + 0.25 * tolerance, hi.rpm - 0.25 * tolerance)
        };
        widths = [widths[1], width];
        let (op, reduction) = linearised(model, speed, x, Steadiness::Assume)?;
        evaluations += 1;
        // The line's mode: first the one eigenvalue nearest the ends' interpolated, taken if
        // its shape is the ends' (MAC ≥ 0.9 with one: no other eigenvalue is computed); else
        // the band's shape nearest the ends'.
        let s = (x - lo.rpm) / (hi.rpm - lo.rpm);
        let estimate = lo.mode.eigenvalue + (hi.mode.eigenvalue - lo.mode.eigenvalue) * s;
        let near = described(&op, &reduction, x, Select::Near(estimate))?;
        // Taken only as the ends' mode: their shape, and an eigenvalue no farther from the
        // estimate than the ends' are from each other (or 1e-3 of its size).
        let reach = (hi.mode.eigenvalue - lo.mode.eigenvalue)
            .norm()
            .max(1e-3 * estimate.norm());
        let p = match near.band.first() {
            Some(m)
                if m.eigenvalue.im > 0.0
                    && (m.eigenvalue - estimate).norm() <= reach
                    && mac(m, &lo.mode).max(mac(m, &hi.mode)) >= 0.9 =>
            {
                near
            }
            _ => described(&op, &reduction, x, Select::Lowest(band))?,
        };
        let best = p
            .band
            .iter()
            .map(|m| (mac(m, &lo.mode).max(mac(m, &hi.mode)), m))
            .max_by(|a, b| {
                a.0.total_cmp(&b.0).then(
                    // On a tie, the frequency nearer the ends'.
                    frequency_gap(b.1, &lo.mode, &hi.mode)
                        .total_cmp(&frequency_gap(a.1, &lo.mode, &hi.mode)),
                )
            });
        let Some((_, mode)) =
            best.filter(|(_, m)| continues(m, &lo.mode) || continues(m, &hi.mode))
        else {
            note = Some(format!(
                "the mode of line {} could not be followed into {} rpm: its crossing is interpolated in [{}, {}] rpm",
                task.line + 1,
                shown(x),
                shown(lo.rpm),
                shown(hi.rpm)
            ));
            break;
        };
        let g = task.kind.g(mode, x);
        let end = End {
            rpm: x,
            mode: mode.clone(),
            g,
        };
        if g == 0.0 {
            lo = end.clone();
            hi = end;
            break;
        }
        let moved_lo = (g < 0.0) == (lo.g < 0.0);
        if moved_lo {
            lo = end;
        } else {
            hi = end;
        }
        // A probe follows an interpolation step, past the end it moved.
        if let Some(p) = probe.as_mut() {
            *p = moved_lo;
        }
    }
    let t = if hi.g == lo.g {
        0.5
    } else {
        (-lo.g / (hi.g - lo.g)).clamp(0.0, 1.0)
    };
    let rpm = lo.rpm + t * (hi.rpm - lo.rpm);
    let near = if t < 0.5 { &lo.mode } else { &hi.mode };
    Ok(Refined {
        rpm,
        hz: lo.mode.hz() + t * (hi.mode.hz() - lo.mode.hz()),
        whirl: near.whirl,
        damping_ratio: lo.mode.damping_ratio + t * (hi.mode.damping_ratio - lo.mode.damping_ratio),
        bracket: [lo.rpm, hi.rpm],
        evaluations,
        note,
    })
}

/// How far m's frequency is from the nearer of the ends', Hz.
fn frequency_gap(m: &Tracked, a: &Tracked, b: &Tracked) -> f64 {
    (m.hz() - a.hz()).abs().min((m.hz() - b.hz()).abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hungarian method against every permutation of small matrices.
    #[test]
    fn the_assignment_is_the_cheapest() {
        let mut seed = 7u64;
        let mut random = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (rows, cols) in [(1, 1), (2, 3), (3, 3), (4, 2), (4, 5), (5, 5)] {
            for _ in 0..20 {
                let costs: Vec<Vec<f64>> = (0..rows)
                    .map(|_| (0..cols).map(|_| random()).collect())
                    .collect();
                let pairs = assignment(&costs);
                assert_eq!(pairs.len(), rows.min(cols));
                let total: f64 = pairs.iter().map(|&(r, c)| costs[r][c]).sum();
                assert!(
                    (total - cheapest(&costs)).abs() < 1e-12,
                    "{costs:?}: {pairs:?}"
                );
            }
        }
    }

    /// The least total cost by trying every injection of the smaller side.
    fn cheapest(costs: &[Vec<f64>]) -> f64 {
        let (rows, cols) = (costs.len(), costs[0].len());
        fn go(costs: &[Vec<f64>], r: usize, used: &mut Vec<bool>, transposed: bool) -> f64 {
            let (rows, cols) = if transposed {
                (costs[0].len(), costs.len())
            } else {
                (costs.len(), costs[0].len())
            };
            if r == rows {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for c in 0..cols {
                if !used[c] {
                    used[c] = true;
                    let x = if transposed { costs[c][r] } else { costs[r][c] };
                    best = best.min(x + go(costs, r + 1, used, transposed));
                    used[c] = false;
                }
            }
            best
        }
        if rows <= cols {
            go(costs, 0, &mut vec![false; cols], false)
        } else {
            go(costs, 0, &mut vec![false; rows], true)
        }
    }

    #[test]
    fn speeds_are_refused_unless_a_range() {
        assert!(Speeds::new(3000.0, 1000.0, 10).is_err());
        assert!(Speeds::new(1000.0, 1000.0, 10).is_err());
        assert!(Speeds::new(0.0, 1000.0, 1).is_err());
        assert!(Speeds::new(-10.0, 1000.0, 10).is_err());
        assert!(Speeds::new(0.0, f64::NAN, 10).is_err());
        let s = Speeds::new(0.0, 6000.0, 101).unwrap();
        let v = s.values();
        assert_eq!((v.len(), v[0], v[100]), (101, 0.0, 6000.0));
        assert!((v[1] - 60.0).abs() < 1e-12);
    }
}
