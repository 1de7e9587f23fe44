//! The sweep runner: every (method, seed) job of an experiment, in parallel,
//! resumable, in phases (lock the folder, prepare it, plan the jobs, run
//! them, write the canonical files). The guarantees are documented on
//! [`run_with`].

use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::ProgressBar;
use plato_algos::IterationRecord;
use rayon::prelude::*;

use crate::config::Experiment;
use crate::error::ExperimentError;
use crate::executor::{Job, JobExecutor, TrainerExecutor, iteration_work_steps};
use crate::layout::{
    CONFIG_FILE, HASH_FILE, POLICY_DIR, RESOLVED_FILE, canonical_jobs, config_mismatch,
    is_shard_file, policy_path, read_hash, sort_canonical,
};
use crate::lock::{lock_exclusive, lock_shard};
use crate::progress::progress_bar;
use crate::records::{self, CSV_FILE, JSONL_FILE, RecordFiles, RecordKey, RecordWriter};
use crate::run_report::RunReport;
use crate::shard::Shard;

/// How to run. Not exhaustive (new options may come): start from
/// [`RunOptions::default`] and set fields, e.g.
/// `let mut o = RunOptions::default(); o.resume = true;`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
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
    /// (default `None`: every job; see [`Shard`]).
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

/// Whether two records agree in every field except the `wall_` ones, bit
/// for bit (as their [`json_line`](crate::json_line)s: a NaN equals a NaN).
pub fn same_result(a: &IterationRecord, b: &IterationRecord) -> bool {
    let (mut a, mut b) = (a.clone(), b.clone());
    a.clear_wall_times();
    b.clear_wall_times();
    match (records::json_line(&a), records::json_line(&b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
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

/// Runs every job of `experiment` with `executor`.
///
/// ## Guarantees
///
/// * **Determinism.** A job is a deterministic function of (trainer
///   configuration, method, seed) — `plato-algos` derives every random
///   stream from the seed — so a parallel run gives the same records as a
///   serial one (all fields except the `wall_` ones).
/// * **Files.** Records are appended to `<out>/records.jsonl` and
///   `<out>/records.csv` as they are produced, each line flushed. While a
///   run is in progress the file order is completion order (records are
///   tagged with method, seed and iteration, and everything downstream
///   sorts by that key). When a run completes, both files are rewritten
///   (atomically) in canonical order: methods in file order, seeds in file
///   order, iterations ascending ([`sort_canonical`]). So the files of a
///   finished run are identical whether it ran in parallel, serially,
///   sharded and merged ([`Shard`], [`merge`](crate::merge)), or was
///   interrupted and resumed, up to the `wall_` fields.
/// * **Policies.** [`TrainerExecutor`] writes a job's final policy
///   atomically (temporary file, `fsync`, rename) *before* the job's last
///   record is appended, so a kill at any point never leaves a job whose
///   records are complete but whose policy is missing or partial.
/// * **Resume.** With [`RunOptions::resume`], existing records are read
///   back (a trailing half-written line is dropped), completed jobs are
///   skipped, and a partially completed job is re-run from its first
///   iteration (there is no trainer checkpoint) writing only the
///   iterations that are missing; the re-computed records of the stored
///   iterations are compared with the stored ones and any difference is
///   counted in [`RunReport::resume_mismatches`] (it is 0 for a
///   deterministic trainer). A complete job whose policy is missing or does
///   not load (a folder written before policies were saved first, or a
///   file damaged since) is re-run to regenerate it, bit-identical
///   ([`RunReport::regenerated_jobs`]).
/// * **Progress.** The bar counts planned control steps
///   ([`iteration_work_steps`]: training flight plus evaluation flights at
///   their cap), not jobs, and its ETA comes from the rate of those steps;
///   on resume the steps of skipped jobs count as done (a partial job
///   restarts from its first iteration, so its steps count as to do).
/// * **Shards.** With [`RunOptions::shard`] only that shard's jobs run, into
///   the shard's own files in the shared folder; see [`Shard`].
/// * **Locks.** Before it touches any file, a run takes the folder's lock
///   file ([`LOCK_FILE`](crate::LOCK_FILE), `run.lock`) exclusively; a
///   shard takes it shared (the shards of a sweep run side by side) and its
///   own `run.shard-K-of-N.lock` exclusively; [`merge`](crate::merge) takes
///   the folder lock exclusively. A second run, a merge while shards run,
///   or the same shard twice is refused with
///   [`ExperimentError::Locked`], whose message names the holder (role,
///   pid, host from `/etc/hostname`, start time in UTC, command line, as
///   written into the lock file by whoever holds it exclusively). The locks
///   are advisory `flock` locks (the operating system releases them when
///   the holder's process ends, even on a kill); they work on local disks
///   and across the machines of a shared NFS (v4, or v3 with lockd)
///   folder. Lock files are never deleted.
/// * **Configuration hash.** `<out>/config_hash.txt` holds
///   [`Experiment::config_hash`]; resuming into a folder with another hash
///   is an error ([`ExperimentError::ConfigMismatch`]). The folder also
///   gets `experiment.toml` (the experiment file) and `resolved.json`
///   (every method's full trainer configuration).
/// * Without `resume`, the runner's own files in the folder
///   (`records.*` including shard files, `summary.md`, `*.svg`,
///   `policies/`, the metadata; not the lock files) are replaced; a shard
///   replaces only its own files.
///
/// # Errors
/// [`ExperimentError::Locked`] when another run, merge or the same shard
/// holds the folder; [`ExperimentError::ConfigMismatch`] when resuming
/// into a folder of another configuration; [`ExperimentError::Io`] /
/// [`ExperimentError::Records`] for file problems;
/// [`ExperimentError::Shard`] for a shard started in a folder of another
/// configuration; the first job error (after the other jobs finished).
pub fn run_with(
    experiment: &Experiment,
    options: &RunOptions,
    executor: &dyn JobExecutor,
) -> Result<RunReport, ExperimentError> {
    let started = Instant::now();
    let dir = experiment.output.as_path();
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let _lock = match options.shard {
        Some(s) => lock_shard(dir, s)?,
        None => lock_exclusive(dir, "run")?,
    };
    let files = match options.shard {
        Some(s) => s.record_files(dir),
        None => RecordFiles::in_dir(dir),
    };
    let (stored, dropped) = if options.resume {
        read_stored(experiment, options.shard, &files)?
    } else {
        start_afresh(experiment, options.shard, &files)?;
        (Vec::new(), false)
    };
    write_metadata(experiment, dir, options.shard)?;
    let by_key: HashMap<RecordKey, &IterationRecord> =
        stored.iter().map(|r| (RecordKey::of(r), r)).collect();
    let plan = plan_jobs(experiment, options.shard, executor, &by_key);
    let run = execute(experiment, options, executor, &files, &plan, &by_key)?;
    let reused = stored.len();
    let computed = run.new_records.len();
    let mut all = stored;
    all.extend(run.new_records);
    sort_canonical(experiment, &mut all);
    // Canonical order on disk, whatever happened (even after a job error).
    files.write_all(&all)?;
    if let Some(err) = run.results.into_iter().find_map(Result::err) {
        return Err(err);
    }
    Ok(RunReport {
        output: dir.to_path_buf(),
        records: all,
        reused,
        computed,
        skipped_jobs: plan.skipped_jobs,
        regenerated_jobs: plan.regenerated_jobs,
        resume_mismatches: run.mismatches,
        dropped_partial_line: dropped,
        work_total_steps: plan.work_total,
        work_done_at_start_steps: plan.work_done,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// Resume, first phase: the stored records of this run's jobs (first
/// occurrence of each key, iterations of the experiment only) after
/// checking the stored configuration hashes; the files are normalised (a
/// half-written line dropped, the CSV rebuilt). Also returns whether a
/// half-written line was dropped.
fn read_stored(
    experiment: &Experiment,
    shard: Option<Shard>,
    files: &RecordFiles,
) -> Result<(Vec<IterationRecord>, bool), ExperimentError> {
    let dir = experiment.output.as_path();
    let current = experiment.config_hash();
    let mismatch = |stored: String| config_mismatch(experiment, stored);
    let read = records::read_jsonl(&files.jsonl)?;
    let mut hashes = vec![dir.join(HASH_FILE)];
    hashes.extend(shard.map(|s| s.hash_file(dir)));
    for hash_path in &hashes {
        match read_hash(hash_path)? {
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
    // Keep the records of this run's jobs, first occurrence only.
    let mine: HashSet<(&str, u64)> = canonical_jobs(experiment)
        .enumerate()
        .filter(|(j, _)| shard.is_none_or(|s| s.owns(*j)))
        .map(|(_, (a, seed))| (a.label.as_str(), seed))
        .collect();
    let mut seen = HashSet::new();
    let mut stored = Vec::new();
    for r in read.records {
        if mine.contains(&(r.method.as_str(), r.seed))
            && r.iteration < experiment.iterations()
            && seen.insert(RecordKey::of(&r))
        {
            stored.push(r);
        }
    }
    files.write_all(&stored)?;
    Ok((stored, read.dropped_partial_line))
}

/// A fresh start, first phase: a run clears the runner's files from the
/// folder; a shard only its own, and never in a folder of another
/// configuration (other shards may be writing in it). Leaves empty records
/// files.
fn start_afresh(
    experiment: &Experiment,
    shard: Option<Shard>,
    files: &RecordFiles,
) -> Result<(), ExperimentError> {
    let dir = experiment.output.as_path();
    match shard {
        Some(s) => {
            let current = experiment.config_hash();
            if let Some(h) = read_hash(&dir.join(HASH_FILE))?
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
        }
        None => clear_outputs(dir)?,
    }
    files.write_all(&[])
}

/// Removes the runner's own files from `dir` (a fresh start). Lock files
/// stay.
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
            || is_shard_file(&name);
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

/// Writes the metadata files (hash, experiment file, resolved configs) and
/// a shard's own hash file.
fn write_metadata(
    experiment: &Experiment,
    dir: &Path,
    shard: Option<Shard>,
) -> Result<(), ExperimentError> {
    let hash = format!("{}\n", experiment.config_hash());
    records::write_atomic(&dir.join(HASH_FILE), &hash)?;
    let toml = experiment.config.to_toml_string()?;
    records::write_atomic(&dir.join(CONFIG_FILE), &toml)?;
    let resolved = serde_json::to_string_pretty(&experiment.arms).map_err(|e| {
        ExperimentError::io(&dir.join(RESOLVED_FILE), format!("cannot serialise: {e}"))
    })?;
    records::write_atomic(&dir.join(RESOLVED_FILE), &resolved)?;
    if let Some(s) = shard {
        records::write_atomic(&s.hash_file(dir), &hash)?;
    }
    Ok(())
}

/// The jobs to run and the work already done.
struct Plan<'a> {
    jobs: Vec<Job<'a>>,
    skipped_jobs: usize,
    regenerated_jobs: usize,
    work_total: u64,
    work_done: u64,
}

/// Which of this run's jobs (all, or the shard's) to run given the stored
/// records: the incomplete ones and the complete ones whose side files are
/// missing.
fn plan_jobs<'a>(
    experiment: &'a Experiment,
    shard: Option<Shard>,
    executor: &dyn JobExecutor,
    by_key: &HashMap<RecordKey, &IterationRecord>,
) -> Plan<'a> {
    let dir = experiment.output.as_path();
    let iterations = experiment.iterations();
    let mut plan = Plan {
        jobs: Vec::new(),
        skipped_jobs: 0,
        regenerated_jobs: 0,
        work_total: 0,
        work_done: 0,
    };
    for (j, (arm, seed)) in canonical_jobs(experiment).enumerate() {
        if shard.is_some_and(|s| !s.owns(j)) {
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
        plan.work_total += job_work;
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
            plan.jobs.push(job);
        } else if executor.job_outputs_complete(&job, dir) {
            plan.skipped_jobs += 1;
            plan.work_done += job_work;
        } else {
            // Records complete, policy lost (a kill): re-run to rewrite it.
            plan.regenerated_jobs += 1;
            plan.jobs.push(job);
        }
    }
    plan
}

/// What running the planned jobs produced.
struct Executed {
    new_records: Vec<IterationRecord>,
    mismatches: usize,
    results: Vec<Result<(), ExperimentError>>,
}

/// Runs the planned jobs (in parallel or serially), appending each new
/// record to `files` as it comes and comparing re-computed stored ones.
fn execute(
    experiment: &Experiment,
    options: &RunOptions,
    executor: &dyn JobExecutor,
    files: &RecordFiles,
    plan: &Plan<'_>,
    by_key: &HashMap<RecordKey, &IterationRecord>,
) -> Result<Executed, ExperimentError> {
    let dir = experiment.output.as_path();
    let writer = Mutex::new(RecordWriter::append_to(files)?);
    let new_records: Mutex<Vec<IterationRecord>> = Mutex::new(Vec::new());
    let mismatches = Mutex::new(0usize);
    let prefix = match options.shard {
        Some(s) => format!("{} [shard {s}]", experiment.config.name),
        None => experiment.config.name.clone(),
    };
    let pb = progress_bar(plan.work_total, options.progress, &prefix);
    pb.set_position(plan.work_done);
    pb.reset_eta();
    let run_one = |job: &Job<'_>| -> Result<(), ExperimentError> {
        let work = iteration_work_steps(job.arm);
        let mut sink = |r: IterationRecord| -> Result<(), ExperimentError> {
            pb.inc(work);
            if let Some(old) = by_key.get(&RecordKey::of(&r)) {
                if !same_result(old, &r) {
                    *mismatches.lock().unwrap_or_else(|p| p.into_inner()) += 1;
                }
                return Ok(());
            }
            show_record(&pb, &r);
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
        plan.jobs.par_iter().map(run_one).collect()
    } else {
        plan.jobs.iter().map(run_one).collect()
    };
    pb.finish_and_clear();
    Ok(Executed {
        new_records: new_records.into_inner().unwrap_or_else(|p| p.into_inner()),
        mismatches: mismatches.into_inner().unwrap_or_else(|p| p.into_inner()),
        results,
    })
}

/// The progress bar's message for a new record.
fn show_record(pb: &ProgressBar, r: &IterationRecord) {
    pb.set_message(format!(
        "{} seed {} it {}: MTTF {:.1} s, crashes {}",
        r.method, r.seed, r.iteration, r.mttf_s, r.training_crashes
    ));
}
