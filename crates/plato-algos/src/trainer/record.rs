//! The record of one iteration from its counters and wall-clock phases.

use std::time::Instant;

use super::Tally;
use crate::evaluation::EvalReport;
use crate::record::IterationRecord;

/// Wall-clock times of an iteration's phases besides the step counters'.
pub(super) struct Phases {
    /// When the iteration started.
    pub(super) started: Instant,
    /// Seconds spent fitting.
    pub(super) fit_s: f64,
    /// Seconds spent in the evaluation flights.
    pub(super) eval_s: f64,
}

/// The record of iteration `iteration` of `method` on `seed` from its step
/// counters, its evaluation and its phases; the caller sets `beta`, the
/// dataset size, the MPC failures, the diagnostics and the loss.
pub(super) fn iteration_record(
    method: &str,
    seed: u64,
    iteration: usize,
    tally: &Tally,
    eval: EvalReport,
    phases: Phases,
) -> IterationRecord {
    let n = tally.steps.max(1) as f64;
    let mean = |sum: f64, count: usize| {
        if count > 0 { sum / count as f64 } else { 0.0 }
    };
    let wall_time_s = phases.started.elapsed().as_secs_f64();
    let mut r = IterationRecord::new(method, seed, iteration);
    r.training_crashes = tally.crashes;
    r.training_envelope_exits = tally.envelope_exits;
    r.training_steps = tally.steps;
    r.learner_fraction = tally.learner_steps as f64 / n;
    r.mean_task_cost = tally.cost_sum / n;
    r.mttf_s = eval.mttf_s;
    r.mttf_std_s = eval.mttf_std_s;
    r.eval_flight_times_s = eval.flight_times_s;
    r.eval_distances_m = eval.distances_m;
    r.eval_completed = eval.completed;
    r.mean_teacher_kl = mean(tally.kl_sum, tally.kl_count);
    r.mean_lambda = mean(tally.lambda_sum, tally.lambda_count);
    r.label_fallbacks = tally.label_fallbacks;
    r.wall_time_s = wall_time_s;
    r.wall_teacher_mpc_s = tally.teacher_s;
    r.wall_label_mpc_s = tally.label_s;
    r.wall_fit_s = phases.fit_s;
    r.wall_eval_s = phases.eval_s;
    r.wall_other_s =
        (wall_time_s - tally.teacher_s - tally.label_s - phases.fit_s - phases.eval_s).max(0.0);
    r
}
