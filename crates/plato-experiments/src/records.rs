//! Result files: `records.jsonl` (the source of truth, one
//! [`IterationRecord`] per line) and `records.csv` (the same, for
//! spreadsheets).
//!
//! A record's `method` field holds the method's *label* in the experiment
//! (see [`MethodSpec::label`](crate::MethodSpec::label)); `(method, seed,
//! iteration)` identifies it. Every field except the `wall_` ones is a
//! deterministic function of the configuration, the method and the seed.
//!
//! CSV columns are the record's fields in declaration order; the per-flight
//! lists (`eval_flight_times_s`, `eval_distances_m`) are written as one
//! column each with values separated by `;`. Text is quoted when it
//! contains a comma, quote or line break.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use plato_algos::IterationRecord;

use crate::error::ExperimentError;

/// File name of the JSON-lines records.
pub const JSONL_FILE: &str = "records.jsonl";
/// File name of the CSV records.
pub const CSV_FILE: &str = "records.csv";

/// What identifies a record: method label, seed, iteration.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RecordKey {
    /// Method label.
    pub method: String,
    /// Seed.
    pub seed: u64,
    /// Iteration, from 0.
    pub iteration: usize,
}

impl RecordKey {
    /// The key of `r`.
    pub fn of(r: &IterationRecord) -> Self {
        RecordKey {
            method: r.method.clone(),
            seed: r.seed,
            iteration: r.iteration,
        }
    }
}

/// The CSV header line (without line break).
pub fn csv_header() -> String {
    [
        "method",
        "seed",
        "iteration",
        "beta",
        "training_crashes",
        "training_steps",
        "learner_fraction",
        "mean_task_cost",
        "mttf_s",
        "mttf_std_s",
        "eval_flight_times_s",
        "eval_distances_m",
        "eval_completed",
        "dataset_size",
        "mean_teacher_kl",
        "mpc_failures",
        "label_fallbacks",
        "training_loss",
        "wall_time_s",
        "wall_teacher_mpc_s",
        "wall_label_mpc_s",
        "wall_fit_s",
        "wall_eval_s",
        "wall_other_s",
    ]
    .join(",")
}

/// Quotes a CSV field if needed.
fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Joins floats with `;`.
fn csv_list(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(";")
}

/// One CSV line (without line break) for `r`.
pub fn csv_line(r: &IterationRecord) -> String {
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        csv_text(&r.method),
        r.seed,
        r.iteration,
        r.beta,
        r.training_crashes,
        r.training_steps,
        r.learner_fraction,
        r.mean_task_cost,
        r.mttf_s,
        r.mttf_std_s,
        csv_list(&r.eval_flight_times_s),
        csv_list(&r.eval_distances_m),
        r.eval_completed,
        r.dataset_size,
        r.mean_teacher_kl,
        r.mpc_failures,
        r.label_fallbacks,
        r.training_loss,
        r.wall_time_s,
        r.wall_teacher_mpc_s,
        r.wall_label_mpc_s,
        r.wall_fit_s,
        r.wall_eval_s,
        r.wall_other_s,
    )
}

/// One JSON line (without line break) for `r`.
///
/// # Errors
/// [`ExperimentError::Records`] if serialisation fails (it does not for
/// finite records; non-finite floats are written as `null`).
pub fn json_line(r: &IterationRecord) -> Result<String, ExperimentError> {
    serde_json::to_string(r).map_err(|e| ExperimentError::Records {
        path: PathBuf::from(JSONL_FILE),
        line: 0,
        message: format!("cannot serialise record: {e}"),
    })
}

/// Records read back from a JSON-lines file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadRecords {
    /// The complete records, in file order.
    pub records: Vec<IterationRecord>,
    /// Whether a trailing incomplete line (an interrupted write) was dropped.
    pub dropped_partial_line: bool,
}

