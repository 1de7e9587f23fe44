//! The runner: parallel equals serial, resume after a kill equals an
//! uninterrupted run, configuration hash, file formats.

use std::path::Path;

use plato_algos::IterationRecord;
use plato_experiments::{CSV_FILE, JSONL_FILE};
use plato_experiments::{Experiment, ExperimentError, RunOptions, run, write_report};
use plato_experiments::{HASH_FILE, POLICY_DIR, policy_path, same_result};

use crate::common::{TWO_METHODS, scratch, tiny_toml};

/// The tiny two-method experiment writing into `out`.
pub fn experiment(out: &Path) -> Experiment {
    Experiment::from_toml_str(&tiny_toml(TWO_METHODS), "tiny")
        .expect("valid")
        .with_output(out)
}

fn options(parallel: bool, resume: bool) -> RunOptions {
    let mut options = RunOptions::default();
    options.resume = resume;
    options.parallel = parallel;
    options.progress = false;
    options
}

fn assert_same(a: &[IterationRecord], b: &[IterationRecord]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!(same_result(x, y), "records differ:\n{x:?}\n{y:?}");
    }
}

/// The jsonl file with `wall_time_s` zeroed, line by line.
fn normalised_jsonl(dir: &Path) -> Vec<String> {
    let read = plato_experiments::read_jsonl(&dir.join(JSONL_FILE)).expect("readable");
    read.records
        .into_iter()
        .map(|mut r| {
            r.clear_wall_times();
            serde_json::to_string(&r).expect("serialises")
        })
        .collect()
}

#[test]
fn parallel_run_equals_serial_run_and_resume_after_a_kill_equals_both() {
    // Uninterrupted serial run.
    let serial_dir = scratch("serial");
    let serial = run(&experiment(&serial_dir), &options(false, false)).expect("serial run");
    assert_eq!(serial.records.len(), 2 * 2 * 2);
    assert_eq!((serial.computed, serial.reused), (8, 0));
    // Canonical order: methods, seeds, iterations.
    let keys: Vec<(String, u64, usize)> = serial
        .records
        .iter()
        .map(|r| (r.method.clone(), r.seed, r.iteration))
        .collect();
    assert_eq!(keys[0], ("plato(lambda=1)".to_string(), 3, 0));
    assert_eq!(keys[1], ("plato(lambda=1)".to_string(), 3, 1));
    assert_eq!(keys[2], ("plato(lambda=1)".to_string(), 4, 0));
    assert_eq!(keys[4], ("dagger(one_zero)".to_string(), 3, 0));

    // Parallel run: same records, same files (up to wall time).
    let par_dir = scratch("parallel");
    let par = run(&experiment(&par_dir), &options(true, false)).expect("parallel run");
    assert_same(&serial.records, &par.records);
    assert_eq!(normalised_jsonl(&serial_dir), normalised_jsonl(&par_dir));

    // A killed run: the first 3 records and half of the 4th line survive
    // (the 3rd record completes job (plato, seed 3) and starts (plato, seed 4)).
    let killed_dir = scratch("killed");
    let uninterrupted = std::fs::read_to_string(serial_dir.join(JSONL_FILE)).expect("jsonl");
    let lines: Vec<&str> = uninterrupted.lines().collect();
    let mut partial = lines[..3].join("\n");
    partial.push('\n');
    partial.push_str(&lines[3][..lines[3].len() / 2]);
    std::fs::write(killed_dir.join(JSONL_FILE), partial).expect("write");
    std::fs::copy(serial_dir.join(HASH_FILE), killed_dir.join(HASH_FILE)).expect("copy hash");
    // The complete job's policy was written before its last record.
    let done_policy = policy_path(&killed_dir, "plato(lambda=1)", 3);
    std::fs::create_dir_all(done_policy.parent().expect("dir")).expect("mkdir");
    std::fs::copy(policy_path(&serial_dir, "plato(lambda=1)", 3), &done_policy).expect("copy");
    let resumed = run(&experiment(&killed_dir), &options(true, true)).expect("resumed run");
    assert!(resumed.dropped_partial_line);
    assert_eq!((resumed.reused, resumed.computed), (3, 5));
    assert_eq!(resumed.skipped_jobs, 1, "job (plato, seed 3) was complete");
    assert_eq!(
        resumed.resume_mismatches, 0,
        "the re-run of the partial job is deterministic"
    );
    assert_same(&serial.records, &resumed.records);
    assert_eq!(normalised_jsonl(&serial_dir), normalised_jsonl(&killed_dir));
    // The CSV was rebuilt: header + one line per record.
    let csv = std::fs::read_to_string(killed_dir.join(CSV_FILE)).expect("csv");
    assert_eq!(csv.lines().count(), 1 + 8);
    assert!(csv.starts_with("method,seed,iteration,"));

    // Resuming a complete run does nothing.
    let again = run(&experiment(&killed_dir), &options(true, true)).expect("no-op resume");
    assert_eq!(
        (again.reused, again.computed, again.skipped_jobs),
        (8, 0, 4)
    );

    // Policies were saved and make a flight picture; the report is written.
    let e = experiment(&serial_dir);
    assert!(policy_path(&serial_dir, "plato(lambda=1)", 3).is_file());
    let report = write_report(&e, &serial.records, Some(("plato(lambda=1)", 3))).expect("report");
    for f in ["summary.md", "mttf.svg", "crashes.svg", "flight.svg"] {
        let text = std::fs::read_to_string(serial_dir.join(f)).expect(f);
        assert!(!text.is_empty(), "{f}");
    }
    let flight = report.flight.expect("flown");
    assert!(flight.positions.len() >= 2);
    assert!(flight.flight_time_s > 0.0 && flight.flight_time_s <= 1.0 + 1e-9);
    let svg = std::fs::read_to_string(serial_dir.join("flight.svg")).expect("svg");
    assert!(
        svg.contains("<svg") && svg.contains("polyline"),
        "path drawn"
    );
}

