//! Merging the shards of a sweep: [`merge`], in phases (lock the folder,
//! check the shard files and hashes, collect and check the records, check
//! that every job is complete, write the canonical files).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::time::Instant;

use plato_algos::IterationRecord;

use crate::config::Experiment;
use crate::error::ExperimentError;
use crate::layout::{HASH_FILE, config_mismatch, read_hash, sort_canonical};
use crate::lock::lock_exclusive;
use crate::records::{self, RecordFiles, RecordKey};
use crate::run_report::RunReport;
use crate::shard::{Shard, shards_in};

/// Merges the shard records files in `experiment`'s output folder into
/// `records.jsonl` and `records.csv`, in canonical order: the same files
/// an unsharded run writes (see [`Shard`], "Files").
///
/// Takes the folder's lock exclusively first, so it is refused while a
/// shard (or a run, or another merge) holds the folder. Checks that all
/// shard files have one shard count `N`, that the folder's and every
/// shard's configuration hash is `experiment`'s, that every record belongs
/// to the experiment, and that every job has all its iterations in exactly
/// one shard file.
///
/// # Errors
/// [`ExperimentError::Locked`] naming the holders if the folder is in use;
/// [`ExperimentError::Shard`] naming what is wrong (missing shard files,
/// mixed shard counts, jobs in two shards, missing or incomplete jobs
/// listed as `(method, seed)`); [`ExperimentError::ConfigMismatch`] for
/// another configuration's hash; [`ExperimentError::Io`] /
/// [`ExperimentError::Records`] for file problems.
pub fn merge(experiment: &Experiment) -> Result<RunReport, ExperimentError> {
    let started = Instant::now();
    let dir = experiment.output.as_path();
    // A missing folder is reported as unlistable before any lock file is made.
    shards_in(dir)?;
    let _lock = lock_exclusive(dir, "merge")?;
    let (shards, count) = shard_files(dir)?;
    check_folder_hash(experiment)?;
    let collected = collect(experiment, &shards)?;
    check_complete(experiment, &shards, count, &collected.seen)?;
    let mut all = collected.records;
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
        dropped_partial_line: collected.dropped,
        work_total_steps: 0,
        work_done_at_start_steps: 0,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// An [`ExperimentError::Shard`] about `dir`.
fn fail(dir: &Path, message: String) -> ExperimentError {
    ExperimentError::Shard {
        folder: dir.to_path_buf(),
        message,
    }
}

/// The shards with a records file in `dir` and their one shard count.
fn shard_files(dir: &Path) -> Result<(Vec<Shard>, usize), ExperimentError> {
    let shards = shards_in(dir)?;
    let counts: BTreeSet<usize> = shards.iter().map(|s| s.count).collect();
    match (shards.first(), counts.len()) {
        (None, _) => Err(fail(
            dir,
            "no shard records (records.shard-K-of-N.jsonl) to merge: run the shards \
             first (--shard K/N or a Slurm array)"
                .into(),
        )),
        (Some(s), 1) => {
            let count = s.count;
            Ok((shards, count))
        }
        _ => Err(fail(
            dir,
            format!("shard files of different shard counts N = {counts:?}: remove the stale ones"),
        )),
    }
}

/// Checks the folder's `config_hash.txt` against `experiment`'s.
fn check_folder_hash(experiment: &Experiment) -> Result<(), ExperimentError> {
    let dir = experiment.output.as_path();
    let current = experiment.config_hash();
    let mismatch = |stored: String| config_mismatch(experiment, stored);
    match read_hash(&dir.join(HASH_FILE))? {
        Some(h) if h == current => Ok(()),
        Some(h) => Err(mismatch(h)),
        None => Err(mismatch(format!("none ({HASH_FILE} is missing)"))),
    }
}

/// Checks `shard`'s own hash file against `current`.
fn check_shard_hash(dir: &Path, shard: Shard, current: &str) -> Result<(), ExperimentError> {
    let hash_path = shard.hash_file(dir);
    match read_hash(&hash_path)? {
        Some(h) if h == current => Ok(()),
        Some(h) => Err(fail(
            dir,
            format!(
                "shard {shard} ran with configuration hash {h}, this configuration is {current}"
            ),
        )),
        None => Err(fail(
            dir,
            format!("shard {shard}: {} is missing", hash_path.display()),
        )),
    }
}

/// The records of every shard, first occurrence of each key.
struct Collected {
    records: Vec<IterationRecord>,
    seen: BTreeSet<RecordKey>,
    dropped: bool,
}

/// Reads every shard's records after checking its hash; checks that each
/// record is of the experiment and each job in one shard only.
fn collect(experiment: &Experiment, shards: &[Shard]) -> Result<Collected, ExperimentError> {
    let dir = experiment.output.as_path();
    let current = experiment.config_hash();
    let arm_of: HashMap<&str, usize> = experiment
        .arms
        .iter()
        .enumerate()
        .map(|(i, a)| (a.label.as_str(), i))
        .collect();
    let seeds: BTreeSet<u64> = experiment.seeds.iter().copied().collect();
    let mut owner: BTreeMap<(usize, u64), Shard> = BTreeMap::new();
    let mut out = Collected {
        records: Vec::new(),
        seen: BTreeSet::new(),
        dropped: false,
    };
    for &shard in shards {
        check_shard_hash(dir, shard, &current)?;
        let files = shard.record_files(dir);
        let read = records::read_jsonl(&files.jsonl)?;
        out.dropped |= read.dropped_partial_line;
        let file = files.jsonl.display();
        for r in read.records {
            let Some(&arm) = arm_of.get(r.method.as_str()) else {
                let msg = format!("{file}: record of unknown method {:?}", r.method);
                return Err(fail(dir, msg));
            };
            if !seeds.contains(&r.seed) || r.iteration >= experiment.iterations() {
                let msg = format!(
                    "{file}: record ({}, seed {}, iteration {}) is not of this experiment",
                    r.method, r.seed, r.iteration
                );
                return Err(fail(dir, msg));
            }
            let o = *owner.entry((arm, r.seed)).or_insert(shard);
            if o != shard {
                let msg = format!(
                    "job ({}, seed {}) is in shards {o} and {shard}: each job must be in \
                     exactly one shard file",
                    r.method, r.seed
                );
                return Err(fail(dir, msg));
            }
            // First occurrence wins, as on resume.
            if out.seen.insert(RecordKey::of(&r)) {
                out.records.push(r);
            }
        }
    }
    Ok(out)
}

/// Checks that every job has all its iterations in `seen`; the error lists
/// the missing or incomplete jobs and the shards without a records file.
fn check_complete(
    experiment: &Experiment,
    shards: &[Shard],
    count: usize,
    seen: &BTreeSet<RecordKey>,
) -> Result<(), ExperimentError> {
    let iterations = experiment.iterations();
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
            if have == 0 {
                missing.push(format!("({}, {seed})", arm.label));
            } else if have < iterations {
                missing.push(format!(
                    "({}, {seed}) [{have} of {iterations} iterations]",
                    arm.label
                ));
            }
        }
    }
    if missing.is_empty() {
        return Ok(());
    }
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
    Err(fail(
        experiment.output.as_path(),
        format!(
            "{} of {} jobs missing or incomplete (method, seed): {}{absent}; run or resume \
             their shards (--resume --shard K/{count}), then merge again",
            missing.len(),
            experiment.job_count(),
            missing.join(", ")
        ),
    ))
}
