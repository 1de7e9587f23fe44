//! The sweep runner: every (method, seed) job of an experiment, in parallel,
//! resumable.
//!
//! ## Guarantees
//!
//! * **Determinism.** A job is a deterministic function of (trainer
//!   configuration, method, seed) — `plato-algos` derives every random
//!   stream from the seed — so a parallel run gives the same records as a
//!   serial one (all fields except the `wall_` ones).
//! * **Files.** Records are appended to `<out>/records.jsonl` and
//!   `<out>/records.csv` as they are produced, each line flushed. While a
//!   run is in progress the file order is completion order (records are
//!   tagged with method, seed and iteration, and everything downstream
//!   sorts by that key). When a run completes, both files are rewritten
//!   (atomically) in canonical order: methods in file order, seeds in file
//!   order, iterations ascending. So the files of a finished run are
//!   identical whether it ran in parallel, serially, sharded and merged
//!   ([`crate::shard`]), or was interrupted and resumed, up to the `wall_`
//!   fields.
//! * **Policies.** [`TrainerExecutor`] writes a job's final policy
//!   atomically (temporary file, `fsync`, rename) *before* the job's last
//!   record is appended, so a kill at any point never leaves a job whose
//!   records are complete but whose policy is missing or partial.
//! * **Resume.** With [`RunOptions::resume`], existing records are read
//!   back (a trailing half-written line is dropped), completed jobs are
//!   skipped, and a partially completed job is re-run from its first
//!   iteration (there is no trainer checkpoint) writing only the
//!   iterations that are missing; the re-computed records of the stored
//!   iterations are compared with the stored ones and any difference is
//!   counted in [`RunReport::resume_mismatches`] (it is 0 for a
//!   deterministic trainer). A complete job whose policy is missing or does
//!   not load (a folder written before policies were saved first, or a
//!   file damaged since) is re-run to regenerate it, bit-identical
//!   ([`RunReport::regenerated_jobs`]).
//! * **Progress.** The bar counts planned control steps
//!   ([`iteration_work_steps`]: training flight plus evaluation flights at
//!   their cap), not jobs, and its ETA comes from the rate of those steps;
//!   on resume the steps of skipped jobs count as done (a partial job
//!   restarts from its first iteration, so its steps count as to do).
//! * **Shards.** With [`RunOptions::shard`] only that shard's jobs run, into
//!   the shard's own files in the shared folder; see [`crate::shard`].
//! * **Configuration hash.** `<out>/config_hash.txt` holds
//!   [`Experiment::config_hash`]; resuming into a folder with another hash
//!   is an error ([`ExperimentError::ConfigMismatch`]). The folder also
//!   gets `experiment.toml` (the experiment file) and `resolved.json`
//!   (every method's full trainer configuration).
//! * Without `resume`, the runner's own files in the folder
//!   (`records.*` including shard files, `summary.md`, `*.svg`,
//!   `policies/`, the metadata) are replaced; a shard replaces only its own
//!   files.

use std::collections::{HashMap, HashSet};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plato_algos::IterationRecord;
use plato_policy::GaussianMlp;
use plato_quadrotor::Trainer;
use rayon::prelude::*;

use crate::config::{Arm, Experiment};
use crate::error::ExperimentError;
use crate::records::{self, CSV_FILE, JSONL_FILE, RecordFiles, RecordKey, RecordWriter};
use crate::shard::{self, Shard};

