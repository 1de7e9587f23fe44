//! Receding-horizon MPC around [`Ilqg`] with warm starts and numerical
//! recovery.

use nalgebra::{SMatrix, SVector};
use plato_dynamics::Dynamics;
use serde::{Deserialize, Serialize};

use crate::config::IlqgConfig;
use crate::cost::Cost;
use crate::error::{IlqgError, check_range};
use crate::prior::KlPrior;
use crate::problem::Problem;
use crate::solution::Solution;
use crate::solver::Ilqg;
use crate::solver::session::Session;
use crate::stats::SolveStats;

/// How the last control knot is filled when the plan is shifted by one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShiftFill {
    /// Repeat the last planned control (and gain). The default.
    #[default]
    RepeatLast,
    /// Use the dynamics' nominal control with zero gain.
    Nominal,
}

/// Configuration of [`Mpc`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcConfig {
    /// Solver configuration (its `max_iterations` is replaced by the budgets
    /// below).
    pub solver: IlqgConfig,
    /// Iteration budget of a warm-started step, `>= 1`.
    pub iterations_per_step: usize,
    /// Iteration budget of the first step after construction or
    /// [`Mpc::reset`] (cold start from the nominal control), `>= 1`.
    pub first_step_iterations: usize,
    /// Fill of the last knot when shifting.
    pub shift_fill: ShiftFill,
    /// Warm-start rollout through the shifted feedback gains,
    /// `u_t = ū_t + K_t (x_t ⊖ x̄_t)`, instead of the open-loop shifted
    /// controls. Keeps the initial guess close to the previous plan when the
    /// state deviates from its prediction.
    pub warm_start_feedback: bool,
    /// Initial regularisation of the retry after a numerical failure, `> 0`.
    pub recovery_regularisation: f64,
    /// Variance (squared control units) of the isotropic covariance returned
    /// with the nominal-control fallback, `> 0`.
    pub fallback_variance: f64,
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self {
            solver: IlqgConfig::default(),
            iterations_per_step: 2,
            first_step_iterations: 100,
            shift_fill: ShiftFill::RepeatLast,
            warm_start_feedback: true,
            recovery_regularisation: 1e-3,
            fallback_variance: 1.0,
        }
    }
}

