//! Survival curves of the final policies: for each method, the share of its
//! evaluation flights (pooled over seeds, last iteration) still flying at
//! time `t`, for `t` from 0 to the cap. The MTTF of a method whose flights
//! mostly reach the cap is censored; its survival curve still shows how its
//! flights end before the cap and how many reach it.

use plato_algos::IterationRecord;
use plotters::prelude::*;

use crate::error::ExperimentError;
use crate::plots::panel_groups;
use crate::summary::Summary;

/// File name of the survival figure.
pub const SURVIVAL_SVG: &str = "survival.svg";

/// The empirical survival function of `times` (s) at `t`: the share of
/// flights that lasted longer than `t` (a flight at the cap counts as
/// surviving up to the cap). 0 for no flights.
pub fn survival_at(times: &[f64], t: f64) -> f64 {
    if times.is_empty() {
        return 0.0;
    }
    times.iter().filter(|&&x| x > t).count() as f64 / times.len() as f64
}

/// The pooled final-iteration flight times of `method` in `records`.
pub fn final_flight_times(records: &[IterationRecord], method: &str) -> Vec<f64> {
    let last = records
        .iter()
        .filter(|r| r.method == method)
        .map(|r| r.iteration)
        .max();
    records
        .iter()
        .filter(|r| r.method == method && Some(r.iteration) == last)
        .flat_map(|r| r.eval_flight_times_s.iter().copied())
        .filter(|t| t.is_finite())
        .collect()
}

/// The survival figure: one panel per method group of
/// [`panel_groups`], the share of flights still
/// flying against time (s).
///
/// # Errors
/// [`ExperimentError::Plot`] if drawing fails.
pub fn survival_svg(
    summary: &Summary,
    records: &[IterationRecord],
) -> Result<String, ExperimentError> {
    let err = |e: &dyn std::fmt::Display| ExperimentError::Plot {
        name: SURVIVAL_SVG.to_string(),
        message: e.to_string(),
    };
    let groups = panel_groups(summary);
    let columns = groups.len().max(1);
    let times: Vec<Vec<f64>> = summary
        .methods
        .iter()
        .map(|m| final_flight_times(records, m))
        .collect();
    let cap = summary
        .max_flight_time_s
        .unwrap_or_else(|| times.iter().flatten().copied().fold(1.0_f64, f64::max));
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (560 * columns as u32, 460)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(
                &format!(
                    "{}: final policies, share of evaluation flights still flying",
                    summary.name
                ),
                ("sans-serif", 20),
            )
            .map_err(|e| err(&e))?;
        let cells = root.split_evenly((1, columns));
        for (cell, (name, members)) in cells.iter().zip(&groups) {
            let mut chart = ChartBuilder::on(cell)
                .caption(*name, ("sans-serif", 16))
                .margin(14)
                .x_label_area_size(42)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..cap, 0.0..1.05)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc("flight time (s)")
                .y_desc("share still flying")
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(|e| err(&e))?;
            for &k in members {
                let c = crate::plots::colour(k);
                let steps = 120;
                let line: Vec<(f64, f64)> = (0..=steps)
                    .map(|i| {
                        let t = cap * i as f64 / steps as f64;
                        (t, survival_at(&times[k], t.min(cap - 1e-9)))
                    })
                    .collect();
                chart
                    .draw_series(LineSeries::new(line, c.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(summary.methods[k].clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .position(SeriesLabelPosition::LowerLeft)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}
