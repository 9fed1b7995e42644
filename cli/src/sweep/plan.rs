//! A sweep plan: the TOML file `mbd sweep` reads (the model, the run, the params set for every
//! case, the dimensions whose cartesian product gives the cases, the metrics kept of each run
//! and the figures drawn of them), read into typed data ([`Plan::read`]) and checked as far as
//! it can be without the model: every field known (`deny_unknown_fields`), every number in
//! its range, every name once. What needs the model (its params, outputs and bearings) is
//! checked where the cases are expanded ([`super::cases`]) and the metrics resolved
//! ([`super::metrics`]), with the line and column kept here ([`Located`]).
//!
//! Every error names the plan's path, the line and column of the entry at fault (from the
//! toml crate's spans) and why.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::error::Error;
use crate::integration::MethodArg;

/// The most cases a plan may expand to: each gets a record file, and a typo in a grid's `n`
/// should not fill a disk.
pub const MAX_CASES: usize = 1_000_000;

/// Where an entry of the plan file is: line and column, from 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct At {
    /// The line.
    pub line: usize,
    /// The column, in characters.
    pub column: usize,
}

/// A value of the plan with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Located<T> {
    /// The value.
    pub value: T,
    /// Where.
    pub at: At,
}

/// A plan, read and checked ([`Plan::read`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The plan file.
    pub path: PathBuf,
    /// `model`: a compiled model's name or a `.mbd` path, as written.
    pub model: Located<String>,
    /// The model as [`crate::models::Recipe::of`] takes it: a path resolved against the plan's
    /// directory when a file is there (or the text names a `.mbd` file), the name otherwise.
    pub model_source: String,
    /// `t_end`: every case runs from 0 to here, s.
    pub t_end: f64,
    /// `dt_out`: the interval of the rows the metrics are computed on, s (default
    /// `t_end`/1000).
    pub dt_out: f64,
    /// `[run]`: how each case is integrated.
    pub run: Run,
    /// `[base]`: params set for every case, in name order.
    pub base: Vec<(Located<String>, f64)>,
    /// `[[vary]]` entries in order, then `[sample]`: the cases are their cartesian product,
    /// the first dimension the slowest.
    pub dimensions: Vec<Dimension>,
    /// `[[metric]]` entries in order (empty: the absolute maximum of every output).
    pub metrics: Vec<MetricEntry>,
    /// `[[figure]]` entries in order.
    pub figures: Vec<Figure>,
}

/// `[run]`: the integration of every case, as `mbd simulate`'s flags of the same names
/// (`None`: chosen from the model's description, as `mbd simulate` chooses).
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// `rtol` (default 1e-6).
    pub rtol: f64,
    /// `atol` (default 1e-8).
    pub atol: f64,
    /// `rate_atol`.
    pub rate_atol: Option<f64>,
    /// `method`: `"bdf"` or `"radau"`.
    pub method: Option<MethodArg>,
    /// `max_steps`.
    pub max_steps: usize,
}

impl Default for Run {
    fn default() -> Self {
        Run {
            rtol: 1e-6,
            atol: 1e-8,
            rate_atol: None,
            method: None,
            max_steps: mbd_runtime::Options::default().max_steps,
        }
    }
}

/// One dimension of the cases.
#[derive(Clone, Debug, PartialEq)]
pub enum Dimension {
    /// `{ param, values = [..] }` or `{ param, grid = { from, to, n, log } }`: one param's
    /// values, in order.
    Values {
        /// The param.
        param: Located<String>,
        /// Its values.
        values: Vec<f64>,
    },
    /// `{ name, variants = [ { label, set = { .. } }, .. ] }`: named sets of params (a deck
    /// motion, a sea state). `name` is the column of the labels in the tables (default
    /// `variant`).
    Variants {
        /// The dimension's name: its column in `cases.csv` and `results.csv`.
        name: Located<String>,
        /// The variants, in order.
        variants: Vec<Variant>,
    },
    /// `[sample]`: `n` points of a box of params, seeded.
    Sample(Sample),
}

