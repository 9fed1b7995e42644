//! The metrics of a case: a plan's `[[metric]]` entries resolved against the model's outputs
//! and bearings ([`Metrics::resolve`]), and computed as the run goes by a sink
//! ([`Accumulator`]: per metric a few running numbers, never the time series), plus for a
//! model with touchdown bearings three columns per bearing from the run's contacts
//! ([`crate::contacts::ContactLog`]): `<td>.contact` (1 if the rotor touched it, else 0),
//! `<td>.contacts` (the contacts) and `<td>.peak_force` (the largest normal force, N).
//!
//! The statistics are taken over the rows, at the plan's `dt_out` and at the ends of each
//! window (which are output times themselves, so a window holds exactly its ends): `max`,
//! `min`, `absmax`, `rms` (√(Σv²/n)) and `mean` (Σv/n) over the rows in the window, `margin`
//! = 1 − absmax/clearance.

use mbd_runtime::contract::description::Description;
use mbd_runtime::{Header, Sink};

use crate::contacts::Contact;
use crate::error::Error;

use super::plan::{Clearance, Located, Plan, RESERVED, Stat, located_error};

/// What one metric is computed of.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A statistic of output column `output` over the times `window` (all of them: `None`).
    Output {
        /// The output's column.
        output: usize,
        /// The statistic (for `Margin`, of the absolute maximum).
        stat: Stat,
        /// `[t0, t1]`, inclusive.
        window: Option<[f64; 2]>,
        /// For a margin, the clearance, m.
        clearance: Option<f64>,
    },
    /// A touchdown bearing's contacts.
    Contact {
        /// The bearing.
        bearing: String,
        /// Which number of them.
        what: ContactColumn,
    },
}

/// The columns of a touchdown bearing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactColumn {
    /// 1 if it had a contact (an onset, or a penetration from the start), else 0.
    Any,
    /// The number of contacts.
    Count,
    /// The largest normal force over its contacts, N (0 without one).
    PeakForce,
}

/// One resolved metric.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// Its column's name.
    pub name: String,
    /// What it is.
    pub kind: Kind,
    /// What it is, in words, for the setup file (a change refuses an old directory).
    pub about: String,
}

/// The metrics of a plan for one model.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// In the order of the table's columns.
    pub metrics: Vec<Metric>,
    /// The output times the metrics are computed at: every `dt_out` and each window's ends,
    /// sorted.
    pub times: Vec<f64>,
    /// The model's output names (for messages).
    outputs: Vec<String>,
}

