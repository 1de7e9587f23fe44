//! Result files: `records.jsonl` (the source of truth, one
//! [`IterationRecord`] per line) and `records.csv` (the same, for
//! spreadsheets).
//!
//! A record's `method` field holds the method's *label* in the experiment
//! (see [`MethodSpec::label`](crate::MethodSpec::label)); `(method, seed,
//! iteration)` identifies it. Every field except the `wall_` ones is a
//! deterministic function of the configuration, the method and the seed.
//!
//! CSV columns are the record's fields in declaration order (without the nested `diagnostics`, which only the JSON lines carry); the per-flight
//! lists (`eval_flight_times_s`, `eval_distances_m`) are written as one
//! column each with values separated by `;`. Text is quoted when it
//! contains a comma, quote or line break.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use plato_algos::IterationRecord;
use serde::ser::{Serialize, SerializeStruct, Serializer};
use serde_json::Value;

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
        "training_envelope_exits",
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
        "mean_lambda",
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
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        csv_text(&r.method),
        r.seed,
        r.iteration,
        r.beta,
        r.training_crashes,
        r.training_envelope_exits,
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
        r.mean_lambda,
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

/// The record's scalar float fields, by name.
const F64_FIELDS: &[&str] = &[
    "beta",
    "learner_fraction",
    "mean_task_cost",
    "mttf_s",
    "mttf_std_s",
    "mean_teacher_kl",
    "mean_lambda",
    "training_loss",
    "wall_time_s",
    "wall_teacher_mpc_s",
    "wall_label_mpc_s",
    "wall_fit_s",
    "wall_eval_s",
    "wall_other_s",
];

/// The record's float list fields, by name.
const F64_LIST_FIELDS: &[&str] = &["eval_flight_times_s", "eval_distances_m"];

/// The scalar float field `name` of `r`.
fn f64_field<'a>(r: &'a mut IterationRecord, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "beta" => &mut r.beta,
        "learner_fraction" => &mut r.learner_fraction,
        "mean_task_cost" => &mut r.mean_task_cost,
        "mttf_s" => &mut r.mttf_s,
        "mttf_std_s" => &mut r.mttf_std_s,
        "mean_teacher_kl" => &mut r.mean_teacher_kl,
        "mean_lambda" => &mut r.mean_lambda,
        "training_loss" => &mut r.training_loss,
        "wall_time_s" => &mut r.wall_time_s,
        "wall_teacher_mpc_s" => &mut r.wall_teacher_mpc_s,
        "wall_label_mpc_s" => &mut r.wall_label_mpc_s,
        "wall_fit_s" => &mut r.wall_fit_s,
        "wall_eval_s" => &mut r.wall_eval_s,
        "wall_other_s" => &mut r.wall_other_s,
        _ => return None,
    })
}

/// The float list field `name` of `r`.
fn f64_list_field<'a>(r: &'a mut IterationRecord, name: &str) -> Option<&'a mut Vec<f64>> {
    match name {
        "eval_flight_times_s" => Some(&mut r.eval_flight_times_s),
        "eval_distances_m" => Some(&mut r.eval_distances_m),
        _ => None,
    }
}

/// The JSON spelling of a non-finite float: `"NaN"`, `"inf"` or `"-inf"`.
pub fn non_finite_text(x: f64) -> Option<&'static str> {
    if x.is_nan() {
        Some("NaN")
    } else if x == f64::INFINITY {
        Some("inf")
    } else if x == f64::NEG_INFINITY {
        Some("-inf")
    } else {
        None
    }
}

/// The float spelled `text` by [`non_finite_text`].
fn non_finite_value(text: &str) -> Option<f64> {
    match text {
        "NaN" => Some(f64::NAN),
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// A float as written by [`json_line`]: the number, or its
/// [`non_finite_text`].
struct JsonF64(f64);

impl Serialize for JsonF64 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match non_finite_text(self.0) {
            Some(text) => s.serialize_str(text),
            None => s.serialize_f64(self.0),
        }
    }
}

/// A float list as written by [`json_line`].
struct JsonF64s<'a>(&'a [f64]);

impl Serialize for JsonF64s<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().map(|x| JsonF64(*x)))
    }
}