/// A named set of params.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Its label.
    pub label: Located<String>,
    /// The params it sets, in name order.
    pub set: Vec<(Located<String>, f64)>,
}

/// `[sample]`: random points in a box of params.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// `lhs` or `uniform`.
    pub method: SampleMethod,
    /// The number of points.
    pub n: usize,
    /// The generator's seed ([`mbd_runtime::random::SplitMix64`]).
    pub seed: u64,
    /// Each param's range `[lo, hi]`, in name order (the order in which they draw their
    /// numbers).
    pub ranges: Vec<(Located<String>, [f64; 2])>,
}

/// How [`Sample`] draws its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SampleMethod {
    /// A Latin hypercube: each param's range cut into `n` equal strata, one point in each,
    /// the strata of the params paired at random.
    Lhs,
    /// Each coordinate uniform in its range, independently.
    Uniform,
}

/// A statistic of an output over a run (or a window of it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stat {
    /// The largest value.
    Max,
    /// The smallest value.
    Min,
    /// The largest absolute value.
    Absmax,
    /// The root mean square over the rows.
    Rms,
    /// The mean over the rows.
    Mean,
    /// 1 − absmax / clearance: what is left of a bearing's clearance.
    Margin,
}

impl Stat {
    /// The name as a plan writes it.
    pub fn name(self) -> &'static str {
        match self {
            Stat::Max => "max",
            Stat::Min => "min",
            Stat::Absmax => "absmax",
            Stat::Rms => "rms",
            Stat::Mean => "mean",
            Stat::Margin => "margin",
        }
    }
}

/// A `[[metric]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricEntry {
    /// Its column's name.
    pub name: Located<String>,
    /// The output it is computed of.
    pub output: Located<String>,
    /// The statistic.
    pub stat: Stat,
    /// The times it is taken over, `[t0, t1]` (`None`: the whole run).
    pub window: Option<[f64; 2]>,
    /// For `margin`: the clearance.
    pub clearance: Option<Clearance>,
}

/// A margin's clearance.
#[derive(Clone, Debug, PartialEq)]
pub enum Clearance {
    /// `clearance = <number>`, m.
    Value(f64),
    /// `bearing = "NAME"`: a magnetic or touchdown bearing's clearance from the model's
    /// description.
    Bearing(Located<String>),
}

/// A `[[figure]]` entry: what it draws, of which cases, into which file.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// What it draws.
    pub entry: FigureEntry,
    /// `where = { DIMENSION = VALUE, .. }`: only the cases with these values (a param's
    /// number, a variants dimension's label), a slice of the table.
    pub slice: Vec<(Located<String>, SliceValue)>,
    /// `name`: the file's stem, instead of one made of its axes.
    pub name: Option<Located<String>>,
}

/// A value a figure's `where` asks of a dimension.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum SliceValue {
    /// A param's value.
    Number(f64),
    /// A variants dimension's label.
    Label(String),
}

/// What a `[[figure]]` entry draws.
#[derive(Clone, Debug, PartialEq)]
pub enum FigureEntry {
    /// A metric against a param, one series per value of `group`.
    Metric {
        /// The param on the horizontal axis.
        x: Located<String>,
        /// The metric on the vertical axis.
        y: Located<String>,
        /// A param or a variants dimension: one series per value.
        group: Option<Located<String>>,
    },
    /// The empirical probability that a metric exceeds x, against x, one curve per group.
    Exceedance {
        /// The metric.
        metric: Located<String>,
        /// A param or a variants dimension: one curve per value.
        group: Option<Located<String>>,
    },
}

/// The reserved columns of the tables, which no metric or dimension may be named: `case`,
/// `status`, `error`, then the integrator's statistics (in their order in `results.csv`).
pub const RESERVED: [&str; 11] = [
    "case",
    "status",
    "error",
    "steps",
    "rejected_steps",
    "residual_evaluations",
    "jacobian_evaluations",
    "factorizations",
    "events",
    "restarts",
    "t_reached",
];

