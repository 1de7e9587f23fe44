//! Sharded sweeps: shards in one shared folder, merge, resume per shard,
//! Slurm variables; work-weighted progress; wall-clock totals.

use std::path::Path;

use plato_experiments::JSONL_FILE;
use plato_experiments::{
    Experiment, ExperimentError, RunOptions, Shard, Summary, merge, run, run_with, write_report,
};
use plato_experiments::{HASH_FILE, iteration_work_steps, policy_path};

use crate::common::{Cheap, quiet, scratch, tiny_toml};

/// Three methods x two seeds = 6 jobs.
fn experiment(out: &Path) -> Experiment {
    let methods = "[[methods]]\nkind = \"plato\"\nlambda = 1.0\n\n[[methods]]\nkind = \"dagger\"\nschedule = \"one_zero\"\n\n[[methods]]\nkind = \"supervised\"\n";
    Experiment::from_toml_str(&tiny_toml(methods), "tiny")
        .expect("valid")
        .with_output(out)
}

fn sharded(resume: bool, shard: Shard) -> RunOptions {
    let mut options = quiet(resume);
    options.shard = Some(shard);
    options
}

fn shard(k: usize, n: usize) -> Shard {
    Shard::new(k, n, "test").expect("valid shard")
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs the 4 shards of `e` at once (threads sharing the folder).
fn run_all_shards(e: &Experiment, n: usize) {
    std::thread::scope(|s| {
        for k in 0..n {
            s.spawn(move || {
                run_with(e, &sharded(false, shard(k, n)), &Cheap { nan_seed: None })
                    .expect("shard runs")
            });
        }
    });
}

#[test]
fn shards_then_merge_equal_a_single_machine_run() {
    let single_dir = scratch("shard-single");
    let single = experiment(&single_dir);
    let report = run_with(&single, &quiet(false), &Cheap { nan_seed: None }).expect("runs");
    write_report(&single, &report.records, None).expect("report");

    let dir = scratch("shard-four");
    let e = experiment(&dir);
    run_all_shards(&e, 4);
    // Each shard has its own files; no merged file or summary yet.
    for k in 0..4 {
        assert!(shard(k, 4).record_files(&dir).jsonl.is_file());
        assert!(shard(k, 4).hash_file(&dir).is_file());
    }
    assert!(!dir.join(JSONL_FILE).exists() && !dir.join("summary.md").exists());
    // Round-robin: jobs 0..6 -> shards 0,1,2,3,0,1 (2 iterations each).
    let sizes: Vec<usize> = (0..4)
        .map(|k| {
            let f = shard(k, 4).record_files(&dir);
            plato_experiments::read_jsonl(&f.jsonl)
                .expect("r")
                .records
                .len()
        })
        .collect();
    assert_eq!(sizes, vec![4, 4, 2, 2]);

    let merged = merge(&e).expect("merges");
    assert_eq!(merged.records, report.records);
    write_report(&e, &merged.records, None).expect("report");
    for f in [
        JSONL_FILE,
        "records.csv",
        "summary.md",
        "mttf.svg",
        "crashes.svg",
        HASH_FILE,
    ] {
        assert_eq!(read(&dir.join(f)), read(&single_dir.join(f)), "{f}");
    }
    // Merging again gives the same files.
    merge(&e).expect("merges again");
    assert_eq!(
        read(&dir.join(JSONL_FILE)),
        read(&single_dir.join(JSONL_FILE))
    );
}

#[test]
fn merge_names_missing_duplicate_and_foreign_jobs() {
    let dir = scratch("shard-merge-errors");
    let e = experiment(&dir);
    run_all_shards(&e, 3);
    merge(&e).expect("complete");

    // A missing shard: its jobs are listed.
    let s1 = shard(1, 3).record_files(&dir).jsonl;
    let kept = read(&s1);
    std::fs::remove_file(&s1).expect("rm");
    let msg = merge(&e).expect_err("missing").to_string();
    assert!(msg.contains("2 of 6 jobs missing"), "{msg}");
    assert!(
        msg.contains("(plato(lambda=1), 4)") && msg.contains("(supervised, 3)"),
        "{msg}"
    );
    assert!(msg.contains("shards without a records file: 1/3"), "{msg}");
    // An incomplete job says how much of it is there.
    let text = String::from_utf8(kept.clone()).expect("utf8");
    let first_line: String = text.lines().next().expect("a line").to_string() + "\n";
    std::fs::write(&s1, first_line).expect("write");
    let msg = merge(&e).expect_err("incomplete").to_string();
    assert!(msg.contains("[1 of 2 iterations]"), "{msg}");
    std::fs::write(&s1, &kept).expect("restore");

    // A job in two shard files.
    let s0 = shard(0, 3).record_files(&dir).jsonl;
    let mut both = read(&s0);
    both.extend(&kept[..kept.iter().position(|b| *b == b'\n').expect("nl") + 1]);
    std::fs::write(&s0, &both).expect("write");
    let msg = merge(&e).expect_err("duplicate").to_string();
    assert!(
        msg.contains("in shards 0/3 and 1/3") || msg.contains("in shards 1/3 and 0/3"),
        "{msg}"
    );
    run_with(&e, &sharded(false, shard(0, 3)), &Cheap { nan_seed: None }).expect("rerun shard 0");
    merge(&e).expect("fixed");

    // Stale shard files of another shard count.
    let stale = shard(0, 2).record_files(&dir).jsonl;
    std::fs::write(&stale, "").expect("write");
    let msg = merge(&e).expect_err("mixed counts").to_string();
    assert!(msg.contains("different shard counts"), "{msg}");
    std::fs::remove_file(&stale).expect("rm");

    // A shard of another configuration.
    std::fs::write(shard(2, 3).hash_file(&dir), "0123456789abcdef\n").expect("write");
    let msg = merge(&e).expect_err("other hash").to_string();
    assert!(
        msg.contains("shard 2/3 ran with configuration hash 0123456789abcdef"),
        "{msg}"
    );
}

#[test]
fn a_shard_resumes_alone_and_never_touches_other_shards_files() {
    let dir = scratch("shard-resume");
    let e = experiment(&dir);
    run_all_shards(&e, 2);
    let s0 = shard(0, 2).record_files(&dir);
    let s1 = shard(1, 2).record_files(&dir);
    let other = (read(&s0.jsonl), read(&s0.csv));
    // Shard 1 killed: 3 of its 6 records and half a line survive.
    let text = String::from_utf8(read(&s1.jsonl)).expect("utf8");
    let lines: Vec<&str> = text.lines().collect();
    let partial = format!("{}\n{}", lines[..3].join("\n"), &lines[3][..10]);
    std::fs::write(&s1.jsonl, partial).expect("write");
    let msg = merge(&e).expect_err("shard 1 incomplete").to_string();
    assert!(msg.contains("missing or incomplete"), "{msg}");

    let r = run_with(&e, &sharded(true, shard(1, 2)), &Cheap { nan_seed: None }).expect("resumes");
    assert!(r.dropped_partial_line);
    assert_eq!((r.reused, r.computed, r.skipped_jobs), (3, 3, 1));
    assert_eq!((read(&s0.jsonl), read(&s0.csv)), other, "shard 0 untouched");
    merge(&e).expect("complete after the resume");
    // A fresh shard run replaces only its own files.
    run_with(&e, &sharded(false, shard(1, 2)), &Cheap { nan_seed: None }).expect("fresh");
    assert_eq!((read(&s0.jsonl), read(&s0.csv)), other, "shard 0 untouched");
    // Resuming a shard into a folder of another configuration is refused,
    // and so is starting one there (a shard never clears a shared folder).
    let other_config = Experiment::from_toml_str(&tiny_toml(crate::common::TWO_METHODS), "t")
        .expect("valid")
        .with_output(&dir);
    match run_with(
        &other_config,
        &sharded(true, shard(0, 2)),
        &Cheap { nan_seed: None },
    ) {
        Err(ExperimentError::ConfigMismatch { .. }) => {}
        other => panic!("expected a mismatch, got {other:?}"),
    }
    let msg = run_with(
        &other_config,
        &sharded(false, shard(0, 2)),
        &Cheap { nan_seed: None },
    )
    .expect_err("refused")
    .to_string();
    assert!(msg.contains("never clears a shared folder"), "{msg}");
    // An unsharded fresh run replaces everything, shard files included.
    run_with(&e, &quiet(false), &Cheap { nan_seed: None }).expect("single");
    assert!(!s0.jsonl.exists() && !shard(0, 2).hash_file(&dir).exists());
}

#[test]
fn sharded_real_runs_save_every_policy() {
    let dir = scratch("shard-policies");
    let e = crate::runner::experiment(&dir);
    let opts = |k| {
        let mut options = RunOptions::default();
        options.progress = false;
        options.shard = Some(shard(k, 3));
        options
    };
    std::thread::scope(|s| {
        for k in 0..3 {
            let e = &e;
            s.spawn(move || run(e, &opts(k)).expect("shard runs"));
        }
    });
    merge(&e).expect("merges");
    for arm in &e.arms {
        for &seed in &e.seeds {
            assert!(read(&policy_path(&dir, &arm.label, seed)).len() > 100);
        }
    }
}

/// A lookup of `vars` (instead of the process environment).
fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
    move |k: &str| {
        vars.iter()
            .find(|(n, _)| *n == k)
            .map(|(_, v)| v.to_string())
    }
}

