//! Sharded sweeps: one experiment's (method, seed) jobs split over several
//! machines (a cluster job array) writing into one shared output folder,
//! then merged.
//!
//! ## Which jobs a shard runs
//!
//! The jobs in canonical order — methods in file order, and for each
//! method its seeds in file order — are numbered from 0; shard `K/N` runs
//! the jobs whose number is `K` modulo `N` (round-robin). Consecutive jobs
//! go to different shards, so every shard gets a mix of methods and seeds
//! (jobs of one experiment cost about the same: same flights, same
//! evaluation) and shard sizes differ by at most one job. The split is a
//! pure function of the experiment and `K/N`: every machine agrees on it
//! without talking to the others. A shard may have no job (more shards
//! than jobs); it then writes empty files.
//!
//! ## Files
//!
//! Shards never write the same file with different content:
//!
//! * `records.shard-K-of-N.jsonl` / `.csv`: the shard's records (appended
//!   as produced, canonical order when the shard completes, as
//!   `records.jsonl` of an unsharded run).
//! * `config_hash.shard-K-of-N.txt`: the configuration hash the shard ran
//!   with (checked by [`merge`]).
//! * `policies/<label>-seed<seed>.json`: one per job, so per shard.
//! * `config_hash.txt`, `experiment.toml`, `resolved.json`: identical for
//!   every shard of one configuration; each shard writes them atomically
//!   (unique temporary file, rename), so concurrent writers are harmless.
//!   A shard started in a folder whose `config_hash.txt` is of another
//!   configuration stops with [`ExperimentError::Shard`] (a shard never
//!   clears a shared folder: other shards may be writing in it).
//!
//! A shard writes no summary or plots: [`merge`] (`--merge`) checks that
//! every job is present exactly once with the same configuration hash, and
//! writes `records.jsonl` and `records.csv` exactly as an unsharded run
//! would (canonical order); the command line then writes `summary.md` and
//! the plots from them. Shard files are kept (merging is repeatable).
//!
//! ## Resume
//!
//! `--resume --shard K/N` resumes that shard from its own records file,
//! like an unsharded resume (see [`crate::runner`]).
//!
//! ## Slurm
//!
//! Without an explicit shard, [`Shard::from_env`] reads a Slurm job
//! array's `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT` (both must
//! be set): `K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN` (`MIN` 0 if
//! unset, so `--array=1-8` works as well as `--array=0-7`), `N =
//! SLURM_ARRAY_TASK_COUNT`. Arrays must be contiguous (no `:step`, no
//! gaps), or `K` may reach `N`, which is refused naming the variables.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use plato_algos::IterationRecord;

use crate::config::Experiment;
use crate::error::ExperimentError;
use crate::records::{self, RecordFiles, RecordKey};
use crate::runner::{HASH_FILE, RunReport, sort_canonical};

/// Largest shard count.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count`: runs jobs `j` with `j % count == index`.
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
    /// returns (see the [module documentation](self)); `None` unless both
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

/// Whether `name` is a file of some shard (records or hash).
pub(crate) fn is_shard_file(name: &str) -> bool {
    name.starts_with("records.shard-") || name.starts_with("config_hash.shard-")
}

