//! `mbd plot`: reads a CSV of columns (as `mbd simulate` writes them) and draws chosen columns
//! as SVG, over time or against another column (an orbit), on one pair of axes or in stacked
//! panels, the axes labelled with the columns' units when the CSV has a units file beside it
//! ([`units_path`], which `mbd simulate` writes from the model's description).
//! `mbd simulate --plot` uses [`Table::read`] and [`draw`] too.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::error::Error;

/// The options of `mbd plot`.
#[derive(clap::Args)]
pub struct Args {
    /// The CSV file: a header line of column names, then one line of numbers per row (what
    /// `mbd simulate` writes).
    pub file: PathBuf,
    /// The columns to draw on the vertical axis, comma-separated.
    #[arg(
        long,
        value_name = "COL[,COL...]",
        required = true,
        value_delimiter = ','
    )]
    pub y: Vec<String>,
    /// The column on the horizontal axis: `t` for time histories, another column for x–y
    /// orbits (for instance a rotor's displacement in y against that in x).
    #[arg(long, value_name = "COL", default_value = "t")]
    pub x: String,
    /// The SVG file to write.
    #[arg(short, long, value_name = "FILE.svg")]
    pub output: PathBuf,
    /// A title above the plot (default: the CSV file's name).
    #[arg(long)]
    pub title: Option<String>,
    /// One panel per --y column, stacked, each with its own vertical scale (for columns of
    /// different units); without it all columns share one pair of axes.
    #[arg(long)]
    pub panels: bool,
}

/// The `after_help` of `mbd plot`.
pub const EXAMPLES: &str = "\
Examples:
  mbd plot double_pendulum.csv --y tip_x,tip_z -o tip.svg
      time histories of tip_x and tip_z on one pair of axes
  mbd plot sdof_amb.csv --y x,ic,f --panels -o sdof_amb.svg
      one panel per column, each with its own scale
  mbd plot double_pendulum.csv --x tip_x --y tip_z -o orbit.svg
      an x–y orbit: tip_z against tip_x";

/// `mbd plot`.
pub fn run(args: &Args) -> Result<(), Error> {
    let table = Table::read(&args.file)?;
    let title = args.title.clone().unwrap_or_else(|| file_name(&args.file));
    let layout = if args.panels {
        Layout::Panels
    } else {
        Layout::Together
    };
    draw(&table, &args.x, &args.y, layout, &args.output, &title).map_err(Error::Data)?;
    crate::say!(
        "{}: {} against {}, {} rows",
        args.output.display(),
        args.y.join(", "),
        args.x,
        table.rows()
    );
    Ok(())
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// A CSV file read into columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The column names of the header line.
    pub names: Vec<String>,
    /// One vector per column, all of the same length.
    pub columns: Vec<Vec<f64>>,
    /// Each column's unit, empty where unknown.
    pub units: Vec<String>,
}

/// The units file beside a CSV file (`run.csv` → `run.units.csv`): the same header line, then
/// one line of units (`t,front_y,i_front_z` over `s,m,A`), empty where a column's unit is not
/// known, in double quotes where it holds a comma. A CSV reader takes it as a table of one
/// row.
pub fn units_path(csv: &Path) -> PathBuf {
    csv.with_extension("units.csv")
}

/// Writes the units file of the CSV file `csv` ([`units_path`]).
pub fn write_units(csv: &Path, names: &[String], units: &[String]) -> Result<(), Error> {
    let path = units_path(csv);
    let quoted: Vec<String> = units
        .iter()
        .map(|u| match u.contains(',') {
            true => format!("\"{u}\""),
            false => u.clone(),
        })
        .collect();
    let text = format!("{}\n{}\n", names.join(","), quoted.join(","));
    crate::files::write_whole(&path, text.as_bytes()).map_err(|e| Error::write(path, e))
}

impl Table {
    /// Reads a CSV file: a header line of names, then rows of numbers (`NaN` and `inf`
    /// allowed), all with as many fields as the header. Blank lines are skipped. Errors name
    /// the file, and the line of a malformed row. The file must be a regular file of at most
    /// [`crate::files::CSV_LIMIT`] bytes ([`crate::files::read_text`]).
    ///
    /// The units come from the units file beside it ([`units_path`]) when it has one whose
    /// header is the CSV's; otherwise they are empty.
    pub fn read(path: &Path) -> Result<Table, Error> {
        let text = crate::files::read_text(path, crate::files::CSV_LIMIT)
            .map_err(|e| Error::read(path, e))?;
        let mut table = Table::parse(&path.display().to_string(), &text).map_err(Error::Data)?;
        if let Ok(units) = crate::files::read_text(&units_path(path), crate::files::UNITS_LIMIT) {
            let mut lines = units.lines();
            let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
            let row = unit_fields(lines.next().unwrap_or(""));
            if header == table.names && row.len() == header.len() {
                table.units = row;
            }
        }
        Ok(table)
    }