#[test]
fn resuming_with_another_configuration_is_refused() {
    let dir = scratch("mismatch");
    let one_iteration = tiny_toml(TWO_METHODS)
        .replace("iterations = 2", "iterations = 1")
        .replace("seeds = [3, 4]", "seeds = [3]");
    let e = Experiment::from_toml_str(&one_iteration, "t")
        .expect("valid")
        .with_output(&dir);
    run(&e, &options(true, false)).expect("first run");
    let other = Experiment::from_toml_str(&one_iteration.replace("epochs = 3", "epochs = 2"), "t")
        .expect("valid")
        .with_output(&dir);
    match run(&other, &options(true, true)) {
        Err(ExperimentError::ConfigMismatch {
            stored, current, ..
        }) => {
            assert_ne!(stored, current)
        }
        other => panic!("expected a configuration mismatch, got {other:?}"),
    }
    // Without --resume the folder is started afresh.
    let fresh = run(&other, &options(true, false)).expect("fresh run");
    assert_eq!((fresh.reused, fresh.computed), (0, 2));
    assert!(dir.join(POLICY_DIR).is_dir());
}

#[test]
fn records_without_a_hash_are_not_resumed() {
    let dir = scratch("nohash");
    std::fs::write(dir.join(JSONL_FILE), "").expect("write");
    let e = experiment(&dir).with_seed_count(1).expect("ok");
    // An empty records file and no hash: nothing to protect, resume starts.
    let line = {
        let one = tiny_toml(TWO_METHODS).replace("iterations = 2", "iterations = 1");
        let e1 = Experiment::from_toml_str(&one, "t")
            .expect("ok")
            .with_output(&dir);
        let _ = e1;
        "{\"not\": \"a record\"}\n{\"still\": \"not\"}\n"
    };
    std::fs::write(dir.join(JSONL_FILE), line).expect("write");
    match run(&e, &options(true, true)) {
        Err(ExperimentError::Records { line, .. }) => assert_eq!(line, 1),
        Err(ExperimentError::ConfigMismatch { .. }) => {}
        other => panic!("expected an error, got {other:?}"),
    }
}

/// A cheap deterministic executor: MTTF = seed + iteration; fails on one job.
struct Synthetic {
    fail_label: &'static str,
    fail_seed: u64,
}

impl plato_experiments::JobExecutor for Synthetic {
    fn run_job(
        &self,
        job: &plato_experiments::Job<'_>,
        _output: &Path,
        sink: &mut plato_experiments::RecordSink<'_>,
    ) -> Result<(), ExperimentError> {
        for i in 0..job.iterations {
            if job.arm.label == self.fail_label && job.seed == self.fail_seed && i == 1 {
                return Err(ExperimentError::Job {
                    label: job.arm.label.clone(),
                    seed: job.seed,
                    source: Box::new(plato_algos::AlgoError::component_message(
                        "test",
                        "synthetic failure",
                    )),
                });
            }
            sink({
                let mut r = IterationRecord::new(job.arm.label.clone(), job.seed, i);
                r.beta = 0.0;
                r.training_crashes = i;
                r.training_envelope_exits = 0;
                r.training_steps = 1;
                r.learner_fraction = 0.0;
                r.mean_task_cost = 0.0;
                r.mttf_s = job.seed as f64 + i as f64;
                r.mttf_std_s = 0.0;
                r.eval_flight_times_s = vec![job.seed as f64 + i as f64];
                r.eval_distances_m = vec![0.0];
                r.eval_completed = 0;
                r.dataset_size = i + 1;
                r.mean_teacher_kl = 0.0;
                r.mpc_failures = 0;
                r.label_fallbacks = 0;
                r.mean_lambda = 0.0;
                r.diagnostics = None;
                r.training_loss = 0.0;
                r.wall_time_s = 0.0;
                r.wall_teacher_mpc_s = 0.0;
                r.wall_label_mpc_s = 0.0;
                r.wall_fit_s = 0.0;
                r.wall_eval_s = 0.0;
                r.wall_other_s = 0.0;
                r
            })?;
        }
        Ok(())
    }
}

#[test]
fn a_failing_job_is_reported_and_the_other_jobs_records_are_kept() {
    let dir = scratch("failing");
    let e = experiment(&dir);
    let exec = Synthetic {
        fail_label: "dagger(one_zero)",
        fail_seed: 4,
    };
    let err = plato_experiments::run_with(&e, &options(true, false), &exec).expect_err("fails");
    assert!(err.to_string().contains("synthetic failure"), "{err}");
    assert!(err.to_string().contains("seed 4"), "{err}");
    let stored = plato_experiments::read_jsonl(&dir.join(JSONL_FILE)).expect("readable");
    // 3 complete jobs of 2 iterations + the first iteration of the failed one.
    assert_eq!(stored.records.len(), 7);
    // Resuming with a working executor completes only what is missing.
    let fixed = Synthetic {
        fail_label: "none",
        fail_seed: 0,
    };
    let report = plato_experiments::run_with(&e, &options(false, true), &fixed).expect("resumes");
    assert_eq!(
        (report.reused, report.computed, report.skipped_jobs),
        (7, 1, 3)
    );
    assert_eq!(report.resume_mismatches, 0);
    assert_eq!(report.records.len(), 8);
}
