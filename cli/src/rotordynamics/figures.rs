//! The linear analyses' figures, drawn in memory as SVG.

use mbd_analysis::campbell::Campbell;
use mbd_analysis::{Complex, Mode, Whirl, modes::across};
use mbd_runtime::Description;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The colours of the lines, as `mbd plot`'s.
use crate::plot::COLOURS;

/// The rotor's deflected shape in up to `count` of its lowest modes that move a shaft across
/// its axis: per mode a panel of each shaft's nodes' displacement in the two planes (e₁, e₂
/// across the axis: y and z for a shaft along x) over the nodes' axial positions, at the phase
/// where the largest displacement is real, scaled to 1. `None` for a model without shafts or
/// without such a mode.
pub fn mode_shapes(d: &Description, modes: &[Mode], count: usize, title: &str) -> Option<String> {
    if d.shafts.is_empty() || count == 0 {
        return None;
    }
    // Per mode and shaft: (x, u₁, u₂) per node.
    type Curve = Vec<(f64, Complex, Complex)>;
    let shapes = |m: &Mode| -> Vec<Curve> {
        d.shafts
            .iter()
            .map(|shaft| {
                let (e1, e2) = across(shaft.axis);
                shaft
                    .nodes
                    .iter()
                    .map(|node| {
                        let r = d.bodies[node.body.index()].unknowns.position();
                        let u: Vec<Complex> = r.map(|i| m.shape[i]).collect();
                        let dot = |e: [f64; 3]| u[0] * e[0] + u[1] * e[1] + u[2] * e[2];
                        (node.x, dot(e1), dot(e2))
                    })
                    .collect()
            })
            .collect()
    };
    let chosen: Vec<(&Mode, Vec<Curve>)> = modes
        .iter()
        .filter(|m| !m.free && m.frequency > 0.0)
        .map(|m| (m, shapes(m)))
        .filter(|(_, curves)| {
            let lateral = curves
                .iter()
                .flatten()
                .map(|(_, a, b)| a.norm().max(b.norm()))
                .fold(0.0, f64::max);
            lateral > 1e-3
        })
        .take(count)
        .collect();
    if chosen.is_empty() {
        return None;
    }
    let columns = 2usize.min(chosen.len());
    let rows = chosen.len().div_ceil(columns);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (1100, 60 + 300 * rows as u32)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let area = root.titled(title, ("sans-serif", 22)).ok()?;
        for (panel, (mode, curves)) in area.split_evenly((rows, columns)).iter().zip(&chosen) {
            // The phase at which the largest displacement is real, and its size.
            let largest = curves
                .iter()
                .flatten()
                .flat_map(|(_, a, b)| [*a, *b])
                .max_by(|a, b| a.norm().total_cmp(&b.norm()))
                .unwrap_or(Complex::new(1.0, 0.0));
            let turn = largest.conj() * (1.0 / largest.norm_sqr());
            let xs: Vec<f64> = curves.iter().flatten().map(|p| p.0).collect();
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                });
            let caption = format!(
                "{:.2} Hz, {}, ζ = {:.4}",
                mode.hz(),
                mode.whirl.name(),
                mode.damping_ratio
            );
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(50)
                .build_cartesian_2d(lo..hi.max(lo + 1e-9), -1.1f64..1.1f64)
                .ok()?;
            chart
                .configure_mesh()
                .x_desc("axial position [m]")
                .y_desc("deflection")
                .label_style(("sans-serif", 12))
                .max_light_lines(2)
                .draw()
                .ok()?;
            for (s, curve) in curves.iter().enumerate() {
                let (e1, e2) = across(d.shafts[s].axis);
                for (plane, e) in [(0, e1), (1, e2)] {
                    let points: Vec<(f64, f64)> = curve
                        .iter()
                        .map(|(x, a, b)| (*x, ([*a, *b][plane] * turn).re))
                        .collect();
                    let colour = COLOURS[(2 * s + plane) % COLOURS.len()];
                    let name = format!("{} {}", d.shafts[s].name, axis_name(e));
                    chart
                        .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                        .ok()?
                        .label(name)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                        });
                    chart
                        .draw_series(points.iter().map(|p| Circle::new(*p, 3, colour.filled())))
                        .ok()?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .ok()?;
        }
        root.present().ok()?;
    }
    Some(svg)
}