/// File holding the configuration hash.
pub const HASH_FILE: &str = "config_hash.txt";
/// File holding the experiment file.
pub const CONFIG_FILE: &str = "experiment.toml";
/// File holding the resolved trainer configurations.
pub const RESOLVED_FILE: &str = "resolved.json";
/// Folder of the final policies (`<label>-seed<seed>.json`).
pub const POLICY_DIR: &str = "policies";

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    /// Continue from the records in the output folder (default false:
    /// start afresh, replacing them).
    pub resume: bool,
    /// Run jobs in parallel with rayon (default true).
    pub parallel: bool,
    /// Show a progress bar on stderr when it is a terminal (default true).
    pub progress: bool,
    /// Save every job's final policy to `<out>/policies/` (default true).
    pub save_policies: bool,
    /// Run only this shard's jobs, into the shard's own records files
    /// (default `None`: every job; see [`crate::shard`]).
    pub shard: Option<Shard>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            resume: false,
            parallel: true,
            progress: true,
            save_policies: true,
            shard: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The output folder.
    pub output: PathBuf,
    /// All records of the experiment, in canonical order (methods, seeds,
    /// iterations).
    pub records: Vec<IterationRecord>,
    /// Records read back from the folder (resume).
    pub reused: usize,
    /// Records computed and written in this run.
    pub computed: usize,
    /// Jobs skipped because all their iterations were stored.
    pub skipped_jobs: usize,
    /// Re-computed iterations of partially stored jobs whose record
    /// differed from the stored one (0 for a deterministic trainer).
    pub resume_mismatches: usize,
    /// Jobs whose records were all stored but whose side files (the saved
    /// policy) were missing or unreadable, re-run to regenerate them.
    pub regenerated_jobs: usize,
    /// Whether a trailing incomplete line was dropped from the stored records.
    pub dropped_partial_line: bool,
    /// Planned work of this run's jobs (all of them, or the shard's), in
    /// control steps: see [`iteration_work_steps`].
    pub work_total_steps: u64,
    /// Part of [`work_total_steps`](Self::work_total_steps) already done when
    /// the run started (jobs skipped on resume).
    pub work_done_at_start_steps: u64,
    /// Wall-clock time of the run (s).
    pub wall_time_s: f64,
}

/// One training run: a method (arm) and a seed.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    /// Index of the arm in the experiment.
    pub arm_index: usize,
    /// The method and its trainer configuration.
    pub arm: &'a Arm,
    /// The seed.
    pub seed: u64,
    /// Iterations to run.
    pub iterations: usize,
}

/// Receives the records of a job as they are produced.
pub type RecordSink<'s> = dyn FnMut(IterationRecord) -> Result<(), ExperimentError> + 's;

/// Runs jobs. [`TrainerExecutor`] is the real one; tests may substitute
/// cheaper deterministic executors.
pub trait JobExecutor: Sync {
    /// Runs `job`'s iterations in order, passing each record (with `method`
    /// set to the arm's label) to `sink`. `output` is the experiment's
    /// output folder (for side files such as policies).
    ///
    /// # Errors
    /// Any error of the trainer or of `sink`.
    fn run_job(
        &self,
        job: &Job<'_>,
        output: &Path,
        sink: &mut RecordSink<'_>,
    ) -> Result<(), ExperimentError>;

    /// Whether the side files of a job whose records are all stored are
    /// complete (for [`TrainerExecutor`]: its saved policy exists and
    /// loads). A job for which this is false is re-run on resume, writing
    /// no records (they are stored) but its side files. Default: true.
    fn job_outputs_complete(&self, _job: &Job<'_>, _output: &Path) -> bool {
        true
    }
}

/// Runs a job with [`plato_quadrotor::Trainer`], iteration by iteration; saves
/// the final policy to `<out>/policies/<label>-seed<seed>.json` if
/// `save_policies`.
#[derive(Debug, Clone, Copy, Default)]
pub struct TrainerExecutor {
    /// Whether to save the final policy.
    pub save_policies: bool,
}

/// A file-name-safe version of a label.
pub fn file_stem(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '=') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Path of the saved final policy of `label` and `seed`.
pub fn policy_path(output: &Path, label: &str, seed: u64) -> PathBuf {
    output
        .join(POLICY_DIR)
        .join(format!("{}-seed{seed}.json", file_stem(label)))
}

impl JobExecutor for TrainerExecutor {
    fn run_job(
        &self,
        job: &Job<'_>,
        output: &Path,
        sink: &mut RecordSink<'_>,
    ) -> Result<(), ExperimentError> {
        let fail = |e: plato_algos::AlgoError| ExperimentError::Job {
            label: job.arm.label.clone(),
            seed: job.seed,
            source: Box::new(e),
        };
        let mut trainer =
            Trainer::new(job.arm.trainer.clone(), job.arm.method, job.seed).map_err(fail)?;
        for i in 0..job.iterations {
            let mut r = trainer.run_iteration(&mut ()).map_err(fail)?;
            r.method = job.arm.label.clone();
            // The policy goes to disk before the job's last record: once
            // that record is stored (and resume skips the job) the policy
            // is complete.
            if self.save_policies && i + 1 == job.iterations {
                let path = policy_path(output, &job.arm.label, job.seed);
                if let Some(dir) = path.parent() {
                    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
                }
                records::write_atomic(&path, &trainer.policy().to_json())?;
            }
            sink(r)?;
        }
        Ok(())
    }

