//! The output folder's layout: the names of the files a run, a shard and a
//! merge write, where a job's policy goes, the canonical order of jobs and
//! records, and reading a stored configuration hash. The runner and the
//! merge of shards both build on it (neither imports the other).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use plato_algos::IterationRecord;

use crate::config::{Arm, Experiment};
use crate::error::ExperimentError;
use crate::records::RecordKey;

/// File holding the configuration hash.
pub const HASH_FILE: &str = "config_hash.txt";
/// File holding the experiment file.
pub const CONFIG_FILE: &str = "experiment.toml";
/// File holding the resolved trainer configurations.
pub const RESOLVED_FILE: &str = "resolved.json";
/// Folder of the final policies (`<label>-seed<seed>.json`).
pub const POLICY_DIR: &str = "policies";
/// The folder's lock file: a run or a merge holds it exclusively, the
/// shards of a sweep hold it shared (see [`run_with`](crate::run_with)).
/// Never deleted by the runner.
pub const LOCK_FILE: &str = "run.lock";

/// The per-shard lock file, `run.shard-K-of-N.lock` for `tag`
/// `shard-K-of-N`: held exclusively by the shard's run.
pub(crate) fn shard_lock_name(tag: &str) -> String {
    format!("run.{tag}.lock")
}

/// Whether `name` is a file of some shard (records or hash; not its lock
/// file, which is never deleted).
pub(crate) fn is_shard_file(name: &str) -> bool {
    name.starts_with("records.shard-") || name.starts_with("config_hash.shard-")
}

/// The error for a folder whose stored configuration hash `stored` is not
/// `experiment`'s.
pub(crate) fn config_mismatch(experiment: &Experiment, stored: String) -> ExperimentError {
    ExperimentError::ConfigMismatch {
        folder: experiment.output.clone(),
        stored,
        current: experiment.config_hash(),
    }
}

/// Reads a hash file (`None` if absent).
pub(crate) fn read_hash(path: &Path) -> Result<Option<String>, ExperimentError> {
    match std::fs::read_to_string(path) {
        Ok(h) => Ok(Some(h.trim().to_string())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ExperimentError::io(path, e)),
    }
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

/// The (arm, seed) jobs of `experiment` in canonical order (methods in file
/// order, then seeds in file order): job numbers for
/// [`Shard::owns`](crate::Shard::owns).
pub fn canonical_jobs(experiment: &Experiment) -> impl Iterator<Item = (&Arm, u64)> + '_ {
    experiment
        .arms
        .iter()
        .flat_map(move |a| experiment.seeds.iter().map(move |s| (a, *s)))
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
    let key = |r: &IterationRecord| {
        (
            arm_pos
                .get(r.method.as_str())
                .copied()
                .unwrap_or(usize::MAX),
            seed_pos.get(&r.seed).copied().unwrap_or(usize::MAX),
            RecordKey::of(r),
        )
    };
    records.sort_by_key(key);
}