/// A direction's name: `y` for a global axis, its components otherwise.
fn axis_name(e: [f64; 3]) -> String {
    for (i, name) in ["x", "y", "z"].iter().enumerate() {
        if (e[i].abs() - 1.0).abs() < 1e-12 {
            return if e[i] > 0.0 {
                name.to_string()
            } else {
                format!("-{name}")
            };
        }
    }
    format!("[{:.3}, {:.3}, {:.3}]", e[0], e[1], e[2])
}

/// A Bode plot over speed: each curve's amplitude (log scale) and phase (degrees) against the
/// speeds (rpm), in two stacked panels. `None` when no curve has a positive amplitude.
pub fn bode(rpm: &[f64], curves: &[(String, Vec<Complex>)], title: &str) -> Option<String> {
    let amplitudes: Vec<f64> = curves
        .iter()
        .flat_map(|(_, v)| v.iter().map(|z| z.norm()))
        .filter(|a| *a > 0.0 && a.is_finite())
        .collect();
    let top = amplitudes.iter().copied().fold(0.0, f64::max);
    if top <= 0.0 || rpm.len() < 2 {
        return None;
    }
    // Six decades under the largest amplitude at most, so that a curve near zero does not
    // squash the others.
    let bottom = amplitudes
        .iter()
        .copied()
        .fold(top, f64::min)
        .max(top * 1e-6);
    let (x0, x1) = (rpm[0], rpm[rpm.len() - 1]);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 800)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let area = root.titled(title, ("sans-serif", 22)).ok()?;
        let panels = area.split_evenly((2, 1));
        let mut amplitude = ChartBuilder::on(&panels[0])
            .margin(14)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (bottom * 0.8..top * 1.25).log_scale())
            .ok()?;
        amplitude
            .configure_mesh()
            .x_desc("speed [rpm]")
            .y_desc("amplitude")
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .label_style(("sans-serif", 12))
            .draw()
            .ok()?;
        for (i, (name, values)) in curves.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let points = rpm
                .iter()
                .zip(values)
                .map(|(x, z)| (*x, z.norm().max(bottom * 0.8)));
            amplitude
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .ok()?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        amplitude
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .ok()?;
        let mut phase = ChartBuilder::on(&panels[1])
            .margin(14)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, -180.0f64..180.0f64)
            .ok()?;
        phase
            .configure_mesh()
            .x_desc("speed [rpm]")
            .y_desc("phase [deg]")
            .label_style(("sans-serif", 12))
            .draw()
            .ok()?;
        for (i, (_, values)) in curves.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            // Broken where the phase wraps, so that no line crosses the panel.
            let mut run: Vec<(f64, f64)> = Vec::new();
            for (x, z) in rpm.iter().zip(values) {
                let p = z.arg().to_degrees();
                if let Some(&(_, last)) = run.last()
                    && (p - last).abs() > 180.0
                {
                    phase
                        .draw_series(LineSeries::new(
                            std::mem::take(&mut run),
                            colour.stroke_width(2),
                        ))
                        .ok()?;
                }
                run.push((*x, p));
            }
            phase
                .draw_series(LineSeries::new(run, colour.stroke_width(2)))
                .ok()?;
        }
        root.present().ok()?;
    }
    Some(svg)
}

