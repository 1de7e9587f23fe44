//! Shared helpers: tiny experiment files and scratch folders.

use std::path::PathBuf;

/// A valid tiny experiment file (forest, laser) with very short flights.
pub fn tiny_toml(methods: &str) -> String {
    format!(
        r#"
name = "tiny"
world = "forest"
sensor = "laser"
iterations = 2
flight_time_s = 1.5
seeds = [3, 4]

[evaluation]
flights = 2
max_flight_time_s = 1.0

[noise]
control_rad_s = 5.0
orientation = 0.01
linear_velocity_m_s = 0.05
angular_velocity_rad_s = 0.05
sensor = 0.05

{methods}

[trainer.training]
epochs = 3

[trainer.teacher]
horizon = 8
"#
    )
}

/// Methods used by the runner tests.
pub const TWO_METHODS: &str = r#"
[[methods]]
kind = "plato"
lambda = 1.0

[[methods]]
kind = "dagger"
schedule = "one_zero"
"#;

/// A fresh scratch folder under the target dir's tmp (removed first).
pub fn scratch(name: &str) -> PathBuf {
    let base = std::env::var_os("CARGO_TARGET_TMPDIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    let dir = base.join(format!("plato-experiments-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// A synthetic record of `method`, `seed`, `iteration` with MTTF `mttf_s`.
pub fn record(
    method: &str,
    seed: u64,
    iteration: usize,
    mttf_s: f64,
) -> plato_algos::IterationRecord {
    {
        let mut r = plato_algos::IterationRecord::new(method.to_string(), seed, iteration);
        r.beta = 0.0;
        r.training_crashes = iteration;
        r.training_envelope_exits = 0;
        r.training_steps = 10;
        r.learner_fraction = 0.5;
        r.mean_task_cost = 1.0;
        r.mttf_s = mttf_s;
        r.mttf_std_s = 0.0;
        r.eval_flight_times_s = vec![mttf_s];
        r.eval_distances_m = vec![2.0];
        r.eval_completed = 0;
        r.dataset_size = iteration + 1;
        r.mean_teacher_kl = 0.0;
        r.mean_lambda = 0.0;
        r.mpc_failures = 0;
        r.label_fallbacks = 0;
        r.diagnostics = None;
        r.training_loss = 0.25;
        r.wall_time_s = 0.5;
        r.wall_teacher_mpc_s = 0.1;
        r.wall_label_mpc_s = 0.1;
        r.wall_fit_s = 0.1;
        r.wall_eval_s = 0.1;
        r.wall_other_s = 0.1;
        r
    }
}

/// A cheap deterministic executor: synthetic records (MTTF = seed +
/// iteration + arm index / 2), a NaN MTTF at iteration 0 of seed
/// `nan_seed`. Saves no policies.
pub struct Cheap {
    /// Seed whose first record has a NaN MTTF.
    pub nan_seed: Option<u64>,
}

impl plato_experiments::JobExecutor for Cheap {
    fn run_job(
        &self,
        job: &plato_experiments::Job<'_>,
        _output: &std::path::Path,
        sink: &mut plato_experiments::RecordSink<'_>,
    ) -> Result<(), plato_experiments::ExperimentError> {
        for i in 0..job.iterations {
            let mttf = job.seed as f64 + i as f64 + job.arm_index as f64 / 2.0;
            let mut r = record(&job.arm.label, job.seed, i, mttf);
            if self.nan_seed == Some(job.seed) && i == 0 {
                r.mttf_s = f64::NAN;
            }
            sink(r)?;
        }
        Ok(())
    }
}

/// Run options without progress bar or policies.
pub fn quiet(resume: bool) -> plato_experiments::RunOptions {
    let mut options = plato_experiments::RunOptions::default();
    options.resume = resume;
    options.progress = false;
    options.save_policies = false;
    options
}