    fn job_outputs_complete(&self, job: &Job<'_>, output: &Path) -> bool {
        !self.save_policies
            || GaussianMlp::<4>::load(policy_path(output, &job.arm.label, job.seed)).is_ok()
    }
}

/// Planned work of one training iteration of `arm`, in control steps: the
/// training flight (`flight_time_s / dt`) plus the evaluation flights at
/// their cap (`flights × max_flight_time_s / dt`; flights that crash end
/// sooner, so this is an upper bound). The progress bar counts these.
pub fn iteration_work_steps(arm: &Arm) -> u64 {
    let t = &arm.trainer;
    let dt = t.quadrotor.dt;
    let steps = |s: f64| {
        if dt > 0.0 && (s / dt).is_finite() {
            ((s / dt).round() as u64).max(1)
        } else {
            1
        }
    };
    steps(t.flight_time_s) + t.evaluation.flights as u64 * steps(t.evaluation.max_flight_time_s)
}

/// Whether two records agree in every field except the `wall_` ones, bit
/// for bit (as their [`records::json_line`]s: a NaN equals a NaN).
pub fn same_result(a: &IterationRecord, b: &IterationRecord) -> bool {
    let (mut a, mut b) = (a.clone(), b.clone());
    a.clear_wall_times();
    b.clear_wall_times();
    match (records::json_line(&a), records::json_line(&b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Sorts records canonically for `experiment`: methods in file order, seeds
/// in file order, iterations ascending; records of unknown methods or seeds
/// go last, by key.
pub fn sort_canonical(experiment: &Experiment, records: &mut [IterationRecord]) {
    let arm_pos: HashMap<&str, usize> = experiment
        .arms
        .iter()
        .enumerate()
        .map(|(i, a)| (a.label.as_str(), i))
        .collect();
    let seed_pos: HashMap<u64, usize> = experiment
        .seeds
        .iter()
        .enumerate()
        .map(|(i, s)| (*s, i))
        .collect();
    records.sort_by(|a, b| {
        let ka = (
            arm_pos
                .get(a.method.as_str())
                .copied()
                .unwrap_or(usize::MAX),
            seed_pos.get(&a.seed).copied().unwrap_or(usize::MAX),
            RecordKey::of(a),
        );
        let kb = (
            arm_pos
                .get(b.method.as_str())
                .copied()
                .unwrap_or(usize::MAX),
            seed_pos.get(&b.seed).copied().unwrap_or(usize::MAX),
            RecordKey::of(b),
        );
        ka.cmp(&kb)
    });
}

/// Removes the runner's own files from `dir` (a fresh start).
fn clear_outputs(dir: &Path) -> Result<(), ExperimentError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(ExperimentError::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| ExperimentError::io(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().to_string();
        let ours = matches!(
            name.as_str(),
            JSONL_FILE | CSV_FILE | HASH_FILE | CONFIG_FILE | RESOLVED_FILE | "summary.md"
        ) || name.ends_with(".svg")
            || name.ends_with(".tmp")
            || shard::is_shard_file(&name);
        if ours && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| ExperimentError::io(&path, e))?;
        } else if name == POLICY_DIR && path.is_dir() {
            std::fs::remove_dir_all(&path).map_err(|e| ExperimentError::io(&path, e))?;
        }
    }
    Ok(())
}

/// Removes one shard's own files from `dir`: its records, its hash and its
/// jobs' policies (a fresh start of that shard; other shards' files stay).
fn clear_shard_outputs(
    experiment: &Experiment,
    dir: &Path,
    shard: Shard,
) -> Result<(), ExperimentError> {
    let files = shard.record_files(dir);
    let mut paths = vec![files.jsonl, files.csv, shard.hash_file(dir)];
    for (j, (arm, seed)) in canonical_jobs(experiment).enumerate() {
        if shard.owns(j) {
            paths.push(policy_path(dir, &arm.label, seed));
        }
    }
    for p in paths {
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(ExperimentError::io(&p, e)),
        }
    }
    Ok(())
}

/// The (arm, seed) jobs of `experiment` in canonical order (methods in file
/// order, then seeds in file order): job numbers for [`Shard::owns`].
pub fn canonical_jobs(experiment: &Experiment) -> impl Iterator<Item = (&Arm, u64)> + '_ {
    experiment
        .arms
        .iter()
        .flat_map(move |a| experiment.seeds.iter().map(move |s| (a, *s)))
}

