//! The max-entropy iLQG solver.

use std::time::Instant;

use nalgebra::{SMatrix, SVector};
use plato_dynamics::Dynamics;
use serde::{Deserialize, Serialize};

use crate::config::IlqgConfig;
use crate::controller::LinearGaussianController;
use crate::cost::{Cost, StageExpansion, TerminalExpansion};
use crate::error::IlqgError;
use crate::prior::{KlPrior, gaussian_kl, spd_inverse};
use crate::problem::Problem;

mod backward;
mod forward;
mod session;

use backward::Backward;
pub use session::Session;

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Not finished yet (stepwise use through [`Session::iterate`]).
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
    /// Control dimensions without feedback (clamped by the box QPs, or on a
    /// bound) in the last backward pass, summed over knots.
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
    fn new() -> Self {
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

/// What one [`Session::iterate`] call did.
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

/// A locally optimal plan and its linear-Gaussian controller
/// `u_t ~ N(controls[t] + gains[t] (x ⊖ states[t]), covariances[t])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution<const NX: usize, const NDX: usize, const NU: usize> {
    /// Nominal states `x̄_0 .. x̄_T` (`T + 1`).
    pub states: Vec<SVector<f64, NX>>,
    /// Nominal controls `ū_0 .. ū_{T−1}` (`T`), inside the control box.
    pub controls: Vec<SVector<f64, NU>>,
    /// Feedback gains `K_t` (`NU × NDX`) of the last backward pass; rows of
    /// clamped controls are zero.
    pub gains: Vec<SMatrix<f64, NU, NDX>>,
    /// Feed-forward steps `k_t` of the last backward pass (the search
    /// direction that produced the final plan).
    pub feedforward: Vec<SVector<f64, NU>>,
    /// Controller covariances `Σ_t = (α + λ_t) Q̃uu,t⁻¹` (squared control
    /// units).
    pub covariances: Vec<SMatrix<f64, NU, NU>>,
    /// Control dimensions without feedback at each knot (zero rows of
    /// `gains`): clamped by the box QP, or free but sitting on a bound.
    pub clamped: Vec<[bool; NU]>,
    /// Statistics.
    pub stats: SolveStats,
}

impl<const NX: usize, const NDX: usize, const NU: usize> Solution<NX, NDX, NU> {
    pub(crate) fn new(horizon: usize) -> Self {
        Self {
            states: vec![SVector::zeros(); horizon + 1],
            controls: vec![SVector::zeros(); horizon],
            gains: vec![SMatrix::zeros(); horizon],
            feedforward: vec![SVector::zeros(); horizon],
            covariances: vec![SMatrix::zeros(); horizon],
            clamped: vec![[false; NU]; horizon],
            stats: SolveStats::new(),
        }
    }

    /// Number of control knots `T`.
    pub fn horizon(&self) -> usize {
        self.controls.len()
    }

    /// Copies `other` (same horizon) into `self` without allocating.
    pub(crate) fn copy_from(&mut self, other: &Self) {
        self.states.copy_from_slice(&other.states);
        self.controls.copy_from_slice(&other.controls);
        self.gains.copy_from_slice(&other.gains);
        self.feedforward.copy_from_slice(&other.feedforward);
        self.covariances.copy_from_slice(&other.covariances);
        self.clamped.copy_from_slice(&other.clamped);
        self.stats = other.stats;
    }

    /// Controller mean `ū_t + K_t (x ⊖ x̄_t)` at knot `t` (not clamped).
    /// `t` is clamped to `T − 1`.
    pub fn mean<D>(&self, dynamics: &D, t: usize, x: &SVector<f64, NX>) -> SVector<f64, NU>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let t = t.min(self.controls.len().saturating_sub(1));
        self.controls[t] + self.gains[t] * dynamics.difference(&self.states[t], x)
    }

    /// A copy of the plan as a [`LinearGaussianController`].
    pub fn controller(&self) -> LinearGaussianController<NX, NDX, NU> {
        LinearGaussianController::from_solution(self)
    }
}

