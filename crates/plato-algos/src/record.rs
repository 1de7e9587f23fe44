//! Results: one record per training iteration, and evaluation summaries.

use serde::{Deserialize, Serialize};

use crate::diagnostics::DiagnosticsReport;

/// Outcome of evaluating one policy: `M` flights of the learned policy alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalReport {
    /// Flight time of each evaluation flight until its first failure, capped
    /// at the maximum flight time, in seconds.
    pub flight_times_s: Vec<f64>,
    /// Distance flown along the track (+x) in each flight, in metres.
    pub distances_m: Vec<f64>,
    /// Number of flights that reached the cap without failing.
    pub completed: usize,
    /// Mean time to failure (mean of `flight_times_s`), in seconds.
    pub mttf_s: f64,
    /// Sample standard deviation of `flight_times_s` (0 for one flight), in seconds.
    pub mttf_std_s: f64,
    /// Mean of `distances_m`, in metres.
    pub mean_distance_m: f64,
}

impl EvalReport {
    /// Summarises per-flight results.
    pub fn from_flights(flight_times_s: Vec<f64>, distances_m: Vec<f64>, cap_s: f64) -> Self {
        let (mttf_s, mttf_std_s) = mean_std(&flight_times_s);
        let (mean_distance_m, _) = mean_std(&distances_m);
        let completed = flight_times_s
            .iter()
            .filter(|&&t| t >= cap_s - 1e-9)
            .count();
        EvalReport {
            flight_times_s,
            distances_m,
            completed,
            mttf_s,
            mttf_std_s,
            mean_distance_m,
        }
    }
}

/// Mean and sample standard deviation (`n − 1` denominator; 0 if `n < 2`).
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IterationRecord {
    /// [`Method::name`](crate::Method::name) of the method.
    pub method: String,
    /// Seed of the run.
    pub seed: u64,
    /// Iteration index `i`, from 0.
    pub iteration: usize,
    /// Mixing weight `β_i` used in this iteration (1 for supervised, 0 for
    /// PLATO and MPC-GPS).
    pub beta: f64,
    /// Crashes (collisions with an obstacle or the ground, non-finite state)
    /// during this iteration's training flight.
    pub training_crashes: usize,
    /// Times the training flight left the flight envelope (above the
    /// ceiling or too far from the track) without a collision; counted
    /// apart from crashes, the vehicle is reset the same way.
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
    /// Per-flight distance along the track (+x), in metres.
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
    /// ([`TrainerConfig::diagnostics`](crate::TrainerConfig::diagnostics)).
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
