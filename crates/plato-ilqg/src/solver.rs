//! The max-entropy iLQG solver: its buffers, construction and the
//! one-call [`Ilqg::solve`](crate::Ilqg::solve). The child modules add the stepwise session,
//! one iteration in phases, the backward and forward passes and the final
//! covariances.

use nalgebra::{SMatrix, SVector};
use plato_dynamics::Dynamics;

use crate::config::IlqgConfig;
use crate::cost::{Cost, StageExpansion, TerminalExpansion};
use crate::error::IlqgError;
use crate::prior::KlPrior;
use crate::problem::Problem;
use crate::solution::Solution;
use crate::stats::{IterationReport, Termination};

mod backward;
mod finish;
mod forward;
mod iteration;
pub(crate) mod session;

/// A control pinned at a bound, or not.
///
/// When the smallest trial of a failed line search clamped the feedback of
/// a control (typically one just inside its bound, on a system that
/// amplifies the deviations the feedback corrects), the local model had
/// counted on corrections the box forbids, at any step length. The control
/// is then pinned at the bound it hit: the following backward passes hold
/// it there (a box-QP interval of zero width) without feedback, until a
/// step brings it onto the bound; from there the usual rules apply. Pins
/// are cleared at the start of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pin {
    /// Not clamped.
    Free,
    /// Clamped at the lower bound.
    Lower,
    /// Clamped at the upper bound.
    Upper,
}

/// Max-entropy iLQG (iterative LQR with Gauss–Newton expansions) with box
/// control limits and a KL prior; see the crate docs for the objective.
///
/// All buffers are allocated in [`Ilqg::new`](crate::Ilqg::new) for a fixed horizon; solves do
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
    // Per knot: the bound at which the last line-search trial clamped each
    // control's feedback (written by every trial with `α > 0`).
    t_feedback_clamped: Vec<[Pin; NU]>,
    // Per knot: the pinned controls (see `Pin`).
    pins: Vec<[Pin; NU]>,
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
            t_feedback_clamped: vec![[Pin::Free; NU]; t],
            pins: vec![[Pin::Free; NU]; t],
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
    /// [`Session::finish`](crate::Session::finish) (which [`Session::run`](crate::Session::run) and
    /// [`solve`](Self::solve) call).
    pub fn solution(&self) -> &Solution<NX, NDX, NU> {
        &self.sol
    }

    /// Solves `problem` from `x0`, starting from `initial_controls` (length
    /// `T`, clamped into the box) or, if `None`, from the dynamics' nominal
    /// control at every knot.
    ///
    /// The same as [`start`](Self::start) followed by [`Session::run`](crate::Session::run); use
    /// those to watch or stop the iterations. A problem without a KL prior
    /// is [`Problem::without_prior`].
    ///
    /// Returns the plan, its controller and statistics. Errors: invalid
    /// arguments, a non-finite initial rollout, a backward pass that fails in
    /// the first iteration even at the largest regularisation, or non-finite
    /// derivatives. Hitting the iteration, time or regularisation limit is
    /// not an error (see [`SolveStats::termination`](crate::SolveStats::termination)).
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
        // The last knot's Jacobians are marked invalid below (the next
        // rollout computes them before any use), so a bulk copy serves: a
        // rotation of these large elements moves them one at a time.
        self.fx.copy_within(1.., 0);
        self.fu.copy_within(1.., 0);
        self.jac_valid.copy_within(1.., 0);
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
}