/// Polar plots: each curve's complex amplitude (real against imaginary part) as the speed
/// runs, one panel per curve, the first speed marked. `None` without curves.
pub fn polar(rpm: &[f64], curves: &[(String, Vec<Complex>)], title: &str) -> Option<String> {
    if curves.is_empty() || rpm.is_empty() {
        return None;
    }
    let columns = 3usize.min(curves.len());
    let rows = curves.len().div_ceil(columns);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (1000, 40 + 330 * rows as u32)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let area = root.titled(title, ("sans-serif", 22)).ok()?;
        for (i, (panel, (name, values))) in area
            .split_evenly((rows, columns))
            .iter()
            .zip(curves)
            .enumerate()
        {
            let r = values.iter().map(|z| z.norm()).fold(0.0, f64::max);
            let r = if r > 0.0 && r.is_finite() {
                r * 1.1
            } else {
                1.0
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", 14))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(-r..r, -r..r)
                .ok()?;
            chart
                .configure_mesh()
                .x_label_formatter(&|v| format!("{v:.1e}"))
                .y_label_formatter(&|v| format!("{v:.1e}"))
                .label_style(("sans-serif", 10))
                .max_light_lines(1)
                .draw()
                .ok()?;
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    values.iter().map(|z| (z.re, z.im)),
                    colour.stroke_width(2),
                ))
                .ok()?;
            if let Some(z) = values.first() {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (z.re, z.im),
                        4,
                        BLACK.filled(),
                    )))
                    .ok()?;
            }
        }
        root.present().ok()?;
    }
    Some(svg)
}

/// The loops' sensitivity functions |S| in dB against frequency (log scale), with ISO
/// 14839-3's zone limits (9.5, 12 and 14 dB) as dashed lines. `None` without loops.
pub fn sensitivity(
    found: &[mbd_analysis::sensitivity::Sensitivity],
    title: &str,
) -> Option<String> {
    let first = found.first()?;
    let (f0, f1) = (*first.frequencies.first()?, *first.frequencies.last()?);
    let db = |z: &Complex| 20.0 * z.norm().log10();
    let values: Vec<f64> = found
        .iter()
        .flat_map(|s| s.values.iter().map(db))
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let (lo, hi) = (lo.min(-20.0) - 2.0, hi.max(16.0) + 2.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 600)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((f0..f1).log_scale(), lo..hi)
            .ok()?;
        chart
            .configure_mesh()
            .x_desc("frequency [Hz]")
            .y_desc("|S| [dB]")
            .label_style(("sans-serif", 12))
            .draw()
            .ok()?;
        for (limit, zone) in [(9.54, "A/B"), (12.04, "B/C"), (13.98, "C/D")] {
            let style = BLACK.mix(0.5).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(f0, limit), (f1, limit)],
                    6,
                    4,
                    style,
                ))
                .ok()?;
            chart
                .draw_series(std::iter::once(Text::new(
                    zone,
                    (f0 * 1.05, limit + 0.3),
                    ("sans-serif", 11),
                )))
                .ok()?;
        }
        for (i, s) in found.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let points = s
                .frequencies
                .iter()
                .zip(&s.values)
                .map(|(f, z)| (*f, db(z)));
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .ok()?
                .label(s.bearing.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .ok()?;
        root.present().ok()?;
    }
    Some(svg)
}

/// The colours of the forward, backward and other (mixed, no whirl) lines of a Campbell
/// diagram, and of its excitation lines, unstable points and critical speeds.
const FORWARD: RGBColor = RGBColor(31, 119, 180);
const BACKWARD: RGBColor = RGBColor(255, 127, 14);
const OTHER: RGBColor = RGBColor(127, 127, 127);
const UNSTABLE: RGBColor = RGBColor(214, 39, 40);

