//! A sweep's summary figures (SVG), drawn by `collect` from the cases that ended ok, into
//! `DIR/figures/`:
//!
//! - `kind = "metric"`: a metric against a param varied, one series of markers per value of
//!   `group` (a param or a variants dimension), joined by a line where each x occurs once in
//!   the series (`<y>_vs_<x>[_by_<group>].svg`);
//! - `kind = "exceedance"`: the empirical probability that a metric exceeds x, against x,
//!   one step curve per group (`exceedance_<metric>[_by_<group>].svg`): with the values
//!   sorted, v₁ ≤ … ≤ vₙ, P(M > x) = (n − i)/n for vᵢ ≤ x < vᵢ₊₁.
//!
//! A figure's `where = { DIMENSION = VALUE, .. }` draws a slice of the table (the cases with
//! those params' values and variants' labels, named in its title), and its `name` the file's
//! stem ([`file_of`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::error::Error;
use crate::plot::{COLOURS, tick, widen};

use super::Loaded;
use super::cases::{Case, Cases};
use super::plan::{Figure, FigureEntry, SliceValue};
use super::table::{Layout, Record, Status};

/// One series: its legend and points.
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
}

/// Draws the plan's figures from `records`; the paths written.
pub fn draw(
    loaded: &Loaded,
    layout: &Layout,
    records: &BTreeMap<usize, Record>,
) -> Result<Vec<PathBuf>, Error> {
    if loaded.plan.figures.is_empty() {
        return Ok(Vec::new());
    }
    let dir = layout.figures();
    std::fs::create_dir_all(&dir).map_err(|e| Error::write(&dir, e))?;
    let ok: Vec<(&Case, &Record)> = loaded
        .cases
        .cases
        .iter()
        .filter_map(|c| records.get(&c.id).map(|r| (c, r)))
        .filter(|(_, r)| r.status == Status::Ok)
        .collect();
    let mut written = Vec::new();
    for figure in &loaded.plan.figures {
        let ok: Vec<(&Case, &Record)> = ok
            .iter()
            .copied()
            .filter(|(c, _)| in_slice(&loaded.cases, c, figure))
            .collect();
        let (title, x_label, y_label, series, steps) = match &figure.entry {
            FigureEntry::Metric { x, y, group } => {
                let groups = grouped(&loaded.cases, &ok, group.as_ref().map(|g| &g.value));
                let series: Vec<Series> = groups
                    .into_iter()
                    .map(|(name, members)| Series {
                        name,
                        points: members
                            .iter()
                            .filter_map(|(c, r)| {
                                Some((Cases::value(c, &x.value)?, *r.metrics.get(&y.value)?))
                            })
                            .collect(),
                    })
                    .collect();
                (
                    format!("{} against {}{}", y.value, x.value, slice_text(figure)),
                    x.value.clone(),
                    y.value.clone(),
                    series,
                    false,
                )
            }
            FigureEntry::Exceedance { metric, group } => {
                let groups = grouped(&loaded.cases, &ok, group.as_ref().map(|g| &g.value));
                let series: Vec<Series> = groups
                    .into_iter()
                    .map(|(name, members)| {
                        let values: Vec<f64> = members
                            .iter()
                            .filter_map(|(_, r)| r.metrics.get(&metric.value).copied())
                            .collect();
                        Series {
                            name,
                            points: exceedance(&values),
                        }
                    })
                    .collect();
                (
                    format!(
                        "P({} > x) over {} cases{}",
                        metric.value,
                        ok.len(),
                        slice_text(figure)
                    ),
                    metric.value.clone(),
                    "probability of exceeding".to_string(),
                    series,
                    true,
                )
            }
        };
        let path = dir.join(file_of(figure));
        chart(&path, &title, &x_label, &y_label, &series, steps).map_err(Error::Data)?;
        written.push(path);
    }
    Ok(written)
}

