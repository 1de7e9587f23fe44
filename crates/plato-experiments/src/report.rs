//! Everything a finished run writes besides the records: `summary.md`,
//! `mttf.svg`, `crashes.svg`, `panels.svg`, `survival.svg` and a flight
//! picture; and
//! [`rewrite_report`], which writes them again from a finished folder.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plato_algos::IterationRecord;

use crate::config::Experiment;
use crate::diagnostics_table::diagnostics_markdown;
use crate::error::ExperimentError;
use crate::flight::{FlightTrace, write_flight_picture};
use crate::layout::CONFIG_FILE;
use crate::plots::write_plots;
use crate::records::read_run_folder;
use crate::records::write_atomic;
use crate::summary::Summary;
use crate::survival::{SURVIVAL_SVG, survival_svg};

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
    let mut text = summary.to_markdown();
    if let Some(d) = diagnostics_markdown(&summary.methods, records) {
        text.push_str(&d);
    }
    write_atomic(&md, &text)?;
    let mut files = vec![md];
    files.extend(write_plots(&summary, dir)?);
    let survival = dir.join(SURVIVAL_SVG);
    write_atomic(&survival, &survival_svg(&summary, records)?)?;
    files.push(survival);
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

/// Writes the summary and plots of the finished (or partial) run in `dir`
/// again from its `records.jsonl` and `experiment.toml`, with this
/// version's tables and figures (no flight picture, no training; the
/// configuration hash is not checked, so older runs can be re-reported).
///
/// # Errors
/// A missing or corrupt `records.jsonl` or `experiment.toml` (named), or the
/// errors of [`write_report`].
pub fn rewrite_report(dir: &Path) -> Result<Report, ExperimentError> {
    let records = read_run_folder(dir)?.records;
    let experiment = Experiment::from_file(dir.join(CONFIG_FILE))?.with_output(dir.to_path_buf());
    write_report(&experiment, &records, None)
}

/// The whole `--report DIR` command: [`rewrite_report`] and the list of
/// files written. Exit code 0 on success, 1 on an error (printed).
pub fn run_report_command(dir: &Path) -> ExitCode {
    match rewrite_report(dir) {
        Ok(report) => {
            for f in &report.files {
                println!("wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