#[test]
fn shard_flags_and_slurm_variables() {
    assert_eq!(Shard::parse("2/5").expect("ok"), shard(2, 5));
    for bad in ["5/5", "1", "a/b", "-1/3", "0/0", "1/2/3", ""] {
        let msg = Shard::parse(bad).expect_err(bad).to_string();
        assert!(msg.contains("--shard"), "{bad}: {msg}");
    }
    assert_eq!(Shard::from_slurm(env(&[])).expect("ok"), None);
    assert_eq!(
        Shard::from_slurm(env(&[("SLURM_ARRAY_TASK_ID", "3")])).expect("ok"),
        None
    );
    let zero_based = [
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ];
    assert_eq!(
        Shard::from_slurm(env(&zero_based)).expect("ok"),
        Some(shard(3, 4))
    );
    let one_based = [
        ("SLURM_ARRAY_TASK_ID", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    assert_eq!(
        Shard::from_slurm(env(&one_based)).expect("ok"),
        Some(shard(3, 4))
    );
    let stepped = [
        ("SLURM_ARRAY_TASK_ID", "6"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
    ];
    let msg = Shard::from_slurm(env(&stepped))
        .expect_err("K >= N")
        .to_string();
    assert!(
        msg.contains("SLURM_ARRAY_TASK_ID=6") && msg.contains("contiguous"),
        "{msg}"
    );
    let junk = [
        ("SLURM_ARRAY_TASK_ID", "x"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ];
    let msg = Shard::from_slurm(env(&junk)).expect_err("junk").to_string();
    assert!(msg.contains("SLURM_ARRAY_TASK_ID=x"), "{msg}");
}

#[test]
fn progress_counts_control_steps_and_counts_skipped_jobs_as_done() {
    let dir = scratch("progress-work");
    let e = experiment(&dir);
    let per_iteration = iteration_work_steps(&e.arms[0]);
    // Tiny file: 1.5 s flight and 2 evaluation flights of at most 1 s, dt 0.03 s.
    assert_eq!(per_iteration, 50 + 2 * 33);
    let full = run_with(&e, &quiet(false), &Cheap { nan_seed: None }).expect("runs");
    assert_eq!(full.work_total_steps, 6 * 2 * per_iteration);
    assert_eq!(full.work_done_at_start_steps, 0);
    // Keep 5 complete jobs and one iteration of the sixth: that job is re-run
    // from its start (no trainer checkpoint), so only 5 jobs count as done.
    plato_experiments::write_records(&dir, &full.records[..11]).expect("write");
    let resumed = run_with(&e, &quiet(true), &Cheap { nan_seed: None }).expect("resumes");
    assert_eq!(resumed.work_total_steps, full.work_total_steps);
    assert_eq!(resumed.work_done_at_start_steps, 5 * 2 * per_iteration);
    // A shard plans only its own jobs.
    let s = run_with(&e, &sharded(false, shard(1, 4)), &Cheap { nan_seed: None }).expect("runs");
    assert_eq!(s.work_total_steps, 2 * 2 * per_iteration);
}

#[test]
fn wall_clock_totals_per_phase_and_method() {
    let dir = scratch("wall-totals");
    let e = experiment(&dir);
    let report = run_with(&e, &quiet(false), &Cheap { nan_seed: None }).expect("runs");
    let s = Summary::new(Some(&e), &report.records, 0.95);
    assert_eq!(s.wall.len(), 4, "three methods and `all`");
    let plato = &s.wall[0];
    assert_eq!(
        (plato.method.as_str(), plato.records),
        ("plato(lambda=1)", 4)
    );
    assert!((plato.total_s - 2.0).abs() < 1e-12 && (plato.fit_s - 0.4).abs() < 1e-12);
    let all = &s.wall[3];
    assert_eq!((all.method.as_str(), all.records), ("all", 12));
    assert!((all.total_s - 6.0).abs() < 1e-12 && (all.teacher_mpc_s - 1.2).abs() < 1e-12);
    let md = s.to_markdown();
    assert!(md.contains("## Wall-clock time"), "{md}");
    assert!(
        md.contains("| all | 12 | 1.2 | 1.2 | 1.2 | 1.2 | 1.2 | 6.0 |"),
        "{md}"
    );
    let text = s.wall_text();
    assert!(
        text.contains("teacher MPC (s)") && text.contains("all"),
        "{text}"
    );
}