/// The file a figure is drawn into: its `name`, or `<y>_vs_<x>[_by_<group>]` and
/// `exceedance_<metric>[_by_<group>]`, with `.svg`.
pub fn file_of(figure: &Figure) -> String {
    let by = |group: &Option<super::plan::Located<String>>| {
        group
            .as_ref()
            .map_or(String::new(), |g| format!("_by_{}", g.value))
    };
    let stem = match (&figure.name, &figure.entry) {
        (Some(name), _) => name.value.clone(),
        (None, FigureEntry::Metric { x, y, group }) => {
            format!("{}_vs_{}{}", y.value, x.value, by(group))
        }
        (None, FigureEntry::Exceedance { metric, group }) => {
            format!("exceedance_{}{}", metric.value, by(group))
        }
    };
    file_name(&format!("{stem}.svg"))
}

/// Whether `case` is in the figure's slice (its `where`).
fn in_slice(cases: &Cases, case: &Case, figure: &Figure) -> bool {
    figure.slice.iter().all(|(key, value)| match value {
        SliceValue::Number(v) => Cases::value(case, &key.value).is_some_and(|x| super::same(x, *v)),
        SliceValue::Label(l) => cases.label(case, &key.value) == Some(l.as_str()),
    })
}

/// The slice in a figure's title: ` (mounting = along, speed_rpm = 3000)`.
fn slice_text(figure: &Figure) -> String {
    if figure.slice.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = figure
        .slice
        .iter()
        .map(|(k, v)| match v {
            SliceValue::Number(x) => format!("{} = {}", k.value, crate::simulate::short(*x)),
            SliceValue::Label(l) => format!("{} = {l}", k.value),
        })
        .collect();
    format!(" ({})", parts.join(", "))
}

/// The cases grouped by the value of `group` (a param, in increasing order, or a variants
/// dimension, in the order of its variants); all in one group named `all` without one.
fn grouped<'a>(
    cases: &Cases,
    ok: &[(&'a Case, &'a Record)],
    group: Option<&String>,
) -> Vec<(String, Vec<(&'a Case, &'a Record)>)> {
    let Some(group) = group else {
        return vec![("all".into(), ok.to_vec())];
    };
    // Each group's key (a label, or a param's value to the bit), its order and its cases.
    type Group<'a> = (Result<String, u64>, f64, Vec<(&'a Case, &'a Record)>);
    let mut groups: Vec<Group<'a>> = Vec::new();
    for &(case, record) in ok {
        let (key, order) = match cases.label(case, group) {
            Some(label) => (Ok(label.to_string()), case.id as f64),
            None => {
                let v = Cases::value(case, group).unwrap_or(f64::NAN);
                (Err(v.to_bits()), v)
            }
        };
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.2.push((case, record)),
            None => groups.push((key, order, vec![(case, record)])),
        }
    }
    groups.sort_by(|a, b| a.1.total_cmp(&b.1));
    // A param's values as the tables show them, in full where two would read the same.
    let short: Vec<String> = groups.iter().map(|g| crate::simulate::short(g.1)).collect();
    let distinct = short
        .iter()
        .collect::<std::collections::BTreeSet<_>>()
        .len()
        == short.len();
    groups
        .into_iter()
        .zip(short)
        .map(|((key, order, members), short)| {
            let name = match key {
                Ok(label) => format!("{group} = {label}"),
                Err(_) if distinct => format!("{group} = {short}"),
                Err(_) => format!("{group} = {order:?}"),
            };
            (name, members)
        })
        .collect()
}

/// The empirical exceedance curve of `values` as a step line: from (v₁, 1) down by 1/n at
/// each sorted value to (vₙ, 0). Non-finite values are left out.
pub fn exceedance(values: &[f64]) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let mut points = Vec::with_capacity(2 * v.len());
    for (i, &x) in v.iter().enumerate() {
        points.push((x, (v.len() - i) as f64 / n));
        points.push((x, (v.len() - i - 1) as f64 / n));
    }
    points
}