/// The Campbell diagram: each line's damped frequency (Hz) against the speed (rpm), forward
/// whirls solid blue, backward whirls dashed orange, the others (mixed, no whirl) grey; the
/// points where a line grows (σ > 0) as red dots, the excitation lines n × Ω black, the
/// critical speeds as black circles and the speed where a line becomes unstable as a red
/// vertical line. A line is drawn by the whirl it has at most of its points. `None` for a
/// diagram without lines.
pub fn campbell(c: &Campbell, title: &str) -> Option<String> {
    let (from, to) = (*c.speeds.first()?, *c.speeds.last()?);
    let top = c
        .lines
        .iter()
        .flat_map(|l| &l.points)
        .map(|p| p.hz())
        .fold(0.0, f64::max);
    // f64::max skips NaN: top is a number.
    if c.lines.is_empty() || top <= 0.0 {
        return None;
    }
    let top = 1.08 * top;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 700)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(from..to, 0.0..top)
            .ok()?;
        chart
            .configure_mesh()
            .x_desc("speed [rpm]")
            .y_desc("damped frequency [Hz]")
            .label_style(("sans-serif", 13))
            .max_light_lines(2)
            .draw()
            .ok()?;
        // Forward lines first, so that the backward ones' dashes show over them where they
        // coincide (at rest), and each kind's legend once, on its first series.
        let group_of = |w: Whirl| match w {
            Whirl::Forward => 0,
            Whirl::Backward => 1,
            Whirl::Mixed | Whirl::None => 2,
        };
        let mut order: Vec<&mbd_analysis::campbell::Line> = c.lines.iter().collect();
        order.sort_by_key(|l| group_of(l.whirl()));
        let mut labelled = [false; 3];
        for line in order {
            let points: Vec<(f64, f64)> = line.points.iter().map(|p| (p.rpm, p.hz())).collect();
            let group = group_of(line.whirl());
            let (colour, name) = [
                (FORWARD, "forward whirl"),
                (BACKWARD, "backward whirl"),
                (OTHER, "mixed or no whirl"),
            ][group];
            let style = colour.stroke_width(2);
            let drawn = if group == 1 {
                chart.draw_series(DashedLineSeries::new(points, 8, 5, style))
            } else {
                chart.draw_series(LineSeries::new(points, style))
            }
            .ok()?;
            if !labelled[group] {
                labelled[group] = true;
                drawn.label(name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            }
        }
        for (i, &n) in c.harmonics.iter().enumerate() {
            // n × Ω in Hz, to where it leaves the chart.
            let end = to.min(top * 60.0 / n);
            let series = chart
                .draw_series(LineSeries::new(
                    [(from, n * from / 60.0), (end, n * end / 60.0)],
                    BLACK.stroke_width(1),
                ))
                .ok()?;
            if i == 0 {
                series
                    .label("excitation n × Ω")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
            }
            // Its label inside the chart, left of and above where it leaves.
            let style = ("sans-serif", 13)
                .into_font()
                .into_text_style(chart.plotting_area())
                .pos(Pos::new(HPos::Right, VPos::Bottom));
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{}×", mbd_runtime::contract::rules::shown(n)),
                    (end, n * end / 60.0),
                    style,
                )))
                .ok()?;
        }
        let unstable: Vec<(f64, f64)> = c
            .lines
            .iter()
            .flat_map(|l| &l.points)
            .filter(|p| p.eigenvalue.re > 0.0)
            .map(|p| (p.rpm, p.hz()))
            .collect();
        if !unstable.is_empty() {
            chart
                .draw_series(
                    unstable
                        .iter()
                        .map(|p| Circle::new(*p, 3, UNSTABLE.filled())),
                )
                .ok()?
                .label("unstable (σ > 0)")
                .legend(|(x, y)| Circle::new((x + 10, y), 3, UNSTABLE.filled()));
        }
        if !c.criticals.is_empty() {
            chart
                .draw_series(
                    c.criticals
                        .iter()
                        .map(|x| Circle::new((x.rpm, x.hz), 6, BLACK.stroke_width(2))),
                )
                .ok()?
                .label("critical speed")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
        }
        if let Some(onset) = c.onset() {
            chart
                .draw_series(DashedLineSeries::new(
                    [(onset.rpm, 0.0), (onset.rpm, top)],
                    6,
                    4,
                    UNSTABLE.stroke_width(2),
                ))
                .ok()?
                .label(format!("stability threshold {:.1} rpm", onset.rpm))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], UNSTABLE.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .ok()?;
        root.present().ok()?;
    }
    Some(svg)
}
