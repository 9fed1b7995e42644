//! Events: where a model's root function ([`crate::Model::roots`]) changes sign, located on the
//! integrator's dense output.
//!
//! After each accepted step [t_a, t_b] the roots are sampled on the interpolant at
//! [`SAMPLES`] evenly spaced times past t_a (the last is t_b). A root that changes sign
//! between two samples is located between them by the Illinois variant of regula falsi on
//! the interpolant, to within `tolerance` in time (the event's time lies in the bracket
//! reported). A root whose samples keep their sign but come nearest zero at an interior
//! sample (a dip: a short contact between two samples) has its extremum searched by golden
//! section over the neighbouring samples; if it crosses zero there, both crossings are
//! located. A dip that no sample sees approach (narrower than the samples' spacing, between
//! samples that fall away from it) is missed: what bounds that is the step size, which a
//! stiff contact law keeps short.
//!
//! An event is logged, not acted on: the step is not restarted at it, which a model whose
//! equations switch at the root needs for its order of accuracy.

use crate::IntegrateError;

/// The samples of the roots in each step.
pub const SAMPLES: usize = 4;

/// Root `root` changed sign at `t`, rising (from negative to positive) or falling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// The time, s: within the tolerance of the crossing on the dense output.
    pub t: f64,
    /// The root function's index ([`crate::Model::root_names`]).
    pub root: usize,
    /// Whether it went from negative to positive.
    pub rising: bool,
}

/// The roots at the end of the last step scanned, and the events found.
#[derive(Debug, Clone, Default)]
pub(crate) struct Roots {
    t: f64,
    g: Vec<f64>,
    /// The events so far, in time order.
    pub(crate) events: Vec<Event>,
}

/// The roots on the dense output: `eval(t, out)`.
pub(crate) type Eval<'a> = dyn FnMut(f64, &mut [f64]) -> Result<(), IntegrateError> + 'a;

impl Roots {
    /// The roots at the start `t`, `n` of them.
    pub(crate) fn start(n: usize, t: f64, eval: &mut Eval<'_>) -> Result<Roots, IntegrateError> {
        let mut g = vec![0.0; n];
        if n > 0 {
            eval(t, &mut g)?;
        }
        Ok(Roots {
            t,
            g,
            events: Vec::new(),
        })
    }

    /// Scans the step from the last end to `b` (module docs) and logs its events.
    pub(crate) fn scan(
        &mut self,
        b: f64,
        tolerance: f64,
        eval: &mut Eval<'_>,
    ) -> Result<(), IntegrateError> {
        let n = self.g.len();
        if n == 0 || b <= self.t {
            return Ok(());
        }
        let a = self.t;
        let mut times = vec![a];
        let mut values = vec![self.g.clone()];
        for k in 1..=SAMPLES {
            let t = if k == SAMPLES {
                b
            } else {
                a + (b - a) * k as f64 / SAMPLES as f64
            };
            let mut g = vec![0.0; n];
            eval(t, &mut g)?;
            times.push(t);
            values.push(g);
        }
        let mut found = Vec::new();
        let series = (0..n).map(|i| (i, values.iter().map(|g| g[i]).collect::<Vec<f64>>()));
        for (i, samples) in series {
            let at = |k: usize| samples[k];
            for k in 1..times.len() {
                let (g0, g1) = (at(k - 1), at(k));
                if crosses(g0, g1) {
                    let t = locate((i, n), times[k - 1], g0, times[k], g1, tolerance, eval)?;
                    found.push(Event {
                        t,
                        root: i,
                        rising: g1 > g0,
                    });
                }
            }
            // Dips: an interior sample nearer zero than both its neighbours, all of one sign.
            for k in 1..times.len() - 1 {
                let (l, m, r) = (at(k - 1), at(k), at(k + 1));
                let same = (l > 0.0 && m > 0.0 && r > 0.0) || (l < 0.0 && m < 0.0 && r < 0.0);
                if same && m.abs() < l.abs() && m.abs() < r.abs() {
                    let sign = m.signum();
                    let (tm, gm) =
                        extremum((i, n), times[k - 1], times[k + 1], sign, tolerance, eval)?;
                    if gm * sign < 0.0 {
                        let into = locate((i, n), times[k - 1], l, tm, gm, tolerance, eval)?;
                        let out = locate((i, n), tm, gm, times[k + 1], r, tolerance, eval)?;
                        found.push(Event {
                            t: into,
                            root: i,
                            rising: sign < 0.0,
                        });
                        found.push(Event {
                            t: out,
                            root: i,
                            rising: sign > 0.0,
                        });
                    }
                }
            }
        }
        found.sort_by(|x, y| x.t.total_cmp(&y.t).then(x.root.cmp(&y.root)));
        self.events.extend(found);
        self.t = b;
        self.g = values.pop().unwrap_or_default();
        Ok(())
    }
}

