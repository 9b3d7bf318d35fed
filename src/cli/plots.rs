//! SVG figures in the manner of the paper's Figs. 3-7, the laws overlaid, and the
//! free-vibration base energy. Line styles come from the laws' registry: the paper's (MBDF
//! dotted blue, BEDP dashed red, LQR solid black), the NONE baseline in grey and COUPLED in purple.

use std::ops::Range;
use std::path::{Path, PathBuf};

use fbrms::Law;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::run::{RunOutput, Trace};
use super::CliError;

pub(super) const SIZE: (u32, u32) = (960, 600);
pub(super) const FONT: &str = "sans-serif";
/// Pixels taken by the caption, margins and axis label areas around the plotting area.
pub(super) const MARGIN: u32 = 15;
pub(super) const X_LABEL_AREA: u32 = 50;
pub(super) const Y_LABEL_AREA: u32 = 80;
const CAPTION_AREA: u32 = 40;

/// Line pattern of one curve.
#[derive(Clone, Copy)]
pub(super) enum Pattern {
    Solid,
    Dashed { dash: i32, gap: i32 },
}

#[derive(Clone, Copy)]
pub(super) struct LineStyle {
    pub color: RGBColor,
    pub width: u32,
    pub pattern: Pattern,
}

pub(super) fn law_style(law: Law) -> LineStyle {
    let style = law.info().style;
    let (r, g, b) = style.rgb;
    let pattern = match style.dash {
        None => Pattern::Solid,
        // Pixel lengths of a few units: far inside i32.
        Some((dash, gap)) => Pattern::Dashed { dash: dash as i32, gap: gap as i32 },
    };
    LineStyle { color: RGBColor(r, g, b), width: style.width, pattern }
}

pub(super) struct Curve {
    pub label: String,
    pub style: LineStyle,
    pub points: Vec<(f64, f64)>,
}

pub(super) struct Figure<'a> {
    pub file: &'a str,
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub legend: SeriesLabelPosition,
    pub curves: Vec<Curve>,
}

pub(super) fn drawing_error(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError(format!("cannot draw {}: {e}", path.display()))
}

/// Bounds of the curves' values on one axis, padded by 5 % so that lines clear the frame.
fn padded_range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
    (lo - 0.05 * span)..(hi + 0.05 * span)
}

/// Tick labels with as many decimals as about ten ticks over `span` need, and no `-0`.
pub(super) fn tick_format(span: f64) -> impl Fn(&f64) -> String {
    let decimals = (-(span / 10.0).log10().floor()).clamp(0.0, 12.0) as usize;
    move |v: &f64| {
        let text = format!("{v:.decimals$}");
        if text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
            text.trim_start_matches('-').to_string()
        } else {
            text
        }
    }
}

fn draw<Y>(path: &Path, figure: &Figure, size: (u32, u32), x: Range<f64>, y: Y, y_format: &dyn Fn(&f64) -> String) -> Result<(), CliError>
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let error = |e| drawing_error(path, e);
    let x_format = tick_format(x.end - x.start);
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(error)?;
    let mut chart = ChartBuilder::on(&root).caption(figure.title, (FONT, 22)).margin(MARGIN).x_label_area_size(X_LABEL_AREA).y_label_area_size(Y_LABEL_AREA).build_cartesian_2d(x, y).map_err(error)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(figure.x_label)
        .y_desc(figure.y_label)
        .x_label_formatter(&x_format)
        .y_label_formatter(y_format)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(235, 235, 235));
    mesh.draw().map_err(error)?;
    for curve in &figure.curves {
        let s = curve.style;
        let shape = ShapeStyle { color: s.color.to_rgba(), filled: false, stroke_width: s.width };
        let points = curve.points.iter().copied();
        let drawn = match s.pattern {
            Pattern::Solid => chart.draw_series(LineSeries::new(points, shape)),
            Pattern::Dashed { dash, gap } => chart.draw_series(DashedLineSeries::new(points, dash, gap, shape)),
        }
        .map_err(error)?;
        drawn.label(&curve.label).legend(move |(px, py)| -> DynElement<'static, _, _> {
            let ends = vec![(px, py), (px + 30, py)];
            match s.pattern {
                Pattern::Solid => PathElement::new(ends, shape).into_dyn(),
                Pattern::Dashed { dash, gap } => DashedPathElement::new(ends, dash, gap, shape).into_dyn(),
            }
        });
    }
    chart
        .configure_series_labels()
        .position(figure.legend.clone())
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 15))
        .legend_area_size(40)
        .draw()
        .map_err(error)?;
    root.present().map_err(error)
}