    /// Parses CSV text; `name` is the file name for errors.
    pub fn parse(name: &str, text: &str) -> Result<Table, String> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(format!(
                "{name}: empty file, expected a header line of column names"
            ));
        };
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_owned()).collect();
        if let Some(i) = names.iter().position(|n| n.is_empty()) {
            return Err(format!("{name}:1: column {} has an empty name", i + 1));
        }
        let mut columns = vec![Vec::new(); names.len()];
        for (index, line) in lines {
            let at = index + 1;
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != names.len() {
                return Err(format!(
                    "{name}:{at}: expected {} fields (as in the header), found {}",
                    names.len(),
                    fields.len()
                ));
            }
            for ((field, column), col_name) in fields.iter().zip(&mut columns).zip(&names) {
                let value = field.trim().parse::<f64>().map_err(|_| {
                    format!(
                        "{name}:{at}: `{}` in column `{col_name}` is not a number",
                        field.trim()
                    )
                })?;
                column.push(value);
            }
        }
        let units = vec![String::new(); names.len()];
        Ok(Table {
            names,
            columns,
            units,
        })
    }

    /// The number of data rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// The unit of column `name`, empty if unknown.
    pub fn unit(&self, name: &str) -> &str {
        let i = self.names.iter().position(|n| n == name);
        i.and_then(|i| self.units.get(i)).map_or("", String::as_str)
    }

    /// The column `name`, or an error listing the columns there are.
    pub fn column(&self, name: &str) -> Result<&[f64], String> {
        match self.names.iter().position(|n| n == name) {
            Some(i) => Ok(&self.columns[i]),
            None => Err(format!(
                "no column `{name}`; the columns are: {}",
                self.names.join(", ")
            )),
        }
    }
}

/// The colours of the series in order (matplotlib's "tab10"); more series reuse them.
pub(crate) const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// How [`draw`] arranges the columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// All columns on one pair of axes.
    Together,
    /// One panel per column, stacked, each with its own vertical scale (for columns of
    /// different units, as a model's outputs usually are).
    Panels,
}

/// Draws the columns `ys` of `table` against the column `x` into the SVG file `out`: one line
/// per column with a legend, axis labels from the column names and their units (`front_y, back_y [m]`).
/// Non-finite values break a line.
pub fn draw(
    table: &Table,
    x: &str,
    ys: &[String],
    layout: Layout,
    out: &Path,
    title: &str,
) -> Result<(), String> {
    if ys.is_empty() {
        return Err("nothing to plot: give at least one column to --y".into());
    }
    let xs = table.column(x)?;
    let series: Vec<Series<'_>> = ys
        .iter()
        .enumerate()
        .map(|(i, name)| {
            Ok(Series {
                name,
                unit: table.unit(name),
                values: table.column(name)?,
                colour: COLOURS[i % COLOURS.len()],
            })
        })
        .collect::<Result<_, String>>()?;
    let failed = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", out.display());
    let panels = match layout {
        Layout::Together => 1,
        Layout::Panels => series.len(),
    };
    let height = (640).max(60 + 220 * panels as u32);
    // Drawn in memory and written whole: a failed figure leaves no file behind.
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1024, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| failed(&e))?;
        match layout {
            Layout::Together => draw_axes(&root, (x, xs, table.unit(x)), &series, Some(title))
                .map_err(|e| {
                    e.unwrap_or_else(|| {
                        format!(
                            "nothing to plot: {title} has no row where `{x}` and one of {} are \
                         finite numbers",
                            ys.join(", ")
                        )
                    })
                })?,
            Layout::Panels => {
                let area = root
                    .titled(title, ("sans-serif", 24))
                    .map_err(|e| failed(&e))?;
                let mut drawn = 0;
                for (panel, s) in area.split_evenly((series.len(), 1)).iter().zip(&series) {
                    match draw_axes(panel, (x, xs, table.unit(x)), std::slice::from_ref(s), None) {
                        Ok(()) => drawn += 1,
                        // A column without a finite value leaves its panel empty.
                        Err(None) => {}
                        Err(Some(e)) => return Err(e),
                    }
                }
                if drawn == 0 {
                    return Err(format!(
                        "nothing to plot: {title} has no row where `{x}` and one of {} are finite \
                     numbers",
                        ys.join(", ")
                    ));
                }
            }
        }
        root.present().map_err(|e| failed(&e))?;
    }
    crate::files::write_whole(out, svg.as_bytes()).map_err(|e| failed(&e))
}

