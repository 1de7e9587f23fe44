//! SVG plots (plotters' SVG backend): MTTF and training crashes against the
//! iteration, one line per method with its confidence band, like the
//! paper's panels.

use std::path::{Path, PathBuf};

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::error::ExperimentError;
use crate::records::write_atomic;
use crate::summary::{Summary, SummaryRow};

/// File name of the MTTF plot.
pub const MTTF_SVG: &str = "mttf.svg";
/// File name of the crashes plot.
pub const CRASHES_SVG: &str = "crashes.svg";

/// Which quantity a plot shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Mean time to failure of the learned policy (s).
    Mttf,
    /// Crashes during the training flight of the iteration.
    Crashes,
}

impl Metric {
    fn value(self, r: &SummaryRow) -> (f64, f64, f64) {
        let i = match self {
            Metric::Mttf => &r.mttf_s,
            Metric::Crashes => &r.crashes,
        };
        (i.mean, i.lower(), i.upper())
    }

    fn axis(self) -> &'static str {
        match self {
            Metric::Mttf => "MTTF (s)",
            Metric::Crashes => "training crashes per iteration",
        }
    }
}

/// Line colours (the usual ten-colour cycle).
const COLOURS: [RGBColor; 10] = [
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

/// Colour of the `i`-th method.
pub(crate) fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// Draws `metric` against the iteration for every method of `summary`, with
/// the interval as a translucent band; returns the SVG document.
///
/// # Errors
/// [`ExperimentError::Plot`] if drawing fails.
pub fn plot_svg(summary: &Summary, metric: Metric, title: &str) -> Result<String, ExperimentError> {
    let name = match metric {
        Metric::Mttf => MTTF_SVG,
        Metric::Crashes => CRASHES_SVG,
    };
    let all: Vec<usize> = (0..summary.methods.len()).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (820, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(name, &e))?;
        draw_panel(&root, summary, metric, &all, title, 20, name)?;
        root.present().map_err(|e| plot_error(name, &e))?;
    }
    Ok(svg)
}

fn plot_error(name: &str, e: &dyn std::fmt::Display) -> ExperimentError {
    ExperimentError::Plot {
        name: name.to_string(),
        message: e.to_string(),
    }
}

/// The chart of one panel, iteration (x) against the metric (y).
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws `metric` for the methods at `methods` (indices into
/// `summary.methods`, which also pick the colours) into `area`: axes, the
/// cap of the MTTF, one band, line and points per method, the legend.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    summary: &Summary,
    metric: Metric,
    methods: &[usize],
    title: &str,
    title_size: u32,
    name: &str,
) -> Result<(), ExperimentError> {
    let err = |e: &dyn std::fmt::Display| plot_error(name, e);
    let mut chart = draw_axes(area, summary, metric, title, title_size).map_err(|e| err(&e))?;
    // Bands are clipped to what the metric can be: [0, cap] for the MTTF,
    // [0, inf) for crashes.
    let top = match metric {
        Metric::Mttf => summary.max_flight_time_s.unwrap_or(f64::INFINITY),
        Metric::Crashes => f64::INFINITY,
    };
    for &k in methods {
        let method = &summary.methods[k];
        let pts = method_points(summary, metric, method, top);
        draw_method(&mut chart, &pts, colour(k), method).map_err(|e| err(&e))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|e| err(&e))
}

/// The top of a panel's y axis: above the largest upper bound, or just
/// above the flight-time cap for the MTTF (which cannot exceed it).
fn y_axis_top(summary: &Summary, metric: Metric) -> f64 {
    let mut y_max = summary
        .rows
        .iter()
        .map(|r| metric.value(r).2)
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    if metric == Metric::Mttf
        && let Some(cap) = summary.max_flight_time_s
    {
        y_max = cap;
    }
    if y_max > 0.0 { y_max * 1.08 } else { 1.0 }
}

/// A panel's chart with its caption, axes and mesh, and for the MTTF the
/// flight-time cap as a grey line.
fn draw_axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    summary: &Summary,
    metric: Metric,
    title: &str,
    title_size: u32,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let max_it = summary.rows.iter().map(|r| r.iteration).max().unwrap_or(0);
    let (x0, x1) = (-0.3, max_it as f64 + 0.3);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", title_size))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, 0.0..y_axis_top(summary, metric))?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .y_desc(metric.axis())
        .x_labels((max_it + 1).min(11))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    if metric == Metric::Mttf
        && let Some(cap) = summary.max_flight_time_s
    {
        chart.draw_series(LineSeries::new(
            [(x0, cap), (x1, cap)],
            BLACK.mix(0.35).stroke_width(1),
        ))?;
    }
    Ok(chart)
}