/// Reads a hash file (`None` if absent).
pub(crate) fn read_hash(path: &Path) -> Result<Option<String>, ExperimentError> {
    match std::fs::read_to_string(path) {
        Ok(h) => Ok(Some(h.trim().to_string())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ExperimentError::io(path, e)),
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

/// Merges the shard records files in `experiment`'s output folder into
/// `records.jsonl` and `records.csv`, in canonical order: the same files
/// an unsharded run writes (see the [module documentation](self)).
///
/// Checks that all shard files have one shard count `N`, that the folder's
/// and every shard's configuration hash is `experiment`'s, that every
/// record belongs to the experiment, and that every job has all its
/// iterations in exactly one shard file.
///
/// # Errors
/// [`ExperimentError::Shard`] naming what is wrong (missing shard files,
/// mixed shard counts, jobs in two shards, missing or incomplete jobs
/// listed as `(method, seed)`); [`ExperimentError::ConfigMismatch`] for
/// another configuration's hash; [`ExperimentError::Io`] /
/// [`ExperimentError::Records`] for file problems.
pub fn merge(experiment: &Experiment) -> Result<RunReport, ExperimentError> {
    let started = Instant::now();
    let dir = experiment.output.as_path();
    let fail = |message: String| ExperimentError::Shard {
        folder: dir.to_path_buf(),
        message,
    };
    let shards = shards_in(dir)?;
    if shards.is_empty() {
        return Err(fail(
            "no shard records (records.shard-K-of-N.jsonl) to merge: run the shards \
             first (--shard K/N or a Slurm array)"
                .into(),
        ));
    }
    let counts: BTreeSet<usize> = shards.iter().map(|s| s.count).collect();
    if counts.len() > 1 {
        return Err(fail(format!(
            "shard files of different shard counts N = {:?}: remove the stale ones",
            counts
        )));
    }
    let count = shards[0].count;
    let current = experiment.config_hash();
    let mismatch = |stored: String| ExperimentError::ConfigMismatch {
        folder: dir.to_path_buf(),
        stored,
        current: current.clone(),
    };
    match read_hash(&dir.join(HASH_FILE))? {
        Some(h) if h == current => {}
        Some(h) => return Err(mismatch(h)),
        None => return Err(mismatch(format!("none ({HASH_FILE} is missing)"))),
    }
    let iterations = experiment.iterations();
    let arm_of: HashMap<&str, usize> = experiment
        .arms
        .iter()
        .enumerate()
        .map(|(i, a)| (a.label.as_str(), i))
        .collect();
    let seeds: BTreeSet<u64> = experiment.seeds.iter().copied().collect();
    let mut owner: BTreeMap<(usize, u64), Shard> = BTreeMap::new();
    let mut all: Vec<IterationRecord> = Vec::new();
    let mut seen: BTreeSet<RecordKey> = BTreeSet::new();
    let mut dropped = false;
    for shard in &shards {
        let hash_path = shard.hash_file(dir);
        match read_hash(&hash_path)? {
            Some(h) if h == current => {}
            Some(h) => {
                return Err(fail(format!(
                    "shard {shard} ran with configuration hash {h}, this configuration is {current}"
                )));
            }
            None => {
                return Err(fail(format!(
                    "shard {shard}: {} is missing",
                    hash_path.display()
                )));
            }
        }
        let files = shard.record_files(dir);
        let read = records::read_jsonl(&files.jsonl)?;
        dropped |= read.dropped_partial_line;
        for r in read.records {
            let Some(&arm) = arm_of.get(r.method.as_str()) else {
                return Err(fail(format!(
                    "{}: record of unknown method {:?}",
                    files.jsonl.display(),
                    r.method
                )));
            };
            if !seeds.contains(&r.seed) || r.iteration >= iterations {
                return Err(fail(format!(
                    "{}: record ({}, seed {}, iteration {}) is not of this experiment",
                    files.jsonl.display(),
                    r.method,
                    r.seed,
                    r.iteration
                )));
            }
            match owner.get(&(arm, r.seed)) {
                Some(o) if o != shard => {
                    return Err(fail(format!(
                        "job ({}, seed {}) is in shards {o} and {shard}: each job must be in \
                         exactly one shard file",
                        r.method, r.seed
                    )));
                }
                _ => {
                    owner.insert((arm, r.seed), *shard);
                }
            }
            // First occurrence wins, as on resume.
            if seen.insert(RecordKey::of(&r)) {
                all.push(r);
            }
        }
    }
    let mut missing = Vec::new();
    for arm in &experiment.arms {
        for &seed in &experiment.seeds {
            let have = (0..iterations)
                .filter(|&i| {
                    seen.contains(&RecordKey {
                        method: arm.label.clone(),
                        seed,
                        iteration: i,
                    })
                })
                .count();
            if have < iterations {
                missing.push(if have == 0 {
                    format!("({}, {seed})", arm.label)
                } else {
                    format!(
                        "({}, {seed}) [{have} of {iterations} iterations]",
                        arm.label
                    )
                });
            }
        }
    }
    if !missing.is_empty() {
        let present: BTreeSet<usize> = shards.iter().map(|s| s.index).collect();
        let absent: Vec<String> = (0..count)
            .filter(|k| !present.contains(k))
            .map(|k| format!("{k}/{count}"))
            .collect();
        let absent = if absent.is_empty() {
            String::new()
        } else {
            format!("; shards without a records file: {}", absent.join(", "))
        };
        return Err(fail(format!(
            "{} of {} jobs missing or incomplete (method, seed): {}{absent}; run or resume \
             their shards (--resume --shard K/{count}), then merge again",
            missing.len(),
            experiment.job_count(),
            missing.join(", ")
        )));
    }
    sort_canonical(experiment, &mut all);
    RecordFiles::in_dir(dir).write_all(&all)?;
    Ok(RunReport {
        output: dir.to_path_buf(),
        reused: all.len(),
        records: all,
        computed: 0,
        skipped_jobs: experiment.job_count(),
        regenerated_jobs: 0,
        resume_mismatches: 0,
        dropped_partial_line: dropped,
        work_total_steps: 0,
        work_done_at_start_steps: 0,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}
