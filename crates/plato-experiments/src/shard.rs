//! Shards of a sweep: which jobs shard `K/N` runs, its file names, and the
//! shard of a Slurm array task. Documented on [`Shard`].

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::ExperimentError;
use crate::records::RecordFiles;

/// Largest shard count.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count` of a sweep: one experiment's (method, seed)
/// jobs split over several machines (a cluster job array) writing into one
/// shared output folder, then merged ([`merge`](crate::merge)).
///
/// ## Which jobs a shard runs
///
/// The jobs in canonical order — methods in file order, and for each
/// method its seeds in file order — are numbered from 0; shard `K/N` runs
/// the jobs whose number is `K` modulo `N` (round-robin). Consecutive jobs
/// go to different shards, so every shard gets a mix of methods and seeds
/// (jobs of one experiment cost about the same: same flights, same
/// evaluation) and shard sizes differ by at most one job. The split is a
/// pure function of the experiment and `K/N`: every machine agrees on it
/// without talking to the others. A shard may have no job (more shards
/// than jobs); it then writes empty files.
///
/// ## Files
///
/// Shards never write the same file with different content:
///
/// * `records.shard-K-of-N.jsonl` / `.csv`: the shard's records (appended
///   as produced, canonical order when the shard completes, as
///   `records.jsonl` of an unsharded run).
/// * `config_hash.shard-K-of-N.txt`: the configuration hash the shard ran
///   with (checked by [`merge`](crate::merge)).
/// * `policies/<label>-seed<seed>.json`: one per job, so per shard.
/// * `config_hash.txt`, `experiment.toml`, `resolved.json`: identical for
///   every shard of one configuration; each shard writes them atomically
///   (unique temporary file, rename), so concurrent writers are harmless.
///   A shard started in a folder whose `config_hash.txt` is of another
///   configuration stops with [`ExperimentError::Shard`] (a shard never
///   clears a shared folder: other shards may be writing in it).
///
/// A shard writes no summary or plots: [`merge`](crate::merge) (`--merge`) checks that
/// every job is present exactly once with the same configuration hash, and
/// writes `records.jsonl` and `records.csv` exactly as an unsharded run
/// would (canonical order); the command line then writes `summary.md` and
/// the plots from them. Shard files are kept (merging is repeatable).
///
/// ## Resume
///
/// `--resume --shard K/N` resumes that shard from its own records file,
/// like an unsharded resume (see [`run_with`](crate::run_with)).
///
/// ## Slurm
///
/// Without an explicit shard, [`Shard::from_env`] reads a Slurm job
/// array's `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT` (both must
/// be set): `K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN` (`MIN` 0 if
/// unset, so `--array=1-8` works as well as `--array=0-7`), `N =
/// SLURM_ARRAY_TASK_COUNT`. Arrays must be contiguous (no `:step`, no
/// gaps), or `K` may reach `N`, which is refused naming the variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    /// `K`, in `0..count`.
    pub index: usize,
    /// `N`, in `1..=1000000`.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Shard `index` of `count`. `what` names the source in errors (a flag
    /// or environment variables).
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] unless `1 <= count <= 1000000` and
    /// `index < count`.
    pub fn new(index: usize, count: usize, what: &str) -> Result<Self, ExperimentError> {
        if !(1..=MAX_SHARDS).contains(&count) {
            return Err(ExperimentError::Usage(format!(
                "{what}: shard count N = {count}: expected an integer in 1..={MAX_SHARDS}"
            )));
        }
        if index >= count {
            return Err(ExperimentError::Usage(format!(
                "{what}: shard index K = {index} with N = {count}: expected K in 0..={} (K counts from 0)",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    /// Parses `K/N` (the `--shard` flag's value).
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] naming `--shard` for anything else.
    pub fn parse(text: &str) -> Result<Self, ExperimentError> {
        let bad = || {
            ExperimentError::Usage(format!(
                "--shard {text}: expected K/N with integers 0 <= K < N, e.g. --shard 0/4"
            ))
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        Self::new(k, n, &format!("--shard {text}"))
    }

    /// The shard of a Slurm job array task from the variables `lookup`
    /// returns (see the [type documentation](Shard), "Slurm"); `None` unless both
    /// `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT` are set.
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] naming the variables if one is not an
    /// integer or the shard is out of range.
    pub fn from_slurm(
        lookup: impl Fn(&str) -> Option<String>,
    ) -> Result<Option<Self>, ExperimentError> {
        let (Some(id), Some(count)) = (
            lookup("SLURM_ARRAY_TASK_ID"),
            lookup("SLURM_ARRAY_TASK_COUNT"),
        ) else {
            return Ok(None);
        };
        let int = |name: &str, v: &str| -> Result<usize, ExperimentError> {
            v.trim().parse().map_err(|_| {
                ExperimentError::Usage(format!(
                    "{name}={v}: expected a non-negative integer (or pass --shard K/N)"
                ))
            })
        };
        let id_n = int("SLURM_ARRAY_TASK_ID", &id)?;
        let count_n = int("SLURM_ARRAY_TASK_COUNT", &count)?;
        let min = lookup("SLURM_ARRAY_TASK_MIN");
        let min_n = match &min {
            Some(m) => int("SLURM_ARRAY_TASK_MIN", m)?,
            None => 0,
        };
        let what = format!(
            "SLURM_ARRAY_TASK_ID={id}, SLURM_ARRAY_TASK_COUNT={count}, SLURM_ARRAY_TASK_MIN={} \
             (K = ID - MIN, N = COUNT; the array must be contiguous, e.g. --array=0-{})",
            min.as_deref().unwrap_or("unset"),
            count_n.max(1) - 1
        );
        let index = id_n.checked_sub(min_n).ok_or_else(|| {
            ExperimentError::Usage(format!("{what}: task id below the array's minimum"))
        })?;
        Self::new(index, count_n, &what).map(Some)
    }

    /// [`from_slurm`](Self::from_slurm) with the process environment.
    ///
    /// # Errors
    /// As [`from_slurm`](Self::from_slurm).
    pub fn from_env() -> Result<Option<Self>, ExperimentError> {
        Self::from_slurm(|k| std::env::var(k).ok())
    }

    /// Whether job number `job` (canonical order) is this shard's.
    pub fn owns(&self, job: usize) -> bool {
        job % self.count == self.index
    }

    /// `shard-K-of-N`, the tag in the shard's file names.
    pub fn tag(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }

    /// The shard's records files, `records.shard-K-of-N.{jsonl,csv}`.
    pub fn record_files(&self, dir: &Path) -> RecordFiles {
        RecordFiles::named(dir, &format!("records.{}", self.tag()))
    }

    /// The shard's hash file, `config_hash.shard-K-of-N.txt`.
    pub fn hash_file(&self, dir: &Path) -> PathBuf {
        dir.join(format!("config_hash.{}.txt", self.tag()))
    }

    /// The shard whose records file is called `name`, if it is one.
    pub fn from_records_name(name: &str) -> Option<Self> {
        let rest = name
            .strip_prefix("records.shard-")?
            .strip_suffix(".jsonl")?;
        let (k, n) = rest.split_once("-of-")?;
        let s = Shard {
            index: k.parse().ok()?,
            count: n.parse().ok()?,
        };
        (s.count >= 1 && s.index < s.count).then_some(s)
    }
}

/// The shards whose records files are in `dir`, sorted.
///
/// # Errors
/// [`ExperimentError::Io`] if the folder cannot be listed.
pub fn shards_in(dir: &Path) -> Result<Vec<Shard>, ExperimentError> {
    let entries = std::fs::read_dir(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| ExperimentError::io(dir, e))?;
        if let Some(s) = Shard::from_records_name(&entry.file_name().to_string_lossy()) {
            out.push(s);
        }
    }
    out.sort();
    Ok(out)
}