/// From the start of the runs (t = 0) to the latest recorded time.
fn time_span(figure: &Figure) -> Range<f64> {
    let end = figure.curves.iter().flat_map(|c| c.points.last()).map(|p| p.0).fold(0.0, f64::max);
    0.0..if end > 0.0 { end } else { 1.0 }
}

/// A figure over time on linear axes.
fn time_figure(out: &Path, figure: &Figure) -> Result<PathBuf, CliError> {
    let path = out.join(figure.file);
    let y = padded_range(figure.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)));
    let y_format = tick_format(y.end - y.start);
    draw(&path, figure, SIZE, time_span(figure), y, &y_format)?;
    Ok(path)
}

/// A figure of `y` against any `x` on linear axes, both ranges from the data.
pub(super) fn xy_figure(out: &Path, figure: &Figure) -> Result<PathBuf, CliError> {
    let path = out.join(figure.file);
    let x = padded_range(figure.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)));
    let y = padded_range(figure.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)));
    let y_format = tick_format(y.end - y.start);
    draw(&path, figure, SIZE, x, y, &y_format)?;
    Ok(path)
}

/// A figure over time with a logarithmic value axis; values at or below zero are clipped
/// to the floor of the axis, which spans at most twelve decades below the largest value.
fn log_time_figure(out: &Path, mut figure: Figure) -> Result<PathBuf, CliError> {
    let path = out.join(figure.file);
    let values = || figure.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).filter(|v| v.is_finite() && *v > 0.0);
    let top = values().fold(f64::MIN_POSITIVE, f64::max);
    let floor = values().fold(top, f64::min).max(top * 1e-12);
    for curve in &mut figure.curves {
        for p in &mut curve.points {
            p.1 = p.1.max(floor);
        }
    }
    let y = ((floor / 2.0)..(top * 2.0)).log_scale();
    let format = |v: &f64| format!("{v:.0e}");
    draw(&path, &figure, SIZE, time_span(&figure), y, &format)?;
    Ok(path)
}

/// The X-Y plane at equal scale on both axes.
fn path_figure(out: &Path, figure: &Figure) -> Result<PathBuf, CliError> {
    let path = out.join(figure.file);
    let x = padded_range(figure.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)));
    let y = padded_range(figure.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)));
    let height = 820;
    let plot_height = (height - 2 * MARGIN - X_LABEL_AREA - CAPTION_AREA) as f64;
    let mut plot_width = plot_height * (x.end - x.start) / (y.end - y.start);
    let mut x = x;
    // A narrow figure-eight leaves no room for the legend and the title: widen the x range instead.
    let min_plot_width = 520.0;
    if plot_width < min_plot_width {
        let centre = 0.5 * (x.start + x.end);
        let half = 0.5 * (x.end - x.start) * min_plot_width / plot_width;
        x = (centre - half)..(centre + half);
        plot_width = min_plot_width;
    }
    let width = plot_width as u32 + 2 * MARGIN + Y_LABEL_AREA;
    let y_format = tick_format(y.end - y.start);
    draw(&path, figure, (width, height), x, y, &y_format)?;
    Ok(path)
}

/// Most points drawn per curve: the 10 ms series hold 10 000 points over 100 s, far more
/// than a figure's width resolves, and the base's periods are seconds long.
const MAX_POINTS: usize = 2500;

fn thinned(points: impl ExactSizeIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let n = points.len();
    let stride = n.div_ceil(MAX_POINTS).max(1);
    let mut kept: Vec<(f64, f64)> = Vec::with_capacity(n / stride + 2);
    let mut last = None;
    for (i, p) in points.enumerate() {
        if i % stride == 0 {
            kept.push(p);
        }
        last = Some((i, p));
    }
    // Keep the final point so that curves reach the end of the run.
    if let Some((i, p)) = last {
        if i % stride != 0 {
            kept.push(p);
        }
    }
    kept
}

fn law_curves(runs: &[&RunOutput], value: impl Fn(&Trace, usize) -> f64) -> Vec<Curve> {
    runs.iter()
        .map(|run| {
            let law = run.summary.spec.law;
            let t = &run.trace;
            Curve { label: law.info().label.to_string(), style: law_style(law), points: thinned((0..t.time.len()).map(|i| (t.time[i], value(t, i)))) }
        })
        .collect()
}

/// The planes the path is drawn in, as pairs of task rows: the task's plane for a 2-row
/// task, the xy, xz and yz views for a 3-row one.
fn path_views(task_rows: usize) -> Vec<(usize, usize)> {
    match task_rows {
        3 => vec![(0, 1), (0, 2), (1, 2)],
        _ => vec![(0, 1)],
    }
}