// The file's shape, as serde reads it.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlan {
    model: Spanned<String>,
    t_end: Spanned<f64>,
    dt_out: Option<Spanned<f64>>,
    run: Option<RawRun>,
    #[serde(default)]
    base: BTreeMap<Spanned<String>, f64>,
    #[serde(default)]
    vary: Vec<Spanned<RawVary>>,
    sample: Option<Spanned<RawSample>>,
    #[serde(default)]
    metric: Vec<Spanned<RawMetric>>,
    #[serde(default)]
    figure: Vec<Spanned<RawFigure>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    rtol: Option<Spanned<f64>>,
    atol: Option<Spanned<f64>>,
    rate_atol: Option<Spanned<f64>>,
    method: Option<Spanned<RawMethod>>,
    max_steps: Option<Spanned<i64>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawMethod {
    Bdf,
    Radau,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVary {
    param: Option<Spanned<String>>,
    values: Option<Spanned<Vec<f64>>>,
    grid: Option<Spanned<RawGrid>>,
    name: Option<Spanned<String>>,
    variants: Option<Spanned<Vec<Spanned<RawVariant>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    from: f64,
    to: f64,
    n: Spanned<i64>,
    #[serde(default)]
    log: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariant {
    label: Spanned<String>,
    set: BTreeMap<Spanned<String>, f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSample {
    method: SampleMethod,
    n: Spanned<i64>,
    seed: Spanned<i64>,
    ranges: Spanned<BTreeMap<Spanned<String>, Spanned<[f64; 2]>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMetric {
    name: Spanned<String>,
    output: Spanned<String>,
    stat: Stat,
    window: Option<Spanned<[f64; 2]>>,
    clearance: Option<Spanned<f64>>,
    bearing: Option<Spanned<String>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum RawFigureKind {
    Metric,
    Exceedance,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFigure {
    kind: RawFigureKind,
    x: Option<Spanned<String>>,
    y: Option<Spanned<String>>,
    metric: Option<Spanned<String>>,
    group: Option<Spanned<String>>,
    #[serde(rename = "where")]
    slice: Option<BTreeMap<Spanned<String>, SliceValue>>,
    name: Option<Spanned<String>>,
}

/// The reader of one plan file: its text, for turning spans into lines and columns.
struct Reader<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Reader<'_> {
    /// The line and column of byte `offset`.
    fn at(&self, offset: usize) -> At {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let start = before.rfind('\n').map_or(0, |i| i + 1);
        At {
            line,
            column: before[start..].chars().count() + 1,
        }
    }

    fn located<T: Clone>(&self, s: &Spanned<T>) -> Located<T> {
        Located {
            value: s.get_ref().clone(),
            at: self.at(s.span().start),
        }
    }

    /// The error `why` at the entry `span` starts.
    fn error(&self, span: std::ops::Range<usize>, why: impl std::fmt::Display) -> Error {
        located_error(self.path, self.at(span.start), why)
    }
}

/// An error of the plan `path` at `at`: `path:line:column: why`.
pub fn located_error(path: &Path, at: At, why: impl std::fmt::Display) -> Error {
    Error::Plan(format!(
        "{}:{}:{}: {why}",
        path.display(),
        at.line,
        at.column
    ))
}

impl Plan {
    /// Reads and checks the plan file `path` (a regular file of at most 1 MiB).
    pub fn read(path: &Path) -> Result<Plan, Error> {
        let text = crate::files::read_text(path, PLAN_LIMIT).map_err(|e| Error::read(path, e))?;
        Plan::parse(path, &text)
    }

    /// Checks the plan text `text` of the file `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Plan, Error> {
        let reader = Reader { path, text };
        let raw: RawPlan = toml::from_str(text).map_err(|e| match e.span() {
            Some(span) => reader.error(span, e.message().trim_end()),
            None => Error::Plan(format!("{}: {}", path.display(), e.message().trim_end())),
        })?;
        reader.plan(raw)
    }
}

/// The largest plan file read: 1 MiB.
const PLAN_LIMIT: u64 = 1 << 20;

/// Whether `x` is a finite number above zero.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

impl Reader<'_> {
    fn plan(&self, raw: RawPlan) -> Result<Plan, Error> {
        let t_end = *raw.t_end.get_ref();
        if !positive(t_end) {
            return Err(self.error(
                raw.t_end.span(),
                format!("t_end must be a positive number of seconds, got {t_end}"),
            ));
        }
        let dt_out = match &raw.dt_out {
            Some(d) => {
                let dt = *d.get_ref();
                if !positive(dt) {
                    return Err(self.error(
                        d.span(),
                        format!("dt_out must be a positive number of seconds, got {dt}"),
                    ));
                }
                crate::simulate::output_times(t_end, Some(dt))
                    .map_err(|e| self.error(d.span(), e.replace("--", "")))?;
                dt
            }
            None => t_end / 1000.0,
        };
        let run = self.run(raw.run)?;
        let model = self.located(&raw.model);
        let model_source = self.model_source(&model.value);
        let base: Vec<(Located<String>, f64)> = self.assignments(&raw.base, "[base]")?;
        let mut dimensions = Vec::new();
        for vary in &raw.vary {
            dimensions.push(self.vary(vary)?);
        }
        if let Some(sample) = &raw.sample {
            dimensions.push(Dimension::Sample(self.sample(sample)?));
        }
        self.check_names(&base, &dimensions)?;
        let count = dimensions
            .iter()
            .try_fold(1usize, |n, d| n.checked_mul(d.len()))
            .filter(|&n| n <= MAX_CASES);
        if count.is_none() {
            let sizes: Vec<String> = dimensions.iter().map(|d| d.len().to_string()).collect();
            return Err(Error::Plan(format!(
                "{}: the dimensions ({} values) give more than {MAX_CASES} cases; split the plan",
                self.path.display(),
                sizes.join(" × ")
            )));
        }
        let metrics = raw
            .metric
            .iter()
            .map(|m| self.metric(m, t_end))
            .collect::<Result<Vec<_>, _>>()?;
        let mut names: Vec<&Located<String>> = Vec::new();
        for m in &metrics {
            if let Some(first) = names.iter().find(|n| n.value == m.name.value) {
                return Err(located_error(
                    self.path,
                    m.name.at,
                    format!(
                        "metric `{}` is defined twice (first at line {})",
                        m.name.value, first.at.line
                    ),
                ));
            }
            let dimension_names = dimensions.iter().flat_map(|d| d.columns());
            if RESERVED.contains(&m.name.value.as_str())
                || dimension_names.into_iter().any(|c| c == m.name.value)
            {
                return Err(located_error(
                    self.path,
                    m.name.at,
                    format!(
                        "metric `{}` has the name of another column of the table (a param \
                         varied, a variants dimension, or one of {}); rename it",
                        m.name.value,
                        RESERVED.join(", ")
                    ),
                ));
            }
            names.push(&m.name);
        }
        let figures = raw
            .figure
            .iter()
            .map(|f| self.figure(f))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Plan {
            path: self.path.to_path_buf(),
            model,
            model_source,
            t_end,
            dt_out,
            run,
            base,
            dimensions,
            metrics,
            figures,
        })
    }

    /// The model as [`crate::models::Recipe::of`] takes it: a path relative to the plan's
    /// directory when a file is there or the text is a path, the name of a compiled model
    /// otherwise.
    fn model_source(&self, model: &str) -> String {
        let dir = self.path.parent().unwrap_or(Path::new(""));
        let path = dir.join(model);
        let is_path = model.ends_with(".mbd") || model.contains(['/', '\\']);
        if path.exists() || is_path {
            path.display().to_string()
        } else {
            model.to_string()
        }
    }

    fn run(&self, raw: Option<RawRun>) -> Result<Run, Error> {
        let mut run = Run::default();
        let Some(raw) = raw else { return Ok(run) };
        if let Some(r) = &raw.rtol {
            run.rtol = *r.get_ref();
            crate::flags::check_rtol(run.rtol)
                .map_err(|e| self.error(r.span(), e.replace("--rtol", "rtol")))?;
        }
        for (name, value) in [("atol", &raw.atol), ("rate_atol", &raw.rate_atol)] {
            if let Some(v) = value
                && !positive(*v.get_ref())
            {
                return Err(self.error(
                    v.span(),
                    format!("{name} must be positive, got {}", v.get_ref()),
                ));
            }
        }
        if let Some(atol) = &raw.atol {
            run.atol = *atol.get_ref();
        }
        run.rate_atol = raw.rate_atol.as_ref().map(|v| *v.get_ref());
        run.method = raw.method.as_ref().map(|m| match m.get_ref() {
            RawMethod::Bdf => MethodArg::Bdf,
            RawMethod::Radau => MethodArg::Radau,
        });
        if let Some(m) = &raw.max_steps {
            run.max_steps = usize::try_from(*m.get_ref())
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| {
                    self.error(
                        m.span(),
                        format!("max_steps must be at least 1, got {}", m.get_ref()),
                    )
                })?;
        }
        Ok(run)
    }

    /// The params of a table (`[base]`, a variant's `set`), each a finite number.
    fn assignments(
        &self,
        table: &BTreeMap<Spanned<String>, f64>,
        what: &str,
    ) -> Result<Vec<(Located<String>, f64)>, Error> {
        table
            .iter()
            .map(|(name, &value)| {
                if !value.is_finite() {
                    return Err(self.error(
                        name.span(),
                        format!(
                            "{what}: `{}` must be a finite number, got {value}",
                            name.get_ref()
                        ),
                    ));
                }
                Ok((self.located(name), value))
            })
            .collect()
    }

    fn vary(&self, entry: &Spanned<RawVary>) -> Result<Dimension, Error> {
        let v = entry.get_ref();
        let error = |why: &str| self.error(entry.span(), format!("[[vary]]: {why}"));
        let kinds = [v.values.is_some(), v.grid.is_some(), v.variants.is_some()];
        if kinds.iter().filter(|k| **k).count() != 1 {
            return Err(error(
                "give exactly one of `values = [..]`, `grid = { from, to, n }` (with `param`) or \
                 `variants = [ { label, set = { .. } }, .. ]`",
            ));
        }
        if let Some(variants) = &v.variants {
            if let Some(p) = &v.param {
                return Err(self.error(
                    p.span(),
                    "[[vary]]: `param` does not go with `variants` (each variant's `set` names \
                     its params); name the dimension with `name = \"..\"`",
                ));
            }
            let name = match &v.name {
                Some(n) => {
                    if n.get_ref().is_empty() || n.get_ref().contains([',', '"', '\n']) {
                        return Err(self.error(
                            n.span(),
                            "[[vary]]: a variants dimension's `name` must be non-empty, without \
                             commas or quotes (it is a column of the tables)",
                        ));
                    }
                    self.located(n)
                }
                None => Located {
                    value: "variant".to_string(),
                    at: self.at(entry.span().start),
                },
            };
            if variants.get_ref().is_empty() {
                return Err(self.error(variants.span(), "[[vary]]: `variants` is empty"));
            }
            let mut out: Vec<Variant> = Vec::new();
            for variant in variants.get_ref() {
                let raw = variant.get_ref();
                let label = self.located(&raw.label);
                if label.value.is_empty() || label.value.contains(['\n', '\r']) {
                    return Err(self.error(
                        raw.label.span(),
                        "[[vary]]: a variant's label must be a non-empty line of text",
                    ));
                }
                if out.iter().any(|o| o.label.value == label.value) {
                    return Err(self.error(
                        raw.label.span(),
                        format!("[[vary]]: two variants are labelled `{}`", label.value),
                    ));
                }
                let set = self.assignments(&raw.set, "a variant's `set`")?;
                out.push(Variant { label, set });
            }
            return Ok(Dimension::Variants {
                name,
                variants: out,
            });
        }
        if let Some(n) = &v.name {
            return Err(self.error(
                n.span(),
                "[[vary]]: `name` names a variants dimension; a param's dimension is named by \
                 its `param`",
            ));
        }
        let Some(param) = &v.param else {
            return Err(error("`values` and `grid` need `param = \"NAME\"`"));
        };
        let values = match (&v.values, &v.grid) {
            (Some(values), _) => {
                let list = values.get_ref().clone();
                if list.is_empty() {
                    return Err(self.error(values.span(), "[[vary]]: `values` is empty"));
                }
                if let Some(x) = list.iter().find(|x| !x.is_finite()) {
                    return Err(self.error(
                        values.span(),
                        format!("[[vary]]: `values` must be finite numbers, got {x}"),
                    ));
                }
                list
            }
            (None, Some(grid)) => self.grid(grid)?,
            (None, None) => return Err(error("`param` needs `values = [..]` or `grid = { .. }`")),
        };
        Ok(Dimension::Values {
            param: self.located(param),
            values,
        })
    }

    /// A grid's values: `n` from `from` to `to`, evenly (or, with `log`, geometrically)
    /// spaced, the ends exact.
    fn grid(&self, grid: &Spanned<RawGrid>) -> Result<Vec<f64>, Error> {
        let g = grid.get_ref();
        let n = *g.n.get_ref();
        if n < 1 {
            return Err(self.error(
                g.n.span(),
                format!("[[vary]]: a grid's `n` must be at least 1, got {n}"),
            ));
        }
        if n as usize > MAX_CASES {
            return Err(self.error(
                g.n.span(),
                format!("[[vary]]: a grid's `n` is at most {MAX_CASES}, got {n}"),
            ));
        }
        if !(g.from.is_finite() && g.to.is_finite()) {
            return Err(self.error(
                grid.span(),
                "[[vary]]: a grid's `from` and `to` must be finite numbers",
            ));
        }
        if g.log && !(g.from > 0.0 && g.to > 0.0) {
            return Err(self.error(
                grid.span(),
                format!(
                    "[[vary]]: a grid with `log = true` needs `from` and `to` above zero, got {} \
                     and {}",
                    g.from, g.to
                ),
            ));
        }
        Ok(grid_values(g.from, g.to, n as usize, g.log))
    }

    fn sample(&self, sample: &Spanned<RawSample>) -> Result<Sample, Error> {
        let s = sample.get_ref();
        let n = *s.n.get_ref();
        if n < 1 || n as usize > MAX_CASES {
            return Err(self.error(
                s.n.span(),
                format!("[sample]: `n` must be in 1..={MAX_CASES}, got {n}"),
            ));
        }
        let seed = u64::try_from(*s.seed.get_ref()).map_err(|_| {
            self.error(
                s.seed.span(),
                format!(
                    "[sample]: `seed` must be zero or positive, got {}",
                    s.seed.get_ref()
                ),
            )
        })?;
        if s.ranges.get_ref().is_empty() {
            return Err(self.error(
                s.ranges.span(),
                "[sample]: `ranges` is empty; give `ranges = { PARAM = [lo, hi], .. }`",
            ));
        }
        let mut ranges = Vec::new();
        for (name, range) in s.ranges.get_ref() {
            let [lo, hi] = *range.get_ref();
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(self.error(
                    range.span(),
                    format!(
                        "[sample]: the range of `{}` must be [lo, hi] with lo < hi (finite), got \
                         [{lo}, {hi}]",
                        name.get_ref()
                    ),
                ));
            }
            ranges.push((self.located(name), [lo, hi]));
        }
        Ok(Sample {
            method: s.method,
            n: n as usize,
            seed,
            ranges,
        })
    }

    /// Every param is set by one place only: `[base]` or one dimension (a variants dimension
    /// may set a param in several of its variants), and no param or dimension has a reserved
    /// name.
    fn check_names(
        &self,
        base: &[(Located<String>, f64)],
        dimensions: &[Dimension],
    ) -> Result<(), Error> {
        let mut owners: Vec<(&Located<String>, usize)> = Vec::new();
        let sets = base.iter().map(|(p, _)| (p, usize::MAX)).chain(
            dimensions
                .iter()
                .enumerate()
                .flat_map(|(k, d)| d.params().into_iter().map(move |p| (p, k))),
        );
        for (param, owner) in sets {
            if let Some((first, k)) = owners.iter().find(|(p, _)| p.value == param.value) {
                if *k == owner {
                    continue;
                }
                return Err(located_error(
                    self.path,
                    param.at,
                    format!(
                        "param `{}` is set twice: here and at line {} ({}); a param is set by \
                         [base] or by one dimension",
                        param.value,
                        first.at.line,
                        if *k == usize::MAX {
                            "[base]"
                        } else {
                            "another dimension"
                        }
                    ),
                ));
            }
            owners.push((param, owner));
        }
        let mut dimension_names: Vec<&Located<String>> = Vec::new();
        for d in dimensions {
            if let Dimension::Variants { name, .. } = d {
                if let Some(first) = dimension_names.iter().find(|n| n.value == name.value) {
                    return Err(located_error(
                        self.path,
                        name.at,
                        format!(
                            "two variants dimensions are named `{}` (the other at line {}); give \
                             each its own `name = \"..\"`",
                            name.value, first.at.line
                        ),
                    ));
                }
                if owners.iter().any(|(p, _)| p.value == name.value)
                    || RESERVED.contains(&name.value.as_str())
                {
                    return Err(located_error(
                        self.path,
                        name.at,
                        format!(
                            "a variants dimension is named `{}`, which is a param or a column of \
                             the table; give it another `name`",
                            name.value
                        ),
                    ));
                }
                dimension_names.push(name);
            }
        }
        Ok(())
    }

    fn metric(&self, entry: &Spanned<RawMetric>, t_end: f64) -> Result<MetricEntry, Error> {
        let m = entry.get_ref();
        let name = self.located(&m.name);
        let error = |span: std::ops::Range<usize>, why: String| {
            self.error(span, format!("metric `{}`: {why}", name.value))
        };
        if name.value.is_empty() || name.value.contains([',', '"', '\n', '\r']) {
            return Err(error(
                m.name.span(),
                "a metric's name must be non-empty, without commas or quotes (it is a column of \
                 the table)"
                    .into(),
            ));
        }
        let window = match &m.window {
            Some(w) => {
                let [t0, t1] = *w.get_ref();
                if !(t0.is_finite() && t1.is_finite() && 0.0 <= t0 && t0 < t1 && t1 <= t_end) {
                    return Err(error(
                        w.span(),
                        format!(
                            "the window must be [t0, t1] with 0 <= t0 < t1 <= t_end ({t_end}), got \
                             [{t0}, {t1}]"
                        ),
                    ));
                }
                Some([t0, t1])
            }
            None => None,
        };
        let clearance = match (m.stat, &m.clearance, &m.bearing) {
            (Stat::Margin, Some(c), None) => {
                if !positive(*c.get_ref()) {
                    return Err(error(
                        c.span(),
                        format!("the clearance must be positive, got {}", c.get_ref()),
                    ));
                }
                Some(Clearance::Value(*c.get_ref()))
            }
            (Stat::Margin, None, Some(b)) => Some(Clearance::Bearing(self.located(b))),
            (Stat::Margin, _, _) => {
                return Err(error(
                    entry.span(),
                    "a margin needs exactly one of `clearance = <m>` or `bearing = \"NAME\"`"
                        .into(),
                ));
            }
            (stat, Some(_), _) | (stat, _, Some(_)) => {
                return Err(error(
                    entry.span(),
                    format!(
                        "`clearance` and `bearing` go with stat = \"margin\", not \"{}\"",
                        stat.name()
                    ),
                ));
            }
            (_, None, None) => None,
        };
        Ok(MetricEntry {
            name,
            output: self.located(&m.output),
            stat: m.stat,
            window,
            clearance,
        })
    }

    fn figure(&self, entry: &Spanned<RawFigure>) -> Result<Figure, Error> {
        let f = entry.get_ref();
        let error = |why: &str| self.error(entry.span(), format!("[[figure]]: {why}"));
        let group = f.group.as_ref().map(|g| self.located(g));
        let slice = f
            .slice
            .iter()
            .flatten()
            .map(|(k, v)| (self.located(k), v.clone()))
            .collect();
        let name = match &f.name {
            Some(n) if n.get_ref().is_empty() => {
                return Err(self.error(n.span(), "[[figure]]: `name` is empty"));
            }
            n => n.as_ref().map(|n| self.located(n)),
        };
        let entry = match f.kind {
            RawFigureKind::Metric => match (&f.x, &f.y, &f.metric) {
                (Some(x), Some(y), None) => Ok(FigureEntry::Metric {
                    x: self.located(x),
                    y: self.located(y),
                    group,
                }),
                _ => Err(error(
                    "kind = \"metric\" takes `x = PARAM`, `y = METRIC` and optionally `group`",
                )),
            },
            RawFigureKind::Exceedance => match (&f.x, &f.y, &f.metric) {
                (None, None, Some(metric)) => Ok(FigureEntry::Exceedance {
                    metric: self.located(metric),
                    group,
                }),
                _ => Err(error(
                    "kind = \"exceedance\" takes `metric = METRIC` and optionally `group`",
                )),
            },
        }?;
        Ok(Figure { entry, slice, name })
    }
}