/// Max-entropy iLQG (iterative LQR with Gauss–Newton expansions) with box
/// control limits and a KL prior; see the crate docs for the objective.
///
/// All buffers are allocated in [`Ilqg::new`] for a fixed horizon; solves do
/// not allocate.
#[derive(Debug, Clone)]
pub struct Ilqg<const NX: usize, const NDX: usize, const NU: usize> {
    config: IlqgConfig,
    horizon: usize,
    pub(crate) sol: Solution<NX, NDX, NU>,
    // Derivatives along the nominal plan.
    fx: Vec<SMatrix<f64, NDX, NDX>>,
    fu: Vec<SMatrix<f64, NDX, NU>>,
    exp: Vec<StageExpansion<NDX, NU>>,
    term: TerminalExpansion<NDX>,
    // Line-search trial (swapped with the nominal on acceptance).
    t_states: Vec<SVector<f64, NX>>,
    t_controls: Vec<SVector<f64, NU>>,
    t_fx: Vec<SMatrix<f64, NDX, NDX>>,
    t_fu: Vec<SMatrix<f64, NDX, NU>>,
    t_exp: Vec<StageExpansion<NDX, NU>>,
    t_term: TerminalExpansion<NDX>,
    // Backward-pass output (swapped into the solution on success).
    b_gains: Vec<SMatrix<f64, NU, NDX>>,
    b_ff: Vec<SVector<f64, NU>>,
    b_clamped: Vec<[bool; NU]>,
    b_quu: Vec<SMatrix<f64, NU, NU>>,
    b_quu_reg: Vec<SMatrix<f64, NU, NU>>,
    quu: Vec<SMatrix<f64, NU, NU>>,
    quu_reg: Vec<SMatrix<f64, NU, NU>>,
    has_backward: bool,
    // Whether `fx`, `fu`, `exp`, `term` belong to the nominal plan.
    derivatives: bool,
    // Whether the trial buffers hold derivatives.
    t_derivatives: bool,
    // Per knot: `fx[t]`, `fu[t]` and `states[t + 1]` are the exact step of
    // `(states[t], controls[t])` (shifted along with the plan by the MPC).
    pub(crate) jac_valid: Vec<bool>,
    // Scalars of the current solve.
    x0: SVector<f64, NX>,
    cost: f64,
    task_cost: f64,
    t_task_cost: f64,
    reg: f64,
    dv1: f64,
    dv2: f64,
    pub(crate) budget_override: Option<usize>,
    pub(crate) reg_override: Option<f64>,
}

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// Solver for `horizon >= 1` control knots (`horizon + 1` states).
    pub fn new(horizon: usize, config: IlqgConfig) -> Result<Self, IlqgError> {
        if horizon == 0 {
            return Err(IlqgError::InvalidParameter {
                field: "horizon",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        config.validate()?;
        let t = horizon;
        Ok(Self {
            config,
            horizon,
            sol: Solution::new(t),
            fx: vec![SMatrix::zeros(); t],
            fu: vec![SMatrix::zeros(); t],
            exp: vec![StageExpansion::zeros(); t],
            term: TerminalExpansion::zeros(),
            t_states: vec![SVector::zeros(); t + 1],
            t_controls: vec![SVector::zeros(); t],
            t_fx: vec![SMatrix::zeros(); t],
            t_fu: vec![SMatrix::zeros(); t],
            t_exp: vec![StageExpansion::zeros(); t],
            t_term: TerminalExpansion::zeros(),
            b_gains: vec![SMatrix::zeros(); t],
            b_ff: vec![SVector::zeros(); t],
            b_clamped: vec![[false; NU]; t],
            b_quu: vec![SMatrix::zeros(); t],
            b_quu_reg: vec![SMatrix::zeros(); t],
            quu: vec![SMatrix::zeros(); t],
            quu_reg: vec![SMatrix::zeros(); t],
            has_backward: false,
            derivatives: false,
            t_derivatives: false,
            jac_valid: vec![false; t],
            x0: SVector::zeros(),
            cost: f64::INFINITY,
            task_cost: f64::INFINITY,
            t_task_cost: f64::INFINITY,
            reg: 0.0,
            dv1: 0.0,
            dv2: 0.0,
            budget_override: None,
            reg_override: None,
        })
    }

    /// Number of control knots `T`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The configuration.
    pub fn config(&self) -> &IlqgConfig {
        &self.config
    }

    /// Replaces the configuration (validated).
    pub fn set_config(&mut self, config: IlqgConfig) -> Result<(), IlqgError> {
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// The current plan (the last solution, or the plan being improved in
    /// stepwise use). Covariances and `stats.kl` are updated by
    /// [`Session::finish`] (which [`Session::run`] and
    /// [`solve`](Self::solve) call).
    pub fn solution(&self) -> &Solution<NX, NDX, NU> {
        &self.sol
    }

    /// Solves `problem` from `x0`, starting from `initial_controls` (length
    /// `T`, clamped into the box) or, if `None`, from the dynamics' nominal
    /// control at every knot.
    ///
    /// The same as [`start`](Self::start) followed by [`Session::run`]; use
    /// those to watch or stop the iterations. A problem without a KL prior
    /// is [`Problem::without_prior`].
    ///
    /// Returns the plan, its controller and statistics. Errors: invalid
    /// arguments, a non-finite initial rollout, a backward pass that fails in
    /// the first iteration even at the largest regularisation, or non-finite
    /// derivatives. Hitting the iteration, time or regularisation limit is
    /// not an error (see [`SolveStats::termination`]).
    pub fn solve<D, C, P>(
        &mut self,
        problem: Problem<'_, D, C, P>,
        x0: &SVector<f64, NX>,
        initial_controls: Option<&[SVector<f64, NU>]>,
    ) -> Result<&Solution<NX, NDX, NU>, IlqgError>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        self.start(problem, x0, initial_controls)?.run()
    }

    /// Shifts the cached Jacobians along with a plan shifted by one knot.
    pub(crate) fn shift_derivatives(&mut self) {
        self.fx.rotate_left(1);
        self.fu.rotate_left(1);
        self.jac_valid.rotate_left(1);
        if let Some(last) = self.jac_valid.last_mut() {
            *last = false;
        }
    }

    /// Forgets every cached derivative (after the plan was replaced).
    pub(crate) fn invalidate_derivatives(&mut self) {
        self.derivatives = false;
        self.jac_valid.fill(false);
    }

    fn accept_trial(&mut self, total: f64) {
        self.derivatives = self.t_derivatives;
        self.jac_valid.fill(self.t_derivatives);
        std::mem::swap(&mut self.sol.states, &mut self.t_states);
        std::mem::swap(&mut self.sol.controls, &mut self.t_controls);
        std::mem::swap(&mut self.fx, &mut self.t_fx);
        std::mem::swap(&mut self.fu, &mut self.t_fu);
        std::mem::swap(&mut self.exp, &mut self.t_exp);
        std::mem::swap(&mut self.term, &mut self.t_term);
        self.cost = total;
        self.task_cost = self.t_task_cost;
    }

    fn max_iterations(&self) -> usize {
        self.budget_override.unwrap_or(self.config.max_iterations)
    }

    fn increase_reg(&mut self) -> bool {
        let r = &self.config.regularisation;
        self.reg = (self.reg * r.factor).max(r.min);
        self.reg <= r.max
    }

    fn decrease_reg(&mut self) {
        let r = &self.config.regularisation;
        self.reg /= r.factor;
        if self.reg < r.min {
            self.reg = 0.0;
        }
    }

    fn stop(&mut self, why: Termination) {
        self.sol.stats.termination = why;
        self.sol.stats.converged = why.is_converged();
    }

    fn report(&self) -> IterationReport {
        let s = &self.sol.stats;
        IterationReport {
            cost: self.cost,
            expected_improvement: s.expected_improvement,
            actual_improvement: s.actual_improvement,
            step: s.step,
            regularisation: self.reg,
            termination: (s.termination != Termination::Running).then_some(s.termination),
        }
    }

    /// One iteration of [`Session::iterate`] (see there) of the solve
    /// started at `started`.
    fn iterate<D, C, P>(
        &mut self,
        problem: &Problem<'_, D, C, P>,
        started: Instant,
    ) -> Result<IterationReport, IlqgError>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        if self.sol.stats.termination != Termination::Running {
            return Ok(self.report());
        }
        if !self.derivatives {
            // The nominal plan came from a simulation-only trial. Within a
            // session that trial was the last budgeted iteration (the
            // session's exclusive borrow keeps `set_config` out), so this is
            // a safeguard: differentiate the plan now.
            self.nominal_derivatives(problem);
        }
        // Backward pass, raising the regularisation until it factors.
        loop {
            match self.backward(problem.dynamics) {
                Backward::Ok => break,
                Backward::NonFinite(knot) => {
                    self.stop(Termination::NumericalFailure);
                    return Err(IlqgError::NonFinite {
                        stage: "backward pass",
                        knot,
                    });
                }
                Backward::Indefinite(knot) => {
                    self.sol.stats.cholesky_failures += 1;
                    if !self.increase_reg() {
                        self.reg = self.config.regularisation.max;
                        self.sol.stats.regularisation = self.reg;
                        if !self.has_backward {
                            self.stop(Termination::RegularisationLimit);
                            return Err(IlqgError::BackwardPassFailed {
                                knot,
                                regularisation: self.reg,
                            });
                        }
                        self.stop(Termination::RegularisationLimit);
                        return Ok(self.report());
                    }
                }
            }
        }
        self.has_backward = true;
        std::mem::swap(&mut self.sol.gains, &mut self.b_gains);
        std::mem::swap(&mut self.sol.feedforward, &mut self.b_ff);
        std::mem::swap(&mut self.sol.clamped, &mut self.b_clamped);
        std::mem::swap(&mut self.quu, &mut self.b_quu);
        std::mem::swap(&mut self.quu_reg, &mut self.b_quu_reg);

        let cfg = self.config;
        let tolerance = cfg.cost_tolerance_absolute + cfg.cost_tolerance_relative * self.cost.abs();
        let gradient = self.gradient_measure();
        self.sol.stats.gradient = gradient;
        let full_expected = -(self.dv1 + 0.5 * self.dv2);
        self.sol.stats.iterations += 1;
        if gradient < cfg.gradient_tolerance {
            self.sol.stats.expected_improvement = full_expected;
            self.sol.stats.actual_improvement = 0.0;
            self.sol.stats.step = 0.0;
            self.stop(Termination::GradientTolerance);
            return Ok(self.report());
        }
        if full_expected <= tolerance {
            self.sol.stats.expected_improvement = full_expected;
            self.sol.stats.actual_improvement = 0.0;
            self.sol.stats.step = 0.0;
            self.stop(Termination::NoExpectedImprovement);
            return Ok(self.report());
        }

        // Backtracking line search with the Armijo test.
        let ls = cfg.line_search;
        let mut alpha = ls.initial_step;
        let mut accepted = None;
        let mut expected = 0.0;
        // The first trial computes the derivatives on the fly (an accepted
        // trial then needs no extra pass); later trials, and every trial of
        // the last budgeted iteration, only simulate, and an accepted one gets
        // its derivatives afterwards if they are still needed.
        let last_iteration = self.sol.stats.iterations >= self.max_iterations();
        let mut fused = !last_iteration;
        while alpha >= ls.min_step {
            let (trial, bad) = self.forward(problem, alpha, fused);
            let trial_fused = fused;
            fused = false;
            expected = -(alpha * self.dv1 + 0.5 * alpha * alpha * self.dv2);
            if bad.is_some() {
                self.sol.stats.non_finite_trials += 1;
            } else {
                let actual = self.cost - trial;
                if actual > 0.0 && actual >= ls.armijo * expected {
                    accepted = Some((alpha, trial, actual, trial_fused));
                    break;
                }
            }
            alpha *= ls.factor;
        }
        self.sol.stats.expected_improvement = expected;
        match accepted {
            Some((alpha, trial, actual, trial_fused)) => {
                let converged = actual <= tolerance;
                if !trial_fused && !last_iteration && !converged {
                    self.trial_derivatives(problem);
                    self.t_derivatives = true;
                }
                self.accept_trial(trial);
                self.decrease_reg();
                let s = &mut self.sol.stats;
                s.actual_improvement = actual;
                s.step = alpha;
                s.cost = self.cost;
                s.task_cost = self.task_cost;
                s.regularisation = self.reg;
                if converged {
                    self.stop(Termination::CostTolerance);
                    return Ok(self.report());
                }
            }
            None => {
                let s = &mut self.sol.stats;
                s.line_search_failures += 1;
                s.actual_improvement = 0.0;
                s.step = 0.0;
                if !self.increase_reg() {
                    self.reg = cfg.regularisation.max;
                    self.sol.stats.regularisation = self.reg;
                    self.stop(Termination::RegularisationLimit);
                    return Ok(self.report());
                }
                self.sol.stats.regularisation = self.reg;
            }
        }
        if self.sol.stats.iterations >= self.max_iterations() {
            self.stop(Termination::MaxIterations);
        } else if let Some(budget) = cfg.time_budget
            && started.elapsed().as_secs_f64() >= budget
        {
            self.stop(Termination::TimeBudget);
        }
        Ok(self.report())
    }

    /// Covariances and KL statistic of the current plan: the work of
    /// [`Session::finish`] (see there).
    fn finish<D, C, P>(&mut self, problem: &Problem<'_, D, C, P>)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let &Problem {
            dynamics,
            prior,
            lambda,
            ..
        } = problem;
        let alpha = self.config.temperature;
        let mut kl = 0.0;
        for t in 0..self.horizon {
            let term = prior.term(t);
            let weight = alpha + if term.is_some() { lambda } else { 0.0 };
            let cov = if !self.has_backward || weight == 0.0 {
                SMatrix::zeros()
            } else {
                spd_inverse(&self.quu[t])
                    .or_else(|| spd_inverse(&self.quu_reg[t]))
                    .map(|inv| inv * weight)
                    .unwrap_or_else(SMatrix::zeros)
            };
            self.sol.covariances[t] = cov;
            if let Some(term) = term {
                let mu_p = term.mean_at(dynamics, &self.sol.states[t]);
                kl += gaussian_kl(&self.sol.controls[t], &cov, &mu_p, term.covariance);
            }
        }
        self.sol.stats.kl = kl;
        self.sol.stats.cost = self.cost;
        self.sol.stats.task_cost = self.task_cost;
        self.sol.stats.regularisation = self.reg;
    }

    fn gradient_measure(&self) -> f64 {
        let mut sum = 0.0;
        for (k, u) in self.sol.feedforward.iter().zip(self.sol.controls.iter()) {
            let mut m: f64 = 0.0;
            for i in 0..NU {
                m = m.max(k[i].abs() / (u[i].abs() + 1.0));
            }
            sum += m;
        }
        sum / self.horizon as f64
    }
}