/// Writes the metadata files (hash, experiment file, resolved configs).
fn write_metadata(experiment: &Experiment, dir: &Path) -> Result<(), ExperimentError> {
    records::write_atomic(
        &dir.join(HASH_FILE),
        &format!("{}\n", experiment.config_hash()),
    )?;
    let toml = experiment.config.to_toml_string()?;
    records::write_atomic(&dir.join(CONFIG_FILE), &toml)?;
    let resolved = serde_json::to_string_pretty(&experiment.arms).map_err(|e| {
        ExperimentError::io(&dir.join(RESOLVED_FILE), format!("cannot serialise: {e}"))
    })?;
    records::write_atomic(&dir.join(RESOLVED_FILE), &resolved)
}

/// A progress bar over `total` control steps of work (see
/// [`iteration_work_steps`]), hidden unless wanted and stderr is a terminal.
fn progress_bar(total: u64, wanted: bool, name: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if !(wanted && std::io::stderr().is_terminal()) {
        pb.set_draw_target(ProgressDrawTarget::hidden());
        return pb;
    }
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} [{elapsed_precise}] {bar:30} {percent}% of {human_len} control steps (eta {eta}) {msg}",
    ) {
        pb.set_style(style);
    }
    pb.set_prefix(name.to_string());
    pb
}

/// Runs every job of `experiment` with the [`TrainerExecutor`].
///
/// # Errors
/// As [`run_with`].
pub fn run(experiment: &Experiment, options: &RunOptions) -> Result<RunReport, ExperimentError> {
    run_with(
        experiment,
        options,
        &TrainerExecutor {
            save_policies: options.save_policies,
        },
    )
}

