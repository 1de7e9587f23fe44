//! Locks on the output folder: a second run on a held folder is refused
//! naming the holder, different shards run side by side, the same shard
//! twice is refused, a merge (or a run) while a shard holds the folder is
//! refused, and a shard while a run holds it. The holders are threads of
//! this process: the locks are per open file, so they exclude each other
//! within one process as across processes and machines.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use plato_experiments::{
    Experiment, ExperimentError, Job, JobExecutor, LOCK_FILE, RecordSink, RunOptions, RunReport,
    Shard, merge, run_with,
};

use crate::common::{Cheap, TWO_METHODS, quiet, scratch, tiny_toml};

/// The tiny experiment (2 methods x 2 seeds) writing into `out`.
fn experiment(out: &Path) -> Experiment {
    Experiment::from_toml_str(&tiny_toml(TWO_METHODS), "tiny")
        .expect("valid")
        .with_output(out)
}

fn shard(k: usize, n: usize) -> Shard {
    Shard::new(k, n, "test").expect("valid shard")
}

fn serial(shard: Option<Shard>) -> RunOptions {
    let mut options = quiet(false);
    options.parallel = false;
    options.shard = shard;
    options
}

/// The cheap executor, holding its first job until released (so that the
/// run holds its locks meanwhile).
struct Held {
    started: AtomicUsize,
    release: AtomicBool,
}

impl Held {
    fn new() -> Self {
        Held {
            started: AtomicUsize::new(0),
            release: AtomicBool::new(false),
        }
    }

    /// Waits (at most 60 s) until a job has started.
    fn wait_started(&self) {
        let t = Instant::now();
        while self.started.load(Ordering::SeqCst) == 0 {
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "the held run never started"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl JobExecutor for Held {
    fn run_job(
        &self,
        job: &Job<'_>,
        output: &Path,
        sink: &mut RecordSink<'_>,
    ) -> Result<(), ExperimentError> {
        self.started.fetch_add(1, Ordering::SeqCst);
        while !self.release.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(2));
        }
        Cheap { nan_seed: None }.run_job(job, output, sink)
    }
}

/// Runs `held_options` in a thread holding its first job, calls `during`
/// while it holds the folder, releases it, and returns both results.
fn while_held<T: Send>(
    e: &Experiment,
    held_options: RunOptions,
    during: impl FnOnce() -> T + Send,
) -> (Result<RunReport, ExperimentError>, T) {
    let held = Held::new();
    std::thread::scope(|s| {
        let holder = s.spawn(|| run_with(e, &held_options, &held));
        held.wait_started();
        let out = during();
        held.release.store(true, Ordering::SeqCst);
        (holder.join().expect("holder thread"), out)
    })
}

/// The message of an [`ExperimentError::Locked`], or a panic.
fn locked_message(r: Result<RunReport, ExperimentError>) -> String {
    match r {
        Err(e @ ExperimentError::Locked { .. }) => e.to_string(),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

/// What every refusal must name: this process and this host.
fn assert_names_this_process(msg: &str) {
    assert!(
        msg.contains(&format!("pid {}", std::process::id())),
        "no pid in: {msg}"
    );
    let host = std::fs::read_to_string("/etc/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into());
    assert!(msg.contains(&format!("host {host}")), "no host in: {msg}");
    assert!(msg.contains("started 2"), "no start time in: {msg}");
    assert!(msg.contains("command `"), "no command line in: {msg}");
}

#[test]
fn a_second_run_on_a_held_folder_is_refused_naming_the_holder() {
    let dir = scratch("lock-run-run");
    let e = experiment(&dir);
    let (first, second) = while_held(&e, serial(None), || {
        run_with(&e, &serial(None), &Cheap { nan_seed: None })
    });
    let msg = locked_message(second);
    assert!(msg.contains("refusing to start this run"), "{msg}");
    assert!(msg.contains("in use by a run (pid"), "{msg}");
    assert_names_this_process(&msg);
    // The refused run touched nothing: the first one completed intact.
    let first = first.expect("the holder completes");
    assert_eq!(first.records.len(), 8);
    let stored = plato_experiments::read_jsonl(&dir.join("records.jsonl")).expect("readable");
    assert_eq!(stored.records, first.records);
    // Released: a run may start now, and the lock file is still there.
    run_with(&e, &serial(None), &Cheap { nan_seed: None }).expect("runs after release");
    assert!(dir.join(LOCK_FILE).is_file());
}

#[test]
fn two_different_shards_run_side_by_side_and_merge() {
    let dir = scratch("lock-shard-shard");
    let e = experiment(&dir);
    let (held, other) = while_held(&e, serial(Some(shard(0, 2))), || {
        run_with(&e, &serial(Some(shard(1, 2))), &Cheap { nan_seed: None })
    });
    assert_eq!(
        other
            .expect("shard 1/2 runs beside shard 0/2")
            .records
            .len(),
        4
    );
    assert_eq!(held.expect("shard 0/2 completes").records.len(), 4);
    assert_eq!(merge(&e).expect("merges").records.len(), 8);
    assert!(dir.join("run.shard-0-of-2.lock").is_file());
}

#[test]
fn the_same_shard_twice_is_refused() {
    let dir = scratch("lock-shard-twice");
    let e = experiment(&dir);
    let (held, again) = while_held(&e, serial(Some(shard(1, 2))), || {
        run_with(&e, &serial(Some(shard(1, 2))), &Cheap { nan_seed: None })
    });
    let msg = locked_message(again);
    assert!(msg.contains("refusing to start this shard 1/2"), "{msg}");
    assert!(msg.contains("in use by a shard 1/2 (pid"), "{msg}");
    assert!(msg.contains("run.shard-1-of-2.lock"), "{msg}");
    assert_names_this_process(&msg);
    held.expect("the holder completes");
}

#[test]
fn a_merge_or_a_run_while_a_shard_holds_the_folder_is_refused() {
    let dir = scratch("lock-merge-shard");
    let e = experiment(&dir);
    run_with(&e, &serial(Some(shard(0, 2))), &Cheap { nan_seed: None }).expect("shard 0/2");
    let (held, (merged, ran)) = while_held(&e, serial(Some(shard(1, 2))), || {
        (
            merge(&e),
            run_with(&e, &serial(None), &Cheap { nan_seed: None }),
        )
    });
    for (what, r) in [("merge", merged), ("run", ran)] {
        let msg = locked_message(r);
        assert!(
            msg.contains(&format!("refusing to start this {what}")),
            "{msg}"
        );
        assert!(
            msg.contains("the shards of a sweep: a shard 1/2 (pid"),
            "{msg}"
        );
        assert_names_this_process(&msg);
    }
    held.expect("shard 1/2 completes");
    // Both shards done and the folder free: the merge succeeds.
    assert_eq!(merge(&e).expect("merges").records.len(), 8);
}

#[test]
fn a_shard_while_a_run_holds_the_folder_is_refused() {
    let dir = scratch("lock-shard-run");
    let e = experiment(&dir);
    let (held, sharded) = while_held(&e, serial(None), || {
        run_with(&e, &serial(Some(shard(0, 2))), &Cheap { nan_seed: None })
    });
    let msg = locked_message(sharded);
    assert!(msg.contains("refusing to start this shard 0/2"), "{msg}");
    assert!(msg.contains("in use by a run (pid"), "{msg}");
    assert_names_this_process(&msg);
    held.expect("the run completes");
}