/// A record as written by [`json_line`]: its fields in declaration order
/// (the same text as its derived serialisation when every float is finite).
struct JsonRecord<'a>(&'a IterationRecord);

impl Serialize for JsonRecord<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // Every field is written (the test `every_record_field_is_written`
        // compares the keys with the derived serialisation's).
        let IterationRecord {
            method,
            seed,
            iteration,
            beta,
            training_crashes,
            training_envelope_exits,
            training_steps,
            learner_fraction,
            mean_task_cost,
            mttf_s,
            mttf_std_s,
            eval_flight_times_s,
            eval_distances_m,
            eval_completed,
            dataset_size,
            mean_teacher_kl,
            mean_lambda,
            mpc_failures,
            label_fallbacks,
            diagnostics,
            training_loss,
            wall_time_s,
            wall_teacher_mpc_s,
            wall_label_mpc_s,
            wall_fit_s,
            wall_eval_s,
            wall_other_s,
            ..
        } = self.0;
        let mut st = s.serialize_struct("IterationRecord", 27)?;
        st.serialize_field("method", method)?;
        st.serialize_field("seed", seed)?;
        st.serialize_field("iteration", iteration)?;
        st.serialize_field("beta", &JsonF64(*beta))?;
        st.serialize_field("training_crashes", training_crashes)?;
        st.serialize_field("training_envelope_exits", training_envelope_exits)?;
        st.serialize_field("training_steps", training_steps)?;
        st.serialize_field("learner_fraction", &JsonF64(*learner_fraction))?;
        st.serialize_field("mean_task_cost", &JsonF64(*mean_task_cost))?;
        st.serialize_field("mttf_s", &JsonF64(*mttf_s))?;
        st.serialize_field("mttf_std_s", &JsonF64(*mttf_std_s))?;
        st.serialize_field("eval_flight_times_s", &JsonF64s(eval_flight_times_s))?;
        st.serialize_field("eval_distances_m", &JsonF64s(eval_distances_m))?;
        st.serialize_field("eval_completed", eval_completed)?;
        st.serialize_field("dataset_size", dataset_size)?;
        st.serialize_field("mean_teacher_kl", &JsonF64(*mean_teacher_kl))?;
        st.serialize_field("mean_lambda", &JsonF64(*mean_lambda))?;
        st.serialize_field("mpc_failures", mpc_failures)?;
        st.serialize_field("label_fallbacks", label_fallbacks)?;
        // Diagnostics are means of finite distances (0 without samples):
        // always finite, written as plain numbers, and only when measured.
        if let Some(d) = diagnostics {
            st.serialize_field("diagnostics", d)?;
        } else {
            st.skip_field("diagnostics")?;
        }
        st.serialize_field("training_loss", &JsonF64(*training_loss))?;
        st.serialize_field("wall_time_s", &JsonF64(*wall_time_s))?;
        st.serialize_field("wall_teacher_mpc_s", &JsonF64(*wall_teacher_mpc_s))?;
        st.serialize_field("wall_label_mpc_s", &JsonF64(*wall_label_mpc_s))?;
        st.serialize_field("wall_fit_s", &JsonF64(*wall_fit_s))?;
        st.serialize_field("wall_eval_s", &JsonF64(*wall_eval_s))?;
        st.serialize_field("wall_other_s", &JsonF64(*wall_other_s))?;
        st.end()
    }
}

/// One JSON line (without line break) for `r`.
///
/// JSON has no NaN or infinities; a non-finite float field (or list entry)
/// is written as the string `"NaN"`, `"inf"` or `"-inf"`, which
/// [`parse_json_line`] reads back, so every record round-trips bit for bit
/// (finite floats round-trip exactly too). A record whose floats are all
/// finite is written exactly as its derived serialisation.
///
/// # Errors
/// [`ExperimentError::Records`] if serialisation fails (it does not).
pub fn json_line(r: &IterationRecord) -> Result<String, ExperimentError> {
    serde_json::to_string(&JsonRecord(r)).map_err(|e| ExperimentError::Records {
        path: PathBuf::from(JSONL_FILE),
        line: 0,
        message: format!("cannot serialise record: {e}"),
    })
}