/// `n` values from `from` to `to`, evenly spaced (or geometrically, with `log`), the ends
/// exact; one value is `from`.
pub fn grid_values(from: f64, to: f64, n: usize, log: bool) -> Vec<f64> {
    if n == 1 {
        return vec![from];
    }
    (0..n)
        .map(|k| {
            let s = k as f64 / (n - 1) as f64;
            match (k, log) {
                (0, _) => from,
                (k, _) if k == n - 1 => to,
                (_, false) => from + s * (to - from),
                (_, true) => from * (to / from).powf(s),
            }
        })
        .collect()
}

impl Dimension {
    /// The number of values along it.
    pub fn len(&self) -> usize {
        match self {
            Dimension::Values { values, .. } => values.len(),
            Dimension::Variants { variants, .. } => variants.len(),
            Dimension::Sample(s) => s.n,
        }
    }

    /// Whether it has no values (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The params it sets, each once, in order.
    pub fn params(&self) -> Vec<&Located<String>> {
        let mut params: Vec<&Located<String>> = Vec::new();
        let all: Vec<&Located<String>> = match self {
            Dimension::Values { param, .. } => vec![param],
            Dimension::Variants { variants, .. } => variants
                .iter()
                .flat_map(|v| v.set.iter().map(|(p, _)| p))
                .collect(),
            Dimension::Sample(s) => s.ranges.iter().map(|(p, _)| p).collect(),
        };
        for p in all {
            if !params.iter().any(|q| q.value == p.value) {
                params.push(p);
            }
        }
        params
    }