impl Metrics {
    /// The metrics of `plan` for a model with these outputs and description: each
    /// `[[metric]]`'s output and bearing looked up (an unknown name is an error naming the
    /// entry and listing the names there are), or without entries the absolute maximum of
    /// every output (`<output>.absmax`); then the touchdown bearings' columns.
    pub fn resolve(
        plan: &Plan,
        outputs: &[String],
        description: Option<&Description>,
    ) -> Result<Metrics, Error> {
        let mut metrics = Vec::new();
        let output = |o: &Located<String>, metric: &str| {
            outputs.iter().position(|n| *n == o.value).ok_or_else(|| {
                located_error(
                    &plan.path,
                    o.at,
                    format!(
                        "metric `{metric}`: `{}` is not an output of {}; its outputs are: {}",
                        o.value,
                        plan.model.value,
                        list(outputs)
                    ),
                )
            })
        };
        for m in &plan.metrics {
            let column = output(&m.output, &m.name.value)?;
            let clearance = match &m.clearance {
                None => None,
                Some(Clearance::Value(c)) => Some(*c),
                Some(Clearance::Bearing(b)) => {
                    Some(bearing_clearance(plan, b, &m.name.value, description)?)
                }
            };
            let window = match m.window {
                Some([t0, t1]) => format!(" over [{t0:?}, {t1:?}] s"),
                None => String::new(),
            };
            let about = match clearance {
                Some(c) => format!("1 - absmax({}) / {c:?}{window}", m.output.value),
                None => format!("{}({}){window}", m.stat.name(), m.output.value),
            };
            metrics.push(Metric {
                name: m.name.value.clone(),
                kind: Kind::Output {
                    output: column,
                    stat: m.stat,
                    window: m.window,
                    clearance,
                },
                about,
            });
        }
        if plan.metrics.is_empty() {
            for (k, o) in outputs.iter().enumerate() {
                metrics.push(Metric {
                    name: format!("{o}.absmax"),
                    kind: Kind::Output {
                        output: k,
                        stat: Stat::Absmax,
                        window: None,
                        clearance: None,
                    },
                    about: format!("absmax({o})"),
                });
            }
        }
        for td in description.map_or(&[][..], |d| &d.touchdowns[..]) {
            for (suffix, what, about) in [
                ("contact", ContactColumn::Any, "1 if in contact, else 0"),
                ("contacts", ContactColumn::Count, "the number of contacts"),
                (
                    "peak_force",
                    ContactColumn::PeakForce,
                    "the peak normal force",
                ),
            ] {
                let name = format!("{}.{suffix}", td.name);
                if let Some(m) = plan.metrics.iter().find(|m| m.name.value == name) {
                    return Err(located_error(
                        &plan.path,
                        m.name.at,
                        format!(
                            "metric `{name}` has the name of the touchdown bearing `{}`'s own \
                             column; rename it",
                            td.name
                        ),
                    ));
                }
                metrics.push(Metric {
                    name,
                    kind: Kind::Contact {
                        bearing: td.name.to_string(),
                        what,
                    },
                    about: format!("{}: {about}", td.name),
                });
            }
        }
        // Default names may meet a param's or a reserved column's.
        let columns: Vec<String> = plan.dimensions.iter().flat_map(|d| d.columns()).collect();
        if let Some(m) = metrics
            .iter()
            .find(|m| RESERVED.contains(&m.name.as_str()) || columns.contains(&m.name))
        {
            return Err(Error::Plan(format!(
                "{}: the metric column `{}` has the name of a param varied or of a column of the \
                 table; add [[metric]] entries with other names",
                plan.path.display(),
                m.name
            )));
        }
        let mut times = crate::simulate::output_times(plan.t_end, Some(plan.dt_out))
            .map_err(|e| Error::Plan(format!("{}: {e}", plan.path.display())))?;
        for m in &metrics {
            if let Kind::Output {
                window: Some([t0, t1]),
                ..
            } = m.kind
            {
                times.extend([t0, t1]);
            }
        }
        times.sort_by(f64::total_cmp);
        times.dedup();
        Ok(Metrics {
            metrics,
            times,
            outputs: outputs.to_vec(),
        })
    }

    /// The columns' names, in order.
    pub fn names(&self) -> Vec<String> {
        self.metrics.iter().map(|m| m.name.clone()).collect()
    }

    /// A fresh accumulator for one run.
    pub fn accumulator(&self) -> Accumulator<'_> {
        Accumulator {
            metrics: self,
            running: vec![Running::default(); self.metrics.len()],
            non_finite: None,
            stop: None,
        }
    }
}

/// A margin's clearance from the bearing `b` of the model's description: a magnetic bearing
/// with a touchdown clearance, or a touchdown bearing.
fn bearing_clearance(
    plan: &Plan,
    b: &Located<String>,
    metric: &str,
    description: Option<&Description>,
) -> Result<f64, Error> {
    let error = |why: String| located_error(&plan.path, b.at, format!("metric `{metric}`: {why}"));
    let Some(d) = description else {
        return Err(error(format!(
            "{} has no description to find bearing `{}` in; give `clearance = <m>`",
            plan.model.value, b.value
        )));
    };
    if let Some(bearing) = d.bearings.iter().find(|x| *x.name == *b.value) {
        return bearing.clearance.ok_or_else(|| {
            error(format!(
                "the bearing `{}` gives no clearance; give `clearance = <m>`",
                b.value
            ))
        });
    }
    if let Some(td) = d.touchdowns.iter().find(|x| *x.name == *b.value) {
        return Ok(td.clearance);
    }
    let names: Vec<String> = d
        .bearings
        .iter()
        .filter(|x| x.clearance.is_some())
        .map(|x| x.name.to_string())
        .chain(d.touchdowns.iter().map(|x| x.name.to_string()))
        .collect();
    Err(error(format!(
        "`{}` is not a bearing of {} with a clearance; those are: {}",
        b.value,
        plan.model.value,
        list(&names)
    )))
}

