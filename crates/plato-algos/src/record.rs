//! Results: one record per training iteration ([`IterationRecord`]).

use serde::{Deserialize, Serialize};

use crate::diagnostics::DiagnosticsReport;

/// Everything measured in one training iteration `i` (0-based).
///
/// Indexing: record `i` describes the data collection of iteration `i`
/// (flown with the learner `π_θ_i` that was trained on iterations `0..i`;
/// `π_θ_0` is the untrained network) and then evaluates the policy
/// `π_θ_{i+1}` obtained by retraining on the aggregated dataset at the end of
/// that iteration. So record 0 evaluates the policy after one round of
/// (supervised) data, as in the paper's plots whose first point is the
/// policy trained at the first iteration.
///
/// Every field except the `wall_` ones is a deterministic function of
/// (configuration, method, seed).
///
/// Only the library builds complete records; a user's code starts one with
/// [`IterationRecord::new`] and sets the fields it needs:
///
/// ```
/// let mut record = plato_algos::IterationRecord::new("my_method", 7, 2);
/// record.mttf_s = 12.5;
/// record.training_crashes = 1;
/// assert_eq!((record.seed, record.iteration), (7, 2));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct IterationRecord {
    /// [`TrainingMethod::name`](crate::TrainingMethod::name) of the method
    /// (or the experiment's label for it).
    pub method: String,
    /// Seed of the run.
    pub seed: u64,
    /// Iteration index `i`, from 0.
    pub iteration: usize,
    /// [`TrainingMethod::beta`](crate::TrainingMethod::beta) of this
    /// iteration (DAgger's mixing weight; 1 for supervised, 0 for PLATO and
    /// MPC-GPS).
    pub beta: f64,
    /// Crashes ([`Failure::Crash`](crate::Failure::Crash): collisions,
    /// non-finite states) during this iteration's training flight.
    pub training_crashes: usize,
    /// Times the training flight left the allowed region without a
    /// collision ([`Failure::LeftEnvelope`](crate::Failure::LeftEnvelope));
    /// counted apart from crashes, the robot is respawned the same way.
    #[serde(default)]
    pub training_envelope_exits: usize,
    /// Control steps flown in this iteration.
    pub training_steps: usize,
    /// Fraction of this iteration's steps that executed the learner's action.
    pub learner_fraction: f64,
    /// Mean task cost per control step of the executed trajectory (the
    /// quantity whose rise the paper uses to choose `λ`).
    pub mean_task_cost: f64,
    /// Mean time to failure of the evaluation flights, in seconds.
    pub mttf_s: f64,
    /// Sample standard deviation of the evaluation flight times, in seconds.
    pub mttf_std_s: f64,
    /// Per-flight evaluation times (capped), in seconds.
    pub eval_flight_times_s: Vec<f64>,
    /// Per-flight progress ([`Task::progress_m`](crate::Task::progress_m)), in metres.
    pub eval_distances_m: Vec<f64>,
    /// Evaluation flights that reached the cap.
    pub eval_completed: usize,
    /// Samples in the aggregated dataset after this iteration.
    pub dataset_size: usize,
    /// Mean of `KL(π_λ ‖ π_θ)` (first control, nats) over the steps of this
    /// iteration at which an adaptive teacher with `λ > 0` was solved against
    /// a fitted learner; 0 where there was none (supervised, DAgger,
    /// `λ = 0`, the first iteration).
    pub mean_teacher_kl: f64,
    /// PLATO's mean KL weight `λ` over the steps at which its adaptive
    /// teacher was solved as an MPC (the method's `λ` unless
    /// [`LambdaAdaptation`](crate::LambdaAdaptation) is on); 0 for the other
    /// methods and where there was no such step.
    #[serde(default)]
    pub mean_lambda: f64,
    /// MPC solves that needed a numerical recovery (plato-ilqg's recovery
    /// count) in this iteration, over all solves.
    pub mpc_failures: usize,
    /// PLATO label solves (KL-free iLQG from the teacher's plan) that made
    /// no progress, did not converge or failed, so the step was labelled by
    /// a cold expert MPC solve instead (0 for the other methods).
    #[serde(default)]
    pub label_fallbacks: usize,
    /// Learning diagnostics, when enabled
    /// ([`LoopConfig::diagnostics`](crate::LoopConfig::diagnostics)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnostics: Option<DiagnosticsReport>,
    /// Final training loss reported by the policy fit (weighted Euclidean).
    pub training_loss: f64,
    /// Wall-clock time of the iteration (training flight, fit, evaluation),
    /// in seconds. Not reproducible, like every `wall_` field.
    pub wall_time_s: f64,
    /// Part of `wall_time_s` spent in the teacher's MPC solves (`π_λ`, or
    /// MPC-GPS's augmented MPC), in seconds.
    #[serde(default)]
    pub wall_teacher_mpc_s: f64,
    /// Part of `wall_time_s` spent in the label solves (`π*`: the expert MPC
    /// or the KL-free label iLQG), in seconds.
    #[serde(default)]
    pub wall_label_mpc_s: f64,
    /// Part of `wall_time_s` spent fitting the learner, in seconds.
    #[serde(default)]
    pub wall_fit_s: f64,
    /// Part of `wall_time_s` spent in the evaluation flights, in seconds.
    #[serde(default)]
    pub wall_eval_s: f64,
    /// The rest of `wall_time_s` (sensing, learner queries, simulation,
    /// bookkeeping), in seconds.
    #[serde(default)]
    pub wall_other_s: f64,
}

impl IterationRecord {
    /// A record of iteration `iteration` of `method` on seed `seed` with
    /// every measurement zero (empty flight lists, no diagnostics).
    pub fn new(method: impl Into<String>, seed: u64, iteration: usize) -> Self {
        IterationRecord {
            method: method.into(),
            seed,
            iteration,
            beta: 0.0,
            training_crashes: 0,
            training_envelope_exits: 0,
            training_steps: 0,
            learner_fraction: 0.0,
            mean_task_cost: 0.0,
            mttf_s: 0.0,
            mttf_std_s: 0.0,
            eval_flight_times_s: Vec::new(),
            eval_distances_m: Vec::new(),
            eval_completed: 0,
            dataset_size: 0,
            mean_teacher_kl: 0.0,
            mean_lambda: 0.0,
            mpc_failures: 0,
            label_fallbacks: 0,
            diagnostics: None,
            training_loss: 0.0,
            wall_time_s: 0.0,
            wall_teacher_mpc_s: 0.0,
            wall_label_mpc_s: 0.0,
            wall_fit_s: 0.0,
            wall_eval_s: 0.0,
            wall_other_s: 0.0,
        }
    }

    /// Training failures of this iteration: crashes plus envelope exits.
    pub fn training_failures(&self) -> usize {
        self.training_crashes + self.training_envelope_exits
    }

    /// Sets every wall-clock field (`wall_time_s` and the `wall_` phase
    /// split) to zero: what is left is reproducible from (configuration,
    /// method, seed), so two runs can be compared with `==`.
    pub fn clear_wall_times(&mut self) {
        self.wall_time_s = 0.0;
        self.wall_teacher_mpc_s = 0.0;
        self.wall_label_mpc_s = 0.0;
        self.wall_fit_s = 0.0;
        self.wall_eval_s = 0.0;
        self.wall_other_s = 0.0;
    }
}