/// Runs every job of `experiment` with `executor` (see the [module
/// documentation](self) for the guarantees).
///
/// # Errors
/// [`ExperimentError::ConfigMismatch`] when resuming into a folder of
/// another configuration; [`ExperimentError::Io`] / [`ExperimentError::Records`]
/// for file problems; [`ExperimentError::Shard`] for a shard started in a
/// folder of another configuration; the first job error (after the other
/// jobs finished).
pub fn run_with(
    experiment: &Experiment,
    options: &RunOptions,
    executor: &dyn JobExecutor,
) -> Result<RunReport, ExperimentError> {
    let started = Instant::now();
    let dir = experiment.output.as_path();
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let current = experiment.config_hash();
    let files = match options.shard {
        Some(s) => s.record_files(dir),
        None => RecordFiles::in_dir(dir),
    };
    let mismatch = |stored: String| ExperimentError::ConfigMismatch {
        folder: dir.to_path_buf(),
        stored,
        current: current.clone(),
    };
    let mut stored: Vec<IterationRecord> = Vec::new();
    let mut dropped = false;
    if options.resume {
        let read = records::read_jsonl(&files.jsonl)?;
        let mut hashes = vec![dir.join(HASH_FILE)];
        hashes.extend(options.shard.map(|s| s.hash_file(dir)));
        for hash_path in &hashes {
            match shard::read_hash(hash_path)? {
                Some(h) if h != current => return Err(mismatch(h)),
                None if !read.records.is_empty() => {
                    return Err(mismatch(format!(
                        "none (records without {})",
                        hash_path.display()
                    )));
                }
                _ => {}
            }
        }
        dropped = read.dropped_partial_line;
        // Keep the records of this run's jobs, first occurrence only.
        let mine: HashSet<(&str, u64)> = canonical_jobs(experiment)
            .enumerate()
            .filter(|(j, _)| options.shard.is_none_or(|s| s.owns(*j)))
            .map(|(_, (a, seed))| (a.label.as_str(), seed))
            .collect();
        let mut seen = HashSet::new();
        for r in read.records {
            if mine.contains(&(r.method.as_str(), r.seed))
                && r.iteration < experiment.iterations()
                && seen.insert(RecordKey::of(&r))
            {
                stored.push(r);
            }
        }
        // Normalise the files (drops a half-written line, rebuilds the CSV).
        files.write_all(&stored)?;
    } else if let Some(s) = options.shard {
        // Never clear a shared folder: other shards may be writing in it.
        if let Some(h) = shard::read_hash(&dir.join(HASH_FILE))?
            && h != current
        {
            return Err(ExperimentError::Shard {
                folder: dir.to_path_buf(),
                message: format!(
                    "holds results of another configuration (hash {h}, this configuration \
                     {current}); a shard never clears a shared folder: delete the folder or \
                     choose another --out"
                ),
            });
        }
        clear_shard_outputs(experiment, dir, s)?;
        files.write_all(&[])?;
    } else {
        clear_outputs(dir)?;
        files.write_all(&[])?;
    }
    write_metadata(experiment, dir)?;
    if let Some(s) = options.shard {
        records::write_atomic(&s.hash_file(dir), &format!("{current}\n"))?;
    }

    let by_key: HashMap<RecordKey, &IterationRecord> =
        stored.iter().map(|r| (RecordKey::of(r), r)).collect();
    let iterations = experiment.iterations();
    let mut jobs = Vec::new();
    let (mut skipped_jobs, mut regenerated_jobs) = (0, 0);
    let (mut work_total, mut work_done) = (0u64, 0u64);
    for (j, (arm, seed)) in canonical_jobs(experiment).enumerate() {
        if options.shard.is_some_and(|s| !s.owns(j)) {
            continue;
        }
        let arm_index = experiment.arms.iter().position(|a| a.label == arm.label);
        let job = Job {
            arm_index: arm_index.unwrap_or(0),
            arm,
            seed,
            iterations,
        };
        let job_work = iterations as u64 * iteration_work_steps(arm);
        work_total += job_work;
        let done = (0..iterations)
            .filter(|&i| {
                by_key.contains_key(&RecordKey {
                    method: arm.label.clone(),
                    seed,
                    iteration: i,
                })
            })
            .count();
        if done < iterations {
            jobs.push(job);
        } else if executor.job_outputs_complete(&job, dir) {
            skipped_jobs += 1;
            work_done += job_work;
        } else {
            // Records complete, policy lost (a kill): re-run to rewrite it.
            regenerated_jobs += 1;
            jobs.push(job);
        }
    }

    let writer = Mutex::new(RecordWriter::append_to(&files)?);
    let new_records: Mutex<Vec<IterationRecord>> = Mutex::new(Vec::new());
    let mismatches = Mutex::new(0usize);
    let prefix = match options.shard {
        Some(s) => format!("{} [shard {s}]", experiment.config.name),
        None => experiment.config.name.clone(),
    };
    let pb = progress_bar(work_total, options.progress, &prefix);
    pb.set_position(work_done);
    pb.reset_eta();

    let run_one = |job: &Job<'_>| -> Result<(), ExperimentError> {
        let work = iteration_work_steps(job.arm);
        let mut sink = |r: IterationRecord| -> Result<(), ExperimentError> {
            pb.inc(work);
            let key = RecordKey::of(&r);
            if let Some(old) = by_key.get(&key) {
                if !same_result(old, &r) {
                    *mismatches.lock().unwrap_or_else(|p| p.into_inner()) += 1;
                }
                return Ok(());
            }
            pb.set_message(format!(
                "{} seed {} it {}: MTTF {:.1} s, crashes {}",
                r.method, r.seed, r.iteration, r.mttf_s, r.training_crashes
            ));
            writer.lock().unwrap_or_else(|p| p.into_inner()).write(&r)?;
            new_records
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(r);
            Ok(())
        };
        executor.run_job(job, dir, &mut sink)
    };
    let results: Vec<Result<(), ExperimentError>> = if options.parallel {
        jobs.par_iter().map(run_one).collect()
    } else {
        jobs.iter().map(run_one).collect()
    };
    pb.finish_and_clear();
    drop(writer);
    let new_records = new_records.into_inner().unwrap_or_else(|p| p.into_inner());
    let computed = new_records.len();
    let reused = stored.len();
    let mut all = stored;
    all.extend(new_records);
    sort_canonical(experiment, &mut all);
    // Canonical order on disk, whatever happened (even after a job error).
    files.write_all(&all)?;
    if let Some(err) = results.into_iter().find_map(Result::err) {
        return Err(err);
    }
    Ok(RunReport {
        output: dir.to_path_buf(),
        records: all,
        reused,
        computed,
        skipped_jobs,
        regenerated_jobs,
        resume_mismatches: mismatches.into_inner().unwrap_or_else(|p| p.into_inner()),
        dropped_partial_line: dropped,
        work_total_steps: work_total,
        work_done_at_start_steps: work_done,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}