/// Names joined by commas, or `(none)`.
fn list(names: &[String]) -> String {
    match names.is_empty() {
        true => "(none)".into(),
        false => names.join(", "),
    }
}

/// One metric's running numbers.
#[derive(Clone, Copy, Debug)]
struct Running {
    max: f64,
    min: f64,
    absmax: f64,
    sum: f64,
    squares: f64,
    rows: usize,
}

impl Default for Running {
    fn default() -> Self {
        Running {
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            absmax: 0.0,
            sum: 0.0,
            squares: 0.0,
            rows: 0,
        }
    }
}

/// The sink that computes a run's metrics from its rows.
pub struct Accumulator<'a> {
    metrics: &'a Metrics,
    running: Vec<Running>,
    /// The first output a metric reads that was not finite: its time, column and value.
    non_finite: Option<(f64, usize, f64)>,
    /// Asked before every step: whether to stop the run (Ctrl-C, or the sweep stopping).
    stop: Option<&'a (dyn Fn() -> bool + Sync)>,
}

impl<'a> Accumulator<'a> {
    /// Stops the run when `stop` says so (asked before every step).
    pub fn stopping(mut self, stop: &'a (dyn Fn() -> bool + Sync)) -> Self {
        self.stop = Some(stop);
        self
    }

    /// The metrics' values in order, with the run's `contacts`; or why they are not to be
    /// trusted (an output a metric reads was NaN or infinite).
    pub fn values(&self, contacts: &[Contact]) -> Result<Vec<f64>, String> {
        if let Some((t, k, v)) = self.non_finite {
            let name = self.metrics.outputs.get(k).map_or("?", String::as_str);
            return Err(format!(
                "output `{name}` is {v} at t = {}, so its metrics are not numbers",
                crate::simulate::short(t)
            ));
        }
        let values = self
            .metrics
            .metrics
            .iter()
            .zip(&self.running)
            .map(|(m, r)| match &m.kind {
                Kind::Output {
                    stat, clearance, ..
                } => match stat {
                    Stat::Max => r.max,
                    Stat::Min => r.min,
                    Stat::Absmax => r.absmax,
                    Stat::Rms => (r.squares / r.rows as f64).sqrt(),
                    Stat::Mean => r.sum / r.rows as f64,
                    Stat::Margin => 1.0 - r.absmax / clearance.unwrap_or(f64::NAN),
                },
                Kind::Contact { bearing, what } => {
                    let of = contacts.iter().filter(|c| c.bearing == *bearing);
                    match what {
                        ContactColumn::Any => f64::from(u8::from(of.count() > 0)),
                        ContactColumn::Count => of.count() as f64,
                        ContactColumn::PeakForce => of.map(|c| c.peak_force).fold(0.0, f64::max),
                    }
                }
            });
        Ok(values.collect())
    }
}

impl Sink for Accumulator<'_> {
    fn begin(&mut self, _: Header<'_>) -> std::io::Result<()> {
        Ok(())
    }

    fn row(&mut self, t: f64, _: &[f64], _: &[f64], outputs: &[f64]) -> std::io::Result<()> {
        for (m, r) in self.metrics.metrics.iter().zip(&mut self.running) {
            let Kind::Output { output, window, .. } = m.kind else {
                continue;
            };
            if window.is_some_and(|[t0, t1]| t < t0 || t > t1) {
                continue;
            }
            let Some(&v) = outputs.get(output) else {
                continue;
            };
            if !v.is_finite() && self.non_finite.is_none() {
                self.non_finite = Some((t, output, v));
            }
            r.max = r.max.max(v);
            r.min = r.min.min(v);
            r.absmax = r.absmax.max(v.abs());
            r.sum += v;
            r.squares += v * v;
            r.rows += 1;
        }
        Ok(())
    }

    fn stop_requested(&mut self) -> bool {
        self.stop.is_some_and(|stop| stop())
    }
}