/// A file name made of letters, digits, `.`, `-` and `_` (others become `_`).
fn file_name(name: &str) -> String {
    name.chars()
        .map(
            |c| match c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                true => c,
                false => '_',
            },
        )
        .collect()
}

/// Draws `series` on one pair of axes into `path` (markers, and lines where a series has one
/// point per x; step curves for an exceedance figure).
fn chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    steps: bool,
) -> Result<(), String> {
    let failed = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let all = || series.iter().flat_map(|s| s.points.iter());
    let range = |values: &mut dyn Iterator<Item = f64>| {
        values.fold(None, |r: Option<(f64, f64)>, v| match r {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
    };
    let (Some(xr), Some(yr)) = (
        range(&mut all().map(|p| p.0).filter(|v| v.is_finite())),
        range(&mut all().map(|p| p.1).filter(|v| v.is_finite())),
    ) else {
        return Err(format!(
            "cannot draw {}: no case that ended ok has a value to plot",
            path.display()
        ));
    };
    let (x_data, y_data) = (xr, yr);
    let xr = widen(xr, 0.05);
    let yr = if steps { (0.0, 1.02) } else { widen(yr, 0.05) };
    // As `mbd plot` refuses them: values near ±f64::MAX (a case that diverged) would make an
    // axis's span infinite.
    for ((lo, hi), (data_lo, data_hi), what) in [(xr, x_data, x_label), (yr, y_data, y_label)] {
        if !(hi - lo).is_finite() {
            return Err(format!(
                "cannot draw {}: {what}'s values span from {data_lo:e} to {data_hi:e}, more \
                 than an axis can hold",
                path.display()
            ));
        }
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1024, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| failed(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| failed(&e))?;
        let x_ticks = |v: &f64| tick(*v, xr);
        let y_ticks = |v: &f64| tick(*v, yr);
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&x_ticks)
            .y_label_formatter(&y_ticks)
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| failed(&e))?;
        for (k, s) in series.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let style = colour.stroke_width(2);
            let mut points: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            if !steps {
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            let distinct_x = points.windows(2).all(|w| w[0].0 != w[1].0);
            let legend =
                move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 24, y)], style);
            if steps || distinct_x {
                chart
                    .draw_series(LineSeries::new(points.clone(), style))
                    .map_err(|e| failed(&e))?
                    .label(&s.name)
                    .legend(legend);
            }
            if !steps {
                let markers = chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                    .map_err(|e| failed(&e))?;
                if !distinct_x {
                    markers.label(&s.name).legend(legend);
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| failed(&e))?;
        root.present().map_err(|e| failed(&e))?;
    }
    crate::files::write_whole(path, svg.as_bytes()).map_err(|e| failed(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_no_axis_can_hold_are_refused_not_drawn() {
        let series = [Series {
            name: "all".into(),
            points: vec![(0.0, -1.7e308), (1.0, 1.7e308)],
        }];
        let path = std::env::temp_dir().join(format!("mbd-huge-{}.svg", std::process::id()));
        let error = chart(&path, "t", "x", "y", &series, false).unwrap_err();
        assert!(error.contains("more than an axis can hold"), "{error}");
        assert!(!path.exists());
    }

    #[test]
    fn the_exceedance_curve_steps_down_by_one_over_n() {
        assert_eq!(
            exceedance(&[3.0, 1.0, f64::NAN, 2.0]),
            [
                (1.0, 1.0),
                (1.0, 2.0 / 3.0),
                (2.0, 2.0 / 3.0),
                (2.0, 1.0 / 3.0),
                (3.0, 1.0 / 3.0),
                (3.0, 0.0)
            ]
        );
        assert!(exceedance(&[]).is_empty());
        assert_eq!(file_name("x.absmax_vs_m/by k"), "x.absmax_vs_m_by_k");
    }
}
