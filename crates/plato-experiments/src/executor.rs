//! What runs one (method, seed) job: the [`JobExecutor`] trait and the real
//! executor, [`TrainerExecutor`].

use std::path::Path;

use plato_algos::IterationRecord;
use plato_policy::GaussianMlp;
use plato_quadrotor::Trainer;

use crate::config::Arm;
use crate::error::ExperimentError;
use crate::layout::policy_path;
use crate::records;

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
