//! A run killed with SIGKILL right after a job's last record: resuming
//! ends with every policy present and byte-equal to an uninterrupted run's.
//!
//! The kill is real: the test re-runs this test binary as a child process
//! (`child_process_entry`, a no-op unless `PLATO_KILL_CHILD_DIR` is set)
//! that runs the tiny experiment serially, prints `KILL-POINT` right after
//! the record of the first job's last iteration is appended and then
//! waits; the parent reads that line and sends SIGKILL
//! (`std::process::Child::kill`). The other kill states (a policy missing,
//! empty, or corrupt after all records were written) are made by hand.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use plato_experiments::{ExperimentError, JobExecutor, RunOptions, TrainerExecutor, run, run_with};
use plato_experiments::{Job, RecordSink, policy_path};

use crate::common::scratch;
use crate::runner::experiment;

const CHILD_ENV: &str = "PLATO_KILL_CHILD_DIR";
const KILL_LINE: &str = "KILL-POINT";

fn options(resume: bool) -> RunOptions {
    let mut options = RunOptions::default();
    options.resume = resume;
    options.parallel = false;
    options.progress = false;
    options
}

/// The real executor, stopping the process after the first job's last
/// record was handed to the runner.
struct StopAfterFirstJob(TrainerExecutor);

impl JobExecutor for StopAfterFirstJob {
    fn run_job(
        &self,
        job: &Job<'_>,
        output: &Path,
        sink: &mut RecordSink<'_>,
    ) -> Result<(), ExperimentError> {
        let first = job.arm_index == 0 && job.seed == 3;
        let last = job.iterations - 1;
        self.0.run_job(job, output, &mut |r| {
            let at_kill_point = first && r.iteration == last;
            sink(r)?;
            if at_kill_point {
                println!("{KILL_LINE}");
                let _ = std::io::stdout().flush();
                loop {
                    std::thread::sleep(Duration::from_secs(1));
                }
            }
            Ok(())
        })
    }

    fn job_outputs_complete(&self, job: &Job<'_>, output: &Path) -> bool {
        self.0.job_outputs_complete(job, output)
    }
}

/// Runs in the child process only.
#[test]
fn child_process_entry() {
    let Some(dir) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let e = experiment(Path::new(&dir));
    let exec = StopAfterFirstJob(TrainerExecutor {
        save_policies: true,
    });
    let _ = run_with(&e, &options(false), &exec);
    panic!("the child should have been killed at the kill point");
}

/// Every policy of the experiment in `dir`, as bytes.
fn policies(dir: &Path) -> Vec<Vec<u8>> {
    let e = experiment(dir);
    let mut out = Vec::new();
    for arm in &e.arms {
        for &seed in &e.seeds {
            let p = policy_path(dir, &arm.label, seed);
            out.push(std::fs::read(&p).unwrap_or_else(|err| panic!("{}: {err}", p.display())));
        }
    }
    out
}

#[test]
fn sigkill_after_a_jobs_last_record_then_resume_restores_every_policy() {
    let reference_dir = scratch("kill-reference");
    run(&experiment(&reference_dir), &options(false)).expect("uninterrupted run");
    let reference = policies(&reference_dir);
    assert!(reference.iter().all(|p| !p.is_empty()));

    // The real kill.
    let dir = scratch("kill-sigkill");
    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args(["kill::child_process_entry", "--exact", "--nocapture"])
        .args(["--test-threads", "1"])
        .env(CHILD_ENV, &dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawns the child");
    let stdout = child.stdout.take().expect("piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if line.contains(KILL_LINE) {
                let _ = tx.send(());
                return;
            }
        }
    });
    let reached = rx.recv_timeout(Duration::from_secs(120));
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("reaped");
    assert!(reached.is_ok(), "the child never reached the kill point");
    assert!(!status.success());
    // The first job's last record is on disk, so resume will skip the job:
    // its policy must be complete already.
    let e = experiment(&dir);
    let first_policy = policy_path(&dir, &e.arms[0].label, 3);
    let text = std::fs::read(&first_policy).unwrap_or_default();
    assert_eq!(text, reference[0], "policy written before the last record");

    let resumed = run(&e, &options(true)).expect("resumes");
    assert_eq!(resumed.skipped_jobs, 1);
    assert_eq!(policies(&dir), reference);

    // Kill states made by hand: a policy missing, empty or cut short after
    // every record was written. Resume re-runs those jobs (deterministic)
    // and rewrites the same bytes; the records are unchanged.
    let p2 = policy_path(&dir, &e.arms[1].label, 4);
    std::fs::remove_file(&first_policy).expect("rm");
    std::fs::write(&p2, "").expect("truncate");
    let again = run(&e, &options(true)).expect("resumes");
    assert_eq!((again.computed, again.resume_mismatches), (0, 0));
    assert_eq!(again.regenerated_jobs, 2);
    assert_eq!(policies(&dir), reference);
    std::fs::write(&p2, &reference[3][..reference[3].len() / 2]).expect("cut");
    let again = run(&e, &options(true)).expect("resumes");
    assert_eq!(again.regenerated_jobs, 1);
    assert_eq!(policies(&dir), reference);
    // Complete policies are not regenerated.
    let again = run(&e, &options(true)).expect("resumes");
    assert_eq!((again.regenerated_jobs, again.skipped_jobs), (0, 4));
}
