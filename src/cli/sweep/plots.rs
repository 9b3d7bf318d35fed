//! The sweep's figures, on the plot setup of `cli/plots.rs`: each metric against a 1-D grid's
//! parameter (one curve per law), a heat map per law and metric for a 2-D grid, and the
//! empirical CDF of each metric per law for a Monte Carlo sweep. Failed runs are left out
//! (grey cells in a heat map).

use std::path::{Path, PathBuf};

use fbrms::Law;
use plotters::prelude::*;

use super::spec::{Design, Plan};
use crate::cli::plots::{drawing_error, law_style, tick_format, xy_figure, Curve, Figure, FONT, MARGIN, SIZE, X_LABEL_AREA, Y_LABEL_AREA};
use crate::cli::CliError;

/// Metric columns worth a figure: all but the per-joint torque peaks.
fn plotted(metric: &str) -> bool {
    !metric.starts_with("peak_torque_Nm[")
}

fn file_part(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect::<String>().trim_matches('_').to_string()
}

/// `(point, law, value)` of the successful runs for one metric column.
fn values(rows: &[Vec<String>], column: usize, law: Law) -> Vec<(usize, f64)> {
    rows.iter()
        .filter(|r| r[1] == law.name() && r[r.len() - 2] == "ok")
        .filter_map(|r| Some((r[0].parse().ok()?, r[column].parse::<f64>().ok().filter(|v| v.is_finite())?)))
        .collect()
}

pub fn write(out: &Path, plan: &Plan, paths: &[String], metrics: &[String], rows: &[Vec<String>]) -> Result<Vec<PathBuf>, CliError> {
    let mut written = Vec::new();
    let first_metric = 2 + paths.len();
    for (m, metric) in metrics.iter().enumerate().filter(|(_, m)| plotted(m)) {
        let column = first_metric + m;
        match &plan.design {
            Design::Grid { axes } if axes.len() == 1 => {
                let curves = plan
                    .laws
                    .iter()
                    .map(|&law| {
                        let mut points: Vec<(f64, f64)> = values(rows, column, law).into_iter().map(|(p, v)| (plan.points[p][0], v)).collect();
                        points.sort_by(|a, b| a.0.total_cmp(&b.0));
                        Curve { label: law.name().to_uppercase(), style: law_style(law), points }
                    })
                    .collect();
                let file = format!("sweep_{}.svg", file_part(metric));
                let title = format!("{metric} against {}", paths[0]);
                written.push(xy_figure(out, &Figure { file: &file, title: &title, x_label: &paths[0], y_label: metric, legend: SeriesLabelPosition::UpperRight, curves })?);
            }
            Design::Grid { axes } if axes.len() == 2 => {
                for &law in &plan.laws {
                    let cells: Vec<(f64, f64, f64)> = values(rows, column, law).into_iter().map(|(p, v)| (plan.points[p][0], plan.points[p][1], v)).collect();
                    let file = out.join(format!("heatmap_{}_{}.svg", law.name(), file_part(metric)));
                    let failed = axes[0].len() * axes[1].len() - cells.len();
                    let title = if failed > 0 { format!("{}: {metric} (grey: {failed} failed runs)", law.name().to_uppercase()) } else { format!("{}: {metric}", law.name().to_uppercase()) };
                    heat_map(&file, &title, (&paths[0], &paths[1]), (&axes[0], &axes[1]), &cells, metric)?;
                    written.push(file);
                }
            }
            Design::Grid { .. } => {}
            Design::MonteCarlo { samples, .. } => {
                let curves = plan
                    .laws
                    .iter()
                    .map(|&law| {
                        let mut v: Vec<f64> = values(rows, column, law).into_iter().map(|(_, v)| v).collect();
                        v.sort_by(f64::total_cmp);
                        let n = v.len() as f64;
                        // A staircase: the CDF rises by 1/n at each sorted value.
                        let points = v.iter().enumerate().flat_map(|(i, &x)| [(x, i as f64 / n), (x, (i + 1) as f64 / n)]).collect();
                        Curve { label: format!("{} ({} of {samples} runs)", law.name().to_uppercase(), v.len()), style: law_style(law), points }
                    })
                    .collect();
                let file = format!("cdf_{}.svg", file_part(metric));
                let title = format!("Empirical CDF of {metric}, {samples} samples");
                written.push(xy_figure(out, &Figure { file: &file, title: &title, x_label: metric, y_label: "fraction of runs at or below", legend: SeriesLabelPosition::LowerRight, curves })?);
            }
        }
    }
    Ok(written)
}