/// `method`'s finite points `(iteration, mean, lower, upper)`, the bounds
/// clipped to `[0, top]`.
fn method_points(
    summary: &Summary,
    metric: Metric,
    method: &str,
    top: f64,
) -> Vec<(f64, f64, f64, f64)> {
    summary
        .rows_of(method)
        .map(|r| {
            let (m, lo, hi) = metric.value(r);
            (
                r.iteration as f64,
                m,
                lo.clamp(0.0, top),
                hi.clamp(0.0, top),
            )
        })
        .filter(|(_, m, lo, hi)| m.is_finite() && lo.is_finite() && hi.is_finite())
        .collect()
}

/// One method's band (if it has width), line (with its legend entry) and
/// points, in colour `c`.
fn draw_method<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    pts: &[(f64, f64, f64, f64)],
    c: RGBColor,
    label: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if pts.is_empty() {
        return Ok(());
    }
    let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.3)).collect();
    band.extend(pts.iter().rev().map(|p| (p.0, p.2)));
    if pts.iter().any(|p| p.3 > p.2) {
        chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.15))))?;
    }
    let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
    chart
        .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))?
        .label(label.to_string())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2)));
    chart.draw_series(PointSeries::of_element(line, 3, c, &|p, s, st| {
        Circle::new(p, s, st.filled())
    }))?;
    Ok(())
}

/// File name of the multi-panel figure.
pub const PANELS_SVG: &str = "panels.svg";

/// The method groups of the multi-panel figure: DAgger arms, coaching arms
/// and the rest (PLATO, supervised, MPC-GPS, ...), as indices into
/// `summary.methods`; the first PLATO arm is drawn in every group as the
/// reference. Empty groups are left out.
pub fn panel_groups(summary: &Summary) -> Vec<(&'static str, Vec<usize>)> {
    let family = |m: &str| {
        if m.starts_with("dagger(") {
            1
        } else if m.starts_with("coaching(") {
            2
        } else {
            0
        }
    };
    let plato = summary.methods.iter().position(|m| m.starts_with("plato("));
    let names = ["PLATO and the others", "DAgger", "DAgger with coaching"];
    let mut out = Vec::new();
    for (g, name) in names.iter().enumerate() {
        let mut members: Vec<usize> = (0..summary.methods.len())
            .filter(|&k| family(&summary.methods[k]) == g)
            .collect();
        if members.is_empty() {
            continue;
        }
        if let Some(p) = plato
            && !members.contains(&p)
        {
            members.insert(0, p);
        }
        out.push((*name, members));
    }
    out
}

/// A multi-panel figure like the paper's Fig. 3: MTTF (top row) and
/// training crashes (bottom row) against the iteration, one column per
/// method group of [`panel_groups`], so that ten methods stay legible.
///
/// # Errors
/// [`ExperimentError::Plot`] if drawing fails.
pub fn panels_svg(summary: &Summary) -> Result<String, ExperimentError> {
    let groups = panel_groups(summary);
    let columns = groups.len().max(1);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (560 * columns as u32, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(PANELS_SVG, &e))?;
        let root = root
            .titled(&summary.name, ("sans-serif", 22))
            .map_err(|e| plot_error(PANELS_SVG, &e))?;
        let cells = root.split_evenly((2, columns));
        for (col, (name, members)) in groups.iter().enumerate() {
            for (row, metric) in [Metric::Mttf, Metric::Crashes].into_iter().enumerate() {
                let what = match metric {
                    Metric::Mttf => "MTTF",
                    Metric::Crashes => "training crashes",
                };
                draw_panel(
                    &cells[row * columns + col],
                    summary,
                    metric,
                    members,
                    &format!("{name}: {what}"),
                    16,
                    PANELS_SVG,
                )?;
            }
        }
        root.present().map_err(|e| plot_error(PANELS_SVG, &e))?;
    }
    Ok(svg)
}

/// Writes `mttf.svg`, `crashes.svg` and the multi-panel `panels.svg` for
/// `summary` into `dir`; returns their paths.
///
/// # Errors
/// [`ExperimentError::Plot`] or [`ExperimentError::Io`].
pub fn write_plots(summary: &Summary, dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut out = Vec::new();
    for (metric, file, what) in [
        (Metric::Mttf, MTTF_SVG, "mean time to failure"),
        (Metric::Crashes, CRASHES_SVG, "crashes during training"),
    ] {
        let title = format!("{}: {what}", summary.name);
        let svg = plot_svg(summary, metric, &title)?;
        let path = dir.join(file);
        write_atomic(&path, &svg)?;
        out.push(path);
    }
    let path = dir.join(PANELS_SVG);
    write_atomic(&path, &panels_svg(summary)?)?;
    out.push(path);
    Ok(out)
}