impl MpcConfig {
    /// Checks every field (including the solver's).
    pub fn validate(&self) -> Result<(), IlqgError> {
        self.solver.validate()?;
        if self.iterations_per_step == 0 {
            return Err(IlqgError::InvalidParameter {
                field: "iterations_per_step",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        if self.first_step_iterations == 0 {
            return Err(IlqgError::InvalidParameter {
                field: "first_step_iterations",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        check_range(
            "recovery_regularisation",
            self.recovery_regularisation,
            self.recovery_regularisation > 0.0,
            "> 0 and finite",
        )?;
        check_range(
            "fallback_variance",
            self.fallback_variance,
            self.fallback_variance > 0.0,
            "> 0 and finite",
        )?;
        Ok(())
    }
}

/// How an [`Mpc::step`] recovered from a numerical failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Recovery {
    /// Solved again from the warm start with a large initial regularisation.
    Regularised,
    /// Solved again from the nominal control (cold) with a large initial
    /// regularisation.
    Restarted,
    /// No solve succeeded: the last good plan, shifted, was used.
    ShiftedPlan,
    /// Nothing usable: the nominal control (for example hover) was returned.
    Nominal,
}

/// The output of one receding-horizon step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcStep<const NDX: usize, const NU: usize> {
    /// First control of the controller at `x0`, clamped into the box.
    pub mean: SVector<f64, NU>,
    /// Controller covariance `Σ_0` (squared control units).
    pub covariance: SMatrix<f64, NU, NU>,
    /// Feedback gain `K_0` (`NU × NDX`).
    pub gain: SMatrix<f64, NU, NDX>,
    /// Statistics of the (last) solve of this step.
    pub stats: SolveStats,
    /// `Some` if a numerical failure had to be recovered from.
    pub recovery: Option<Recovery>,
}

/// Receding-horizon max-entropy iLQG.
///
/// Each [`step`](Self::step) shifts the previous plan by one knot (dropping
/// its first control), re-solves from the new state with the per-step
/// iteration budget and returns the first control's Gaussian. All buffers are
/// reused; steps do not allocate. It never returns non-finite values: on a
/// numerical failure it retries with more regularisation, then from the
/// nominal control, then falls back to the last good plan shifted, then to the
/// nominal control; each such step counts in [`failures`](Self::failures).
#[derive(Debug, Clone)]
pub struct Mpc<const NX: usize, const NDX: usize, const NU: usize> {
    config: MpcConfig,
    solver: Ilqg<NX, NDX, NU>,
    backup: Solution<NX, NDX, NU>,
    has_plan: bool,
    failures: usize,
    steps: usize,
}

impl<const NX: usize, const NDX: usize, const NU: usize> Mpc<NX, NDX, NU> {
    /// MPC over `horizon >= 1` knots.
    pub fn new(horizon: usize, config: MpcConfig) -> Result<Self, IlqgError> {
        config.validate()?;
        Ok(Self {
            config,
            solver: Ilqg::new(horizon, config.solver)?,
            backup: Solution::new(horizon),
            has_plan: false,
            failures: 0,
            steps: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MpcConfig {
        &self.config
    }

    /// Replaces the configuration (validated); keeps the warm start.
    pub fn set_config(&mut self, config: MpcConfig) -> Result<(), IlqgError> {
        config.validate()?;
        self.solver.set_config(config.solver)?;
        self.config = config;
        Ok(())
    }

    /// Number of knots `T`.
    pub fn horizon(&self) -> usize {
        self.solver.horizon()
    }

    /// Drops the warm start: the next step solves cold from the nominal
    /// control.
    pub fn reset(&mut self) {
        self.has_plan = false;
    }

    /// Drops the cached dynamics Jacobians of the plan (kept so that a warm
    /// start from exactly the predicted state re-uses them). Results are
    /// unchanged, only the next step is slower: the unit tests check the
    /// cache with it.
    #[cfg(test)]
    pub(crate) fn forget_derivatives(&mut self) {
        self.solver.invalidate_derivatives();
    }

    /// Whether a plan is available to warm-start the next step.
    pub fn has_plan(&self) -> bool {
        self.has_plan
    }

    /// Number of steps that needed a [`Recovery`].
    pub fn failures(&self) -> usize {
        self.failures
    }

    /// Number of steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// States of the current plan (`T + 1`).
    pub fn planned_states(&self) -> &[SVector<f64, NX>] {
        &self.solver.solution().states
    }

    /// Controls of the current plan (`T`).
    pub fn planned_controls(&self) -> &[SVector<f64, NU>] {
        &self.solver.solution().controls
    }

    /// The current plan with gains and covariances.
    pub fn solution(&self) -> &Solution<NX, NDX, NU> {
        self.solver.solution()
    }

    /// The underlying solver.
    pub fn solver(&self) -> &Ilqg<NX, NDX, NU> {
        &self.solver
    }

    fn shift(&mut self, nominal: SVector<f64, NU>) {
        let sol = &mut self.solver.sol;
        let t = sol.controls.len();
        // Each buffer moves one knot forward; the last entry of each is
        // written below, so bulk copies serve (a rotation moves large
        // elements one at a time). `clamped` keeps its rotation: the last
        // knot's flags stay those of the old first knot.
        if t > 1 {
            sol.controls.copy_within(1.., 0);
            sol.gains.copy_within(1.., 0);
            sol.feedforward.copy_within(1.., 0);
            sol.covariances.copy_within(1.., 0);
            sol.clamped.rotate_left(1);
            sol.controls[t - 1] = sol.controls[t - 2];
            sol.gains[t - 1] = sol.gains[t - 2];
            sol.covariances[t - 1] = sol.covariances[t - 2];
        }
        sol.states.copy_within(1.., 0);
        sol.states[t] = sol.states[t - 1];
        sol.feedforward[t - 1] = SVector::zeros();
        if self.config.shift_fill == ShiftFill::Nominal {
            sol.controls[t - 1] = nominal;
            sol.gains[t - 1] = SMatrix::zeros();
        }
        if !self.config.warm_start_feedback {
            sol.gains.fill(SMatrix::zeros());
        }
        self.solver.shift_derivatives();
    }

    /// Solves from the plan in the solver (`warm`) or from the nominal
    /// control.
    fn attempt<D, C, P>(
        &mut self,
        problem: Problem<'_, D, C, P>,
        x0: &SVector<f64, NX>,
        warm: bool,
        reg: Option<f64>,
    ) -> Result<(), IlqgError>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        self.solver.budget_override = Some(if warm {
            self.config.iterations_per_step
        } else {
            self.config.first_step_iterations
        });
        self.solver.reg_override = reg;
        let session = if warm {
            self.solver.start_from_plan(problem, x0)
        } else {
            self.solver.start(problem, x0, None)
        };
        let result = session.and_then(Session::run).map(|_| ());
        self.solver.budget_override = None;
        self.solver.reg_override = None;
        result?;
        let sol = self.solver.solution();
        let finite = sol.controls[0].iter().all(|v| v.is_finite())
            && sol.covariances[0].iter().all(|v| v.is_finite())
            && sol.gains[0].iter().all(|v| v.is_finite());
        if finite {
            Ok(())
        } else {
            Err(IlqgError::NonFinite {
                stage: "controller output",
                knot: 0,
            })
        }
    }

    /// One receding-horizon step of `problem` from the measured state `x0`:
    /// shift the plan, re-solve, and return the first control's Gaussian.
    /// Never returns non-finite values (see the type docs for the recovery
    /// ladder). A problem without a KL prior is [`Problem::without_prior`].
    pub fn step<D, C, P>(
        &mut self,
        problem: Problem<'_, D, C, P>,
        x0: &SVector<f64, NX>,
    ) -> MpcStep<NDX, NU>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let dynamics = problem.dynamics();
        self.steps += 1;
        let nominal = dynamics.clamp_control(&dynamics.nominal_control());
        let had_plan = self.has_plan;
        if had_plan {
            self.shift(nominal);
        }
        let problem = Some(problem).filter(|_| x0.iter().all(|v| v.is_finite()));
        let mut recovery = None;
        let mut solved = false;
        if let Some(problem) = problem {
            let reg = Some(self.config.recovery_regularisation);
            let ladder: [(bool, Option<f64>, Option<Recovery>); 3] = if had_plan {
                [
                    (true, None, None),
                    (true, reg, Some(Recovery::Regularised)),
                    (false, reg, Some(Recovery::Restarted)),
                ]
            } else {
                [
                    (false, None, None),
                    (false, reg, Some(Recovery::Regularised)),
                    (false, None, None),
                ]
            };
            let attempts = if had_plan { 3 } else { 2 };
            for &(warm, reg, rec) in &ladder[..attempts] {
                if had_plan && !warm {
                    // A cold restart overwrites the plan: keep a copy of the
                    // last good one for the shifted-plan fallback.
                    self.backup.copy_from(&self.solver.sol);
                }
                if self.attempt(problem, x0, warm, reg).is_ok() {
                    recovery = rec;
                    solved = true;
                    break;
                }
                if had_plan && !warm {
                    self.solver.sol.copy_from(&self.backup);
                    self.solver.invalidate_derivatives();
                }
            }
        }
        let stats = self.solver.solution().stats;
        if solved {
            let sol = self.solver.solution();
            self.has_plan = true;
            if recovery.is_some() {
                self.failures += 1;
            }
            return MpcStep {
                mean: dynamics.clamp_control(&sol.controls[0]),
                covariance: sol.covariances[0],
                gain: sol.gains[0],
                stats,
                recovery,
            };
        }
        self.failures += 1;
        // Last good plan, shifted (the solver's buffers only ever hold finite
        // accepted plans).
        if had_plan && x0.iter().all(|v| v.is_finite()) {
            let sol = self.solver.solution();
            let dx = dynamics.difference(&sol.states[0], x0);
            let mean = dynamics.clamp_control(&(sol.controls[0] + sol.gains[0] * dx));
            let (cov, gain) = (sol.covariances[0], sol.gains[0]);
            let finite = mean.iter().all(|v| v.is_finite())
                && cov.iter().all(|v| v.is_finite())
                && gain.iter().all(|v| v.is_finite());
            if finite {
                return MpcStep {
                    mean,
                    covariance: cov,
                    gain,
                    stats,
                    recovery: Some(Recovery::ShiftedPlan),
                };
            }
        }
        self.has_plan = false;
        let mean = if nominal.iter().all(|v| v.is_finite()) {
            nominal
        } else {
            SVector::zeros()
        };
        MpcStep {
            mean,
            covariance: SMatrix::identity() * self.config.fallback_variance,
            gain: SMatrix::zeros(),
            stats,
            recovery: Some(Recovery::Nominal),
        }
    }
}

#[cfg(test)]
mod tests;