/// One column to draw.
struct Series<'a> {
    name: &'a str,
    unit: &'a str,
    values: &'a [f64],
    colour: RGBColor,
}

/// Draws `series` against `x` on one pair of axes in `area`, with a legend. `Err(None)` when
/// no row has finite coordinates (nothing drawn), `Err(Some(message))` when drawing failed.
fn draw_axes(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    (x, xs, x_unit): (&str, &[f64], &str),
    series: &[Series<'_>],
    caption: Option<&str>,
) -> Result<(), Option<String>> {
    let failed = |e: &dyn std::fmt::Display| Some(format!("cannot draw the plot: {e}"));
    let finite_pairs = || {
        series.iter().flat_map(|s| {
            xs.iter()
                .zip(s.values)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
        })
    };
    let (Some(x_range), Some(y_range)) = (
        range(finite_pairs().map(|(a, _)| *a)),
        range(finite_pairs().map(|(_, b)| *b)),
    ) else {
        return Err(None);
    };
    let columns: Vec<(&str, &str)> = series.iter().map(|s| (s.name, s.unit)).collect();
    let (x_data, y_data) = (x_range, y_range);
    // Time histories use the whole time span; orbits and values get a margin.
    let x_range = widen(x_range, if x == "t" { 0.0 } else { 0.05 });
    let y_range = widen(y_range, 0.05);
    // An axis needs a finite span: values near ±f64::MAX would make it infinite.
    for (axis, (lo, hi), ys) in [(x_range, x_data, None), (y_range, y_data, Some(&columns))] {
        if !(axis.1 - axis.0).is_finite() {
            let what = ys.map_or_else(|| x.to_string(), |ys| label(ys));
            return Err(Some(format!(
                "cannot draw {what}: its values span from {lo:e} to {hi:e}, more than an axis \
                 can hold"
            )));
        }
    }

    let mut builder = ChartBuilder::on(area);
    if let Some(caption) = caption {
        builder.caption(caption, ("sans-serif", 24));
    }
    let mut chart = builder
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(|e| failed(&e))?;
    let x_ticks = |v: &f64| tick(*v, x_range);
    let y_ticks = |v: &f64| tick(*v, y_range);
    chart
        .configure_mesh()
        .x_desc(label(&[(x, x_unit)]))
        .y_desc(label(&columns))
        .x_label_formatter(&x_ticks)
        .y_label_formatter(&y_ticks)
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 14))
        .max_light_lines(4)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| failed(&e))?;
    for s in series {
        let style = s.colour.stroke_width(2);
        let mut runs = finite_runs(xs, s.values).into_iter();
        // The first run carries the legend entry (an empty one if the column has no finite
        // value, so that every column asked for is in the legend).
        let first = runs.next().unwrap_or_default();
        chart
            .draw_series(LineSeries::new(first, style))
            .map_err(|e| failed(&e))?
            .label(s.name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        for run in runs {
            chart
                .draw_series(LineSeries::new(run, style))
                .map_err(|e| failed(&e))?;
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
    Ok(())
}

/// The fields of a units file's second line: split at commas outside double quotes (a text of
/// the language holds no quote), each without its quotes.
fn unit_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field).trim().to_string()),
            c => field.push(c),
        }
    }
    fields.push(field.trim().to_string());
    fields
}

/// An axis label for columns and their units: `front_y, back_y [m]` when they share one,
/// `x [m], ic [A]` when not, the bare names where no unit is known.
fn label(columns: &[(&str, &str)]) -> String {
    let first = columns.first().map_or("", |c| c.1);
    let names: Vec<&str> = columns.iter().map(|c| c.0).collect();
    if columns.iter().all(|c| c.1 == first) {
        match first {
            "" => names.join(", "),
            unit => format!("{} [{unit}]", names.join(", ")),
        }
    } else {
        let each = columns.iter().map(|&(name, unit)| match unit {
            "" => name.to_string(),
            unit => format!("{name} [{unit}]"),
        });
        each.collect::<Vec<_>>().join(", ")
    }
}