/// Whether a root changes sign from `g0` to `g1`: to the other side, or onto zero.
fn crosses(g0: f64, g1: f64) -> bool {
    (g0 < 0.0 && g1 >= 0.0) || (g0 > 0.0 && g1 <= 0.0)
}

/// The time in (t0, t1] where root `i` of `n` crosses zero, between g0 and g1 of opposite
/// signs (or g1 = 0), to `tolerance`: the Illinois method (regula falsi that halves the weight
/// of an end kept twice), the bracket's end on the far side returned.
#[allow(
    clippy::too_many_arguments,
    reason = "a bracket's two ends and what evaluates it"
)]
fn locate(
    (i, n): (usize, usize),
    mut t0: f64,
    mut g0: f64,
    mut t1: f64,
    mut g1: f64,
    tolerance: f64,
    eval: &mut Eval<'_>,
) -> Result<f64, IntegrateError> {
    if g1 == 0.0 {
        return Ok(t1);
    }
    let mut all = vec![0.0; n];
    let mut kept = 0i8;
    for _ in 0..200 {
        let width = t1 - t0;
        if width <= tolerance {
            break;
        }
        let margin = 0.25 * tolerance.min(width);
        let t = (t0 - g0 * width / (g1 - g0)).clamp(t0 + margin, t1 - margin);
        eval(t, &mut all)?;
        let gt = all[i];
        if gt == 0.0 {
            return Ok(t);
        }
        if (gt < 0.0) == (g0 < 0.0) {
            t0 = t;
            g0 = gt;
            if kept == -1 {
                g1 *= 0.5;
            }
            kept = -1;
        } else {
            t1 = t;
            g1 = gt;
            if kept == 1 {
                g0 *= 0.5;
            }
            kept = 1;
        }
    }
    Ok(t1)
}

/// The time in [t0, t1] where root `i` of `n` comes nearest zero from the side `sign` (its
/// minimum for sign > 0, its maximum for sign < 0), by golden section to `tolerance` or until
/// it is through zero, and the root's value there.
fn extremum(
    (i, n): (usize, usize),
    mut t0: f64,
    mut t1: f64,
    sign: f64,
    tolerance: f64,
    eval: &mut Eval<'_>,
) -> Result<(f64, f64), IntegrateError> {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let mut all = vec![0.0; n];
    // The root times `sign`: positive on the samples' side.
    let mut value = |t: f64| -> Result<f64, IntegrateError> {
        eval(t, &mut all)?;
        Ok(all[i] * sign)
    };
    let mut c = t1 - INV_PHI * (t1 - t0);
    let mut d = t0 + INV_PHI * (t1 - t0);
    let (mut gc, mut gd) = (value(c)?, value(d)?);
    for _ in 0..200 {
        if t1 - t0 <= tolerance || gc < 0.0 || gd < 0.0 {
            break;
        }
        if gc < gd {
            t1 = d;
            (d, gd) = (c, gc);
            c = t1 - INV_PHI * (t1 - t0);
            gc = value(c)?;
        } else {
            t0 = c;
            (c, gc) = (d, gd);
            d = t0 + INV_PHI * (t1 - t0);
            gd = value(d)?;
        }
    }
    Ok(if gc < gd {
        (c, gc * sign)
    } else {
        (d, gd * sign)
    })
}