/// Parses one line written by [`json_line`]. The strings `"NaN"`, `"inf"`
/// and `"-inf"` in float fields are the non-finite values; a `null` in a
/// float field (how files written before this encoding stored any
/// non-finite value) is read as NaN.
///
/// # Errors
/// The JSON or schema error, as text.
pub fn parse_json_line(line: &str) -> Result<IterationRecord, String> {
    let mut value: Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
    let mut scalars: Vec<(&str, f64)> = Vec::new();
    let mut lists: Vec<(&str, usize, f64)> = Vec::new();
    if let Some(map) = value.as_object_mut() {
        for name in F64_FIELDS {
            if let Some(v) = map.get_mut(*name)
                && let Some(x) = special(v)
            {
                scalars.push((name, x));
                *v = Value::from(0.0);
            }
        }
        for name in F64_LIST_FIELDS {
            if let Some(Value::Array(items)) = map.get_mut(*name) {
                for (i, v) in items.iter_mut().enumerate() {
                    if let Some(x) = special(v) {
                        lists.push((name, i, x));
                        *v = Value::from(0.0);
                    }
                }
            }
        }
    }
    let mut r: IterationRecord = serde_json::from_value(value).map_err(|e| e.to_string())?;
    for (name, x) in scalars {
        if let Some(slot) = f64_field(&mut r, name) {
            *slot = x;
        }
    }
    for (name, i, x) in lists {
        if let Some(slot) = f64_list_field(&mut r, name).and_then(|l| l.get_mut(i)) {
            *slot = x;
        }
    }
    Ok(r)
}

/// The non-finite float a JSON value stands for (see [`parse_json_line`]).
fn special(v: &Value) -> Option<f64> {
    match v {
        Value::Null => Some(f64::NAN),
        Value::String(s) => non_finite_value(s),
        _ => None,
    }
}

/// Records read back from a JSON-lines file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadRecords {
    /// The complete records, in file order.
    pub records: Vec<IterationRecord>,
    /// Whether a trailing incomplete line (an interrupted write) was dropped.
    pub dropped_partial_line: bool,
}

/// Reads a JSON-lines records file (see [`parse_json_line`]). A missing
/// file gives no records. A last line without a line break is dropped (a
/// run killed while writing it: records are written line and break
/// together, so a complete line always ends with one); any other line that
/// does not parse is an error naming the file and the line number, never
/// silently dropped.
///
/// # Errors
/// [`ExperimentError::Io`] if the file cannot be read;
/// [`ExperimentError::Records`] for a corrupt line.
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
        match parse_json_line(line) {
            Ok(r) => records.push(r),
            Err(e) => {
                return Err(ExperimentError::Records {
                    path: path.to_path_buf(),
                    line: i + 1,
                    message: format!("corrupt record line: {e}"),
                });
            }
        }
    }
    Ok(ReadRecords {
        records,
        dropped_partial_line: dropped,
    })
}

/// Writes `content` to `path` atomically: a temporary file next to it
/// (unique to this process and call, so concurrent writers such as shards
/// on a shared file system never share one), `fsync`, then rename. Readers
/// see the old or the new content, never a part.
///
/// # Errors
/// [`ExperimentError::Io`] naming the file that could not be written.
pub fn write_atomic(path: &Path, content: &str) -> Result<(), ExperimentError> {
    write_atomic_bytes(path, content.as_bytes())
}