/// Viridis at five stops, linearly interpolated: dark blue (low) to yellow (high), readable in grey.
fn color(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges of a grid axis: midway between neighbouring values, half a step beyond the ends.
fn edges(axis: &[f64]) -> Vec<(f64, f64)> {
    let mut sorted = axis.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    let half = |i: usize| if sorted.len() > 1 { 0.5 * (sorted[i.min(sorted.len() - 2) + 1] - sorted[i.min(sorted.len() - 2)]) } else { 0.5 * sorted[0].abs().max(1.0) };
    axis.iter()
        .map(|v| {
            let i = sorted.iter().position(|s| s == v).unwrap_or(0);
            let lo = if i == 0 { v - half(0) } else { 0.5 * (sorted[i - 1] + v) };
            let hi = if i + 1 == sorted.len() { v + half(i) } else { 0.5 * (v + sorted[i + 1]) };
            (lo, hi)
        })
        .collect()
}

fn heat_map(path: &Path, title: &str, labels: (&str, &str), axes: (&[f64], &[f64]), cells: &[(f64, f64, f64)], metric: &str) -> Result<(), CliError> {
    let error = |e| drawing_error(path, e);
    let (x_edges, y_edges) = (edges(axes.0), edges(axes.1));
    let span = |e: &[(f64, f64)]| e.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| (lo.min(c.0), hi.max(c.1)));
    let (x_range, y_range) = (span(&x_edges), span(&y_edges));
    let (lo, hi) = cells.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| (lo.min(c.2), hi.max(c.2)));
    let (lo, hi) = if lo.is_finite() { (lo, if hi > lo { hi } else { lo + lo.abs().max(1e-12) }) } else { (0.0, 1.0) };

    let root = SVGBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(error)?;
    let (main, bar) = root.split_horizontally(SIZE.0 - 150);
    let mut chart = ChartBuilder::on(&main)
        .caption(title, (FONT, 22))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(error)?;
    let (x_format, y_format) = (tick_format(x_range.1 - x_range.0), tick_format(y_range.1 - y_range.0));
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(error)?;
    // Every planned cell, grey until a successful run fills it.
    let rectangles = x_edges.iter().zip(axes.0).flat_map(|(xe, xv)| {
        y_edges.iter().zip(axes.1).map(move |(ye, yv)| {
            let value = cells.iter().find(|c| c.0 == *xv && c.1 == *yv).map(|c| c.2);
            let fill = value.map_or(RGBColor(200, 200, 200), |v| color((v - lo) / (hi - lo)));
            Rectangle::new([(xe.0, ye.0), (xe.1, ye.1)], fill.filled())
        })
    });
    chart.draw_series(rectangles).map_err(error)?;

    let mut scale = ChartBuilder::on(&bar)
        .margin_top(MARGIN + 40)
        .margin_bottom(MARGIN + X_LABEL_AREA)
        .margin_right(10)
        .y_label_area_size(90)
        .caption(metric, (FONT, 13))
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(error)?;
    let v_format = tick_format(hi - lo);
    scale.configure_mesh().disable_mesh().disable_x_axis().y_label_formatter(&v_format).label_style((FONT, 13)).draw().map_err(error)?;
    const STEPS: usize = 100;
    let band = (hi - lo) / STEPS as f64;
    scale
        .draw_series((0..STEPS).map(|k| {
            let v = lo + band * k as f64;
            Rectangle::new([(0.0, v), (1.0, v + band)], color((k as f64 + 0.5) / STEPS as f64).filled())
        }))
        .map_err(error)?;
    root.present().map_err(error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_cover_the_axis_without_gaps() {
        let e = edges(&[1.0, 2.0, 4.0]);
        assert_eq!(e, [(0.5, 1.5), (1.5, 3.0), (3.0, 5.0)]);
        assert_eq!(edges(&[7.0]), [(3.5, 10.5)]);
    }

    #[test]
    fn colour_scale_runs_from_dark_to_light() {
        let brightness = |c: RGBColor| c.0 as u32 + c.1 as u32 + c.2 as u32;
        assert!(brightness(color(0.0)) < brightness(color(0.5)) && brightness(color(0.5)) < brightness(color(1.0)));
        assert_eq!(color(f64::NAN), color(0.0));
    }
}
