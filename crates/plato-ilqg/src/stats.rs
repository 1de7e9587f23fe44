//! What a solve reports: why it stopped ([`Termination`](crate::Termination)), its statistics
//! ([`SolveStats`](crate::SolveStats)) and the outcome of one iteration ([`IterationReport`]).

use serde::{Deserialize, Serialize};

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Not finished yet (stepwise use through [`Session::iterate`](crate::Session::iterate)).
    Running,
    /// An accepted step improved the objective by less than the cost
    /// tolerance.
    CostTolerance,
    /// The feed-forward step fell below the gradient tolerance.
    GradientTolerance,
    /// The backward pass predicted less improvement than the cost tolerance.
    NoExpectedImprovement,
    /// `max_iterations` reached.
    MaxIterations,
    /// The wall-time budget ran out.
    TimeBudget,
    /// The regularisation exceeded its maximum (factorisation or line search
    /// kept failing); the best plan found is kept.
    RegularisationLimit,
    /// Non-finite derivatives along the plan (the solve returned an error;
    /// the plan itself is the last finite one).
    NumericalFailure,
}

impl Termination {
    /// Whether this is one of the three convergence criteria.
    pub fn is_converged(self) -> bool {
        matches!(
            self,
            Termination::CostTolerance
                | Termination::GradientTolerance
                | Termination::NoExpectedImprovement
        )
    }
}

/// Statistics of a solve (copied into every [`MpcStep`](crate::MpcStep)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Iterations run (each: one backward pass and one line search).
    pub iterations: usize,
    /// Objective of the final plan: task cost plus the prior penalties
    /// `λ/2 Σ_t (u_t − μ_p)ᵀ Σ_p⁻¹ (u_t − μ_p)`.
    pub cost: f64,
    /// Task cost `Σ l_t + l_f` of the final plan (without prior penalties).
    pub task_cost: f64,
    /// Objective of the initial rollout.
    pub initial_cost: f64,
    /// Decrease predicted by the last backward pass for the last step tried.
    pub expected_improvement: f64,
    /// Actual decrease of the objective in the last iteration (0 if its line
    /// search failed).
    pub actual_improvement: f64,
    /// Last accepted line-search step (0 if the last line search failed).
    pub step: f64,
    /// Regularisation `μ` at the end.
    pub regularisation: f64,
    /// Backward passes abandoned because `Quu` (or its free block) was not
    /// positive definite.
    pub cholesky_failures: usize,
    /// Line searches in which no step was accepted.
    pub line_search_failures: usize,
    /// Line-search trials rejected because they produced non-finite values.
    pub non_finite_trials: usize,
    /// Simulations of the horizon (initial rollout and line-search trials).
    pub rollouts: usize,
    /// Calls of `Dynamics::step_with_jacobians` (the dominant cost).
    pub jacobian_evaluations: usize,
    /// Projected-Newton iterations of the box QPs in the last backward pass.
    pub box_qp_iterations: usize,
    /// Control dimensions without feedback (clamped by the box QPs, on a
    /// bound, or pinned at one) in the last backward pass, summed over knots.
    pub clamped: usize,
    /// Normalised feed-forward size `mean_t max_i |k_t,i| / (|u_t,i| + 1)` of
    /// the last backward pass.
    pub gradient: f64,
    /// `Σ_t KL(π_t ‖ p_t)` over the knots with a prior, in nats.
    pub kl: f64,
    /// Whether a convergence criterion was met.
    pub converged: bool,
    /// Why the solve stopped.
    pub termination: Termination,
}

impl SolveStats {
    /// The statistics before a solve: no iteration, infinite costs.
    pub(crate) fn new() -> Self {
        Self {
            iterations: 0,
            cost: f64::INFINITY,
            task_cost: f64::INFINITY,
            initial_cost: f64::INFINITY,
            expected_improvement: 0.0,
            actual_improvement: 0.0,
            step: 0.0,
            regularisation: 0.0,
            cholesky_failures: 0,
            line_search_failures: 0,
            non_finite_trials: 0,
            rollouts: 0,
            jacobian_evaluations: 0,
            box_qp_iterations: 0,
            clamped: 0,
            gradient: f64::INFINITY,
            kl: 0.0,
            converged: false,
            termination: Termination::Running,
        }
    }
}

/// What one [`Session::iterate`](crate::Session::iterate) call did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationReport {
    /// Objective after the iteration.
    pub cost: f64,
    /// Predicted decrease for the step tried last.
    pub expected_improvement: f64,
    /// Actual decrease (0 if no step was accepted).
    pub actual_improvement: f64,
    /// Accepted step (0 if none).
    pub step: f64,
    /// Regularisation after the iteration.
    pub regularisation: f64,
    /// `Some` once the solve has stopped.
    pub termination: Option<Termination>,
}