    /// The columns it gives the tables: its params, and a variants dimension's name.
    pub fn columns(&self) -> Vec<String> {
        let mut columns: Vec<String> = Vec::new();
        if let Dimension::Variants { name, .. } = self {
            columns.push(name.value.clone());
        }
        columns.extend(self.params().into_iter().map(|p| p.value.clone()));
        columns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_keep_their_ends() {
        assert_eq!(grid_values(1.0, 2.0, 3, false), [1.0, 1.5, 2.0]);
        assert_eq!(grid_values(0.1, 0.7, 7, false)[6], 0.7);
        let log = grid_values(1.0, 100.0, 3, true);
        assert_eq!(log[0], 1.0);
        assert!((log[1] - 10.0).abs() < 1e-12);
        assert_eq!(log[2], 100.0);
        assert_eq!(grid_values(5.0, 9.0, 1, false), [5.0]);
    }

    #[test]
    fn lines_and_columns_count_from_one() {
        let r = Reader {
            path: Path::new("p.toml"),
            text: "a = 1\nbé = 2\n",
        };
        assert_eq!(r.at(0), At { line: 1, column: 1 });
        assert_eq!(r.at(6), At { line: 2, column: 1 });
        assert_eq!(r.at(10), At { line: 2, column: 4 });
    }
}