/// Writes the tracking figures (Figs. 3-7 and the tracking error; Fig. 3 in three views for
/// a 3-row task) and the free-vibration figures; returns their paths.
pub fn paper_figures(out: &Path, tracking: &[&RunOutput], free_vibration: &[&RunOutput]) -> Result<Vec<PathBuf>, CliError> {
    let mut written = Vec::new();
    if let Some(first) = tracking.first() {
        let axes = &first.trace.axes;
        for (a, b) in path_views(axes.task.len()) {
            let (name_a, name_b) = (axes.task[a], axes.task[b]);
            let view = |p: &[f64; 3]| (p[a], p[b]);
            let mut curves = vec![Curve {
                label: "planned".into(),
                style: LineStyle { color: RGBColor(0, 170, 90), width: 5, pattern: Pattern::Solid },
                points: thinned(first.trace.reference.iter().map(view)),
            }];
            for run in tracking {
                let law = run.summary.spec.law;
                curves.push(Curve { label: format!("actual, {}", law.info().label), style: law_style(law), points: thinned(run.trace.tip.iter().map(view)) });
            }
            let file = format!("fig3_{name_a}{name_b}_path.svg");
            let title = format!("Fig. 3: end-effector path in the {}-{} plane", name_a.to_uppercase(), name_b.to_uppercase());
            let (x_label, y_label) = (format!("{name_a} (m)"), format!("{name_b} (m)"));
            let figure = Figure { file: &file, title: &title, x_label: &x_label, y_label: &y_label, legend: SeriesLabelPosition::MiddleRight, curves };
            written.push(path_figure(out, &figure)?);
        }

        use SeriesLabelPosition::{UpperLeft, UpperRight};
        // The planar base's translation |(x_b, y_b)| and signed rotation th_b, as the paper
        // plots them; a base with several rotations gets the norms |(x, y, z)|, |(rx, ry, rz)|.
        let (translation, rotation) = match axes.base_rotation[..] {
            [th] => (format!("|({})|", axes.base_translation.iter().map(|n| format!("{n}_b")).collect::<Vec<_>>().join(", ")), format!("{th}_b")),
            _ => (format!("|({})|", axes.base_translation.join(", ")), format!("|({})|", axes.base_rotation.join(", "))),
        };
        let (translation_title, translation_label) = (format!("Fig. 4: base translation deflection {translation}"), format!("{translation} (mm)"));
        let (rotation_title, rotation_label) = (format!("Fig. 5: base rotation deflection {rotation}"), format!("{rotation} (mrad)"));
        let figures = [
            ("fig4_base_translation.svg", translation_title.as_str(), translation_label.as_str(), UpperRight, law_curves(tracking, |t, i| t.base_translation[i] * 1e3)),
            ("fig5_base_rotation.svg", rotation_title.as_str(), rotation_label.as_str(), UpperRight, law_curves(tracking, |t, i| t.base_rotation[i] * 1e3)),
            ("fig6_base_energy.svg", "Fig. 6: instantaneous base energy E_b", "E_b (J)", UpperRight, law_curves(tracking, |t, i| t.base_energy[i])),
            ("fig7_base_energy_integral.svg", "Fig. 7: time integral of the base energy", "integral of E_b dt (J s)", UpperLeft, law_curves(tracking, |t, i| t.base_energy_integral[i])),
            ("tracking_error.svg", "End-effector tracking error |x - x_d|", "|x - x_d| (mm)", UpperRight, law_curves(tracking, |t, i| t.tracking_error[i] * 1e3)),
        ];
        for (file, title, y_label, legend, curves) in figures {
            written.push(time_figure(out, &Figure { file, title, x_label: "time (s)", y_label, legend, curves })?);
        }
    }
    if !free_vibration.is_empty() {
        let energy = Figure {
            file: "free_vibration_base_energy.svg",
            title: "Free vibration: base energy E_b (log scale)",
            x_label: "time (s)",
            y_label: "E_b (J)",
            legend: SeriesLabelPosition::UpperRight,
            curves: law_curves(free_vibration, |t, i| t.base_energy[i]),
        };
        written.push(log_time_figure(out, energy)?);
        let integral = Figure {
            file: "free_vibration_base_energy_integral.svg",
            title: "Free vibration: time integral of the base energy",
            x_label: "time (s)",
            y_label: "integral of E_b dt (J s)",
            legend: SeriesLabelPosition::LowerRight,
            curves: law_curves(free_vibration, |t, i| t.base_energy_integral[i]),
        };
        written.push(time_figure(out, &integral)?);
    }
    Ok(written)
}
