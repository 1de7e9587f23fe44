//! Everything a finished run writes besides the records: `summary.md`,
//! `mttf.svg`, `crashes.svg` and a flight picture.

use std::path::PathBuf;

use plato_algos::IterationRecord;

use crate::config::Experiment;
use crate::error::ExperimentError;
use crate::flight::{FlightTrace, write_flight_picture};
use crate::plots::write_plots;
use crate::records::write_atomic;
use crate::summary::Summary;

/// File name of the markdown summary.
pub const SUMMARY_FILE: &str = "summary.md";
/// File name of the flight picture.
pub const FLIGHT_SVG: &str = "flight.svg";

/// Confidence level of the tables and plots.
pub const LEVEL: f64 = 0.95;

/// What [`write_report`] produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The summary (95 % intervals).
    pub summary: Summary,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// The pictured flight, if one was requested and could be flown.
    pub flight: Option<FlightTrace>,
}

/// Writes `summary.md`, `mttf.svg` and `crashes.svg` for `records` into the
/// experiment's output folder, and, if `picture` names a method label and
/// seed whose final policy was saved, `flight.svg` (a flight of that
/// policy).
///
/// # Errors
/// [`ExperimentError::Io`] or [`ExperimentError::Plot`]; a flight picture
/// that cannot be made is an error too (e.g. the policy file is missing).
pub fn write_report(
    experiment: &Experiment,
    records: &[IterationRecord],
    picture: Option<(&str, u64)>,
) -> Result<Report, ExperimentError> {
    let dir = &experiment.output;
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let summary = Summary::new(Some(experiment), records, LEVEL);
    let md = dir.join(SUMMARY_FILE);
    write_atomic(&md, &summary.to_markdown())?;
    let mut files = vec![md];
    files.extend(write_plots(&summary, dir)?);
    let mut flight = None;
    if let Some((label, seed)) = picture {
        let path = dir.join(FLIGHT_SVG);
        flight = Some(write_flight_picture(experiment, label, seed, &path)?);
        files.push(path);
    }
    Ok(Report {
        summary,
        files,
        flight,
    })
}