/// As [`write_atomic`], for bytes.
pub(crate) fn write_atomic_bytes(path: &Path, content: &[u8]) -> Result<(), ExperimentError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}-{n}.tmp", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let result = (|| {
        let mut f = File::create(&tmp).map_err(|e| ExperimentError::io(&tmp, e))?;
        f.write_all(content)
            .and_then(|_| f.sync_all())
            .map_err(|e| ExperimentError::io(&tmp, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| ExperimentError::io(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The two files of one set of records: JSON lines and CSV.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordFiles {
    /// The JSON-lines file (the source of truth).
    pub jsonl: PathBuf,
    /// The CSV file.
    pub csv: PathBuf,
}

impl RecordFiles {
    /// `records.jsonl` and `records.csv` in `dir`.
    pub fn in_dir(dir: &Path) -> Self {
        RecordFiles {
            jsonl: dir.join(JSONL_FILE),
            csv: dir.join(CSV_FILE),
        }
    }

    /// `<stem>.jsonl` and `<stem>.csv` in `dir`.
    pub fn named(dir: &Path, stem: &str) -> Self {
        RecordFiles {
            jsonl: dir.join(format!("{stem}.jsonl")),
            csv: dir.join(format!("{stem}.csv")),
        }
    }

    /// Rewrites both files with exactly `records`, in the given order
    /// (atomically, file by file).
    ///
    /// # Errors
    /// [`ExperimentError::Io`].
    pub fn write_all(&self, records: &[IterationRecord]) -> Result<(), ExperimentError> {
        let mut jsonl = String::new();
        let mut csv = csv_header();
        csv.push('\n');
        for r in records {
            jsonl.push_str(&json_line(r)?);
            jsonl.push('\n');
            csv.push_str(&csv_line(r));
            csv.push('\n');
        }
        write_atomic(&self.jsonl, &jsonl)?;
        write_atomic(&self.csv, &csv)
    }
}

/// Rewrites `records.jsonl` and `records.csv` in `dir` with exactly
/// `records`, in the given order (atomically, file by file).
///
/// # Errors
/// [`ExperimentError::Io`].
pub fn write_records(dir: &Path, records: &[IterationRecord]) -> Result<(), ExperimentError> {
    RecordFiles::in_dir(dir).write_all(records)
}

/// Appends records to a [`RecordFiles`] pair (by default `records.jsonl` and
/// `records.csv`), flushing after each one so that an interrupted run loses
/// at most the record being written.
#[derive(Debug)]
pub struct RecordWriter {
    files: RecordFiles,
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
        Self::append_to(&RecordFiles::in_dir(dir))
    }

    /// Opens both of `files` for appending (as [`append`](Self::append)).
    ///
    /// # Errors
    /// [`ExperimentError::Io`].
    pub fn append_to(files: &RecordFiles) -> Result<Self, ExperimentError> {
        let open = |p: &Path| {
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(|e| ExperimentError::io(p, e))
        };
        let jsonl = open(&files.jsonl)?;
        let csv_file = open(&files.csv)?;
        let empty = csv_file
            .metadata()
            .map_err(|e| ExperimentError::io(&files.csv, e))?
            .len()
            == 0;
        let mut csv = BufWriter::new(csv_file);
        if empty {
            writeln!(csv, "{}", csv_header())
                .and_then(|_| csv.flush())
                .map_err(|e| ExperimentError::io(&files.csv, e))?;
        }
        Ok(RecordWriter {
            files: files.clone(),
            jsonl: BufWriter::new(jsonl),
            csv,
        })
    }

    /// Appends one record to both files and flushes them (the JSON line
    /// and its line break in one write).
    ///
    /// # Errors
    /// [`ExperimentError::Io`].
    pub fn write(&mut self, r: &IterationRecord) -> Result<(), ExperimentError> {
        let mut line = json_line(r)?;
        line.push('\n');
        self.jsonl
            .write_all(line.as_bytes())
            .and_then(|_| self.jsonl.flush())
            .map_err(|e| ExperimentError::io(&self.files.jsonl, e))?;
        writeln!(self.csv, "{}", csv_line(r))
            .and_then(|_| self.csv.flush())
            .map_err(|e| ExperimentError::io(&self.files.csv, e))
    }
}

/// Reads the records of the finished (or partial) run in folder `dir`
/// (its `records.jsonl`, see [`read_jsonl`]), for the commands that read a
/// run without training (`--claims`, `--lambda-rule`, `--report`).
///
/// # Errors
/// [`ExperimentError::Io`] naming `records.jsonl` if it is missing or
/// unreadable; [`ExperimentError::Records`] for a corrupt line.
pub fn read_run_folder(dir: &Path) -> Result<ReadRecords, ExperimentError> {
    let jsonl = dir.join(JSONL_FILE);
    if !jsonl.is_file() {
        return Err(ExperimentError::io(
            &jsonl,
            "not found: give a run's output folder (it holds records.jsonl)",
        ));
    }
    read_jsonl(&jsonl)
}