/// The stretches of consecutive rows where both coordinates are finite.
fn finite_runs(xs: &[f64], ys: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for (&a, &b) in xs.iter().zip(ys) {
        if a.is_finite() && b.is_finite() {
            if let Some(run) = runs.last_mut() {
                run.push((a, b));
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// The smallest and largest of finite values, `None` if there are none.
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// A range widened by `fraction` of its span on each side; a single value gets a span of its
/// own (10 % of its size, or ±1 around zero).
pub(crate) fn widen((lo, hi): (f64, f64), fraction: f64) -> (f64, f64) {
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span <= 1e-12 * scale || span == 0.0 {
        let half = if scale > 0.0 { 0.1 * scale } else { 1.0 };
        return (lo - half, hi + half);
    }
    (lo - fraction * span, hi + fraction * span)
}

/// A tick label for `v` on an axis over `range`: as many digits as the span needs, zeros
/// trimmed, exponent form for very large or small magnitudes, and a tick that differs from
/// zero only by round-off of the tick arithmetic printed as 0.
pub(crate) fn tick(v: f64, (lo, hi): (f64, f64)) -> String {
    let span = (hi - lo).abs();
    if v.abs() <= 1e-9 * span {
        return "0".into();
    }
    let magnitude = lo.abs().max(hi.abs());
    if !(1e-3..1e5).contains(&magnitude) {
        let digits = ((magnitude / span).log10().ceil() + 1.0).clamp(1.0, 6.0) as usize;
        let s = format!("{v:.digits$e}");
        return match s.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
            None => s,
        };
    }
    let decimals = ((-span.log10()).ceil() + 2.0).clamp(0.0, 10.0) as usize;
    trim_zeros(&format!("{v:.decimals$}")).to_owned()
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit with a comma is quoted in the units file and read back whole.
    #[test]
    fn units_with_commas_are_quoted() {
        assert_eq!(unit_fields("s,\"N, m\",A"), ["s", "N, m", "A"]);
        assert_eq!(unit_fields("s,,m"), ["s", "", "m"]);
    }

    /// Axis labels carry the columns' units: once when they share it, each otherwise.
    #[test]
    fn labels_name_the_units() {
        assert_eq!(label(&[("t", "s")]), "t [s]");
        assert_eq!(
            label(&[("front_y", "m"), ("back_y", "m")]),
            "front_y, back_y [m]"
        );
        assert_eq!(label(&[("x", "m"), ("ic", "A")]), "x [m], ic [A]");
        assert_eq!(label(&[("a", ""), ("b", "")]), "a, b");
        assert_eq!(label(&[("a", "m"), ("b", "")]), "a [m], b");
    }

    #[test]
    fn ticks_have_the_digits_the_span_needs() {
        assert_eq!(tick(0.25, (0.0, 1.0)), "0.25");
        assert_eq!(tick(2.0, (0.0, 10.0)), "2");
        assert_eq!(tick(100.002, (100.0, 100.01)), "100.002");
        assert_eq!(tick(1e-17, (-1.0, 1.0)), "0");
        assert_eq!(tick(2.5e-6, (-5e-6, 5e-6)), "2.5e-6");
        assert_eq!(tick(3e6, (0.0, 5e6)), "3e6");
    }

    #[test]
    fn non_finite_values_split_a_line() {
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let ys = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        assert_eq!(
            finite_runs(&xs, &ys),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
    }

    #[test]
    fn a_single_value_gets_a_span() {
        assert_eq!(widen((0.0, 0.0), 0.05), (-1.0, 1.0));
        assert_eq!(widen((2.0, 2.0), 0.05), (1.8, 2.2));
        assert_eq!(widen((0.0, 10.0), 0.05), (-0.5, 10.5));
    }

    #[test]
    fn malformed_rows_are_located() {
        let e = Table::parse("a.csv", "t,x\n0,1\n1,2,3\n").unwrap_err();
        assert_eq!(e, "a.csv:3: expected 2 fields (as in the header), found 3");
        let e = Table::parse("a.csv", "t,x\n0,1\n\n1,oops\n").unwrap_err();
        assert_eq!(e, "a.csv:4: `oops` in column `x` is not a number");
        let table = Table::parse("a.csv", "t, x\n0,1\n1,NaN\n").unwrap();
        assert_eq!(table.names, ["t", "x"]);
        assert_eq!(table.rows(), 2);
        assert!(table.columns[1][1].is_nan());
    }
}