/// Reads a JSON-lines records file. A missing file gives no records. The
/// last line is dropped if it has no line break or does not parse (a run
/// killed while writing); any other unreadable line is an error.
///
/// # Errors
/// [`ExperimentError::Io`] if the file cannot be read;
/// [`ExperimentError::Records`] for a corrupt line before the last.
pub fn read_jsonl(path: &Path) -> Result<ReadRecords, ExperimentError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(ReadRecords {
                records: Vec::new(),
                dropped_partial_line: false,
            });
        }
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    let mut records = Vec::new();
    let mut dropped = false;
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.split_terminator('\n').collect();
    let last = lines.len().saturating_sub(1);
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        if i == last && !complete {
            dropped = true;
            break;
        }
        match serde_json::from_str::<IterationRecord>(line) {
            Ok(r) => records.push(r),
            Err(_) if i == last => {
                dropped = true;
            }
            Err(e) => {
                return Err(ExperimentError::Records {
                    path: path.to_path_buf(),
                    line: i + 1,
                    message: e.to_string(),
                });
            }
        }
    }
    Ok(ReadRecords {
        records,
        dropped_partial_line: dropped,
    })
}

/// Writes `content` to `path` atomically (a temporary file, then rename).
pub(crate) fn write_atomic(path: &Path, content: &str) -> Result<(), ExperimentError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut f = File::create(&tmp).map_err(|e| ExperimentError::io(&tmp, e))?;
        f.write_all(content.as_bytes())
            .and_then(|_| f.sync_all())
            .map_err(|e| ExperimentError::io(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| ExperimentError::io(path, e))
}

/// Rewrites `records.jsonl` and `records.csv` in `dir` with exactly
/// `records`, in the given order (atomically, file by file).
///
/// # Errors
/// [`ExperimentError::Io`].
pub fn write_all(dir: &Path, records: &[IterationRecord]) -> Result<(), ExperimentError> {
    let mut jsonl = String::new();
    let mut csv = csv_header();
    csv.push('\n');
    for r in records {
        jsonl.push_str(&json_line(r)?);
        jsonl.push('\n');
        csv.push_str(&csv_line(r));
        csv.push('\n');
    }
    write_atomic(&dir.join(JSONL_FILE), &jsonl)?;
    write_atomic(&dir.join(CSV_FILE), &csv)
}

/// Appends records to `records.jsonl` and `records.csv`, flushing after
/// each one so that an interrupted run loses at most the record being
/// written.
#[derive(Debug)]
pub struct RecordWriter {
    dir: PathBuf,
    jsonl: BufWriter<File>,
    csv: BufWriter<File>,
}

impl RecordWriter {
    /// Opens both files in `dir` for appending (creating them; the CSV gets
    /// its header if it is new or empty).
    ///
    /// # Errors
    /// [`ExperimentError::Io`].
    pub fn append(dir: &Path) -> Result<Self, ExperimentError> {
        let open = |name: &str| {
            let p = dir.join(name);
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(&p)
                .map_err(|e| ExperimentError::io(&p, e))
        };
        let jsonl = open(JSONL_FILE)?;
        let csv_file = open(CSV_FILE)?;
        let csv_path = dir.join(CSV_FILE);
        let empty = csv_file
            .metadata()
            .map_err(|e| ExperimentError::io(&csv_path, e))?
            .len()
            == 0;
        let mut csv = BufWriter::new(csv_file);
        if empty {
            writeln!(csv, "{}", csv_header())
                .and_then(|_| csv.flush())
                .map_err(|e| ExperimentError::io(&csv_path, e))?;
        }
        Ok(RecordWriter {
            dir: dir.to_path_buf(),
            jsonl: BufWriter::new(jsonl),
            csv,
        })
    }

    /// Appends one record to both files and flushes them.
    ///
    /// # Errors
    /// [`ExperimentError::Io`].
    pub fn write(&mut self, r: &IterationRecord) -> Result<(), ExperimentError> {
        let line = json_line(r)?;
        let jp = self.dir.join(JSONL_FILE);
        writeln!(self.jsonl, "{line}")
            .and_then(|_| self.jsonl.flush())
            .map_err(|e| ExperimentError::io(&jp, e))?;
        let cp = self.dir.join(CSV_FILE);
        writeln!(self.csv, "{}", csv_line(r))
            .and_then(|_| self.csv.flush())
            .map_err(|e| ExperimentError::io(&cp, e))
    }
}
