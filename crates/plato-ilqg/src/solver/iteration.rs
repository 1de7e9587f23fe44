//! One iteration of [`Ilqg`](crate::Ilqg) in named phases: the regularised backward
//! pass, the convergence tests on its step, the backtracking line search,
//! and the bookkeeping of an accepted or a failed step.

use std::time::Instant;

use plato_dynamics::Dynamics;

use super::backward::Backward;
use super::{Ilqg, Pin};
use crate::cost::Cost;
use crate::error::IlqgError;
use crate::prior::KlPrior;
use crate::problem::Problem;
use crate::stats::{IterationReport, Termination};

/// A step the line search accepted.
struct Accepted {
    /// Step length `a`.
    step: f64,
    /// Objective of the trial plan.
    cost: f64,
    /// Actual decrease of the objective.
    improvement: f64,
    /// Whether the trial computed its derivatives on the fly.
    fused: bool,
}

/// How the regularised backward pass ended.
enum BackwardOutcome {
    /// The gains and steps are in the solution.
    Factored,
    /// The solve stopped at the regularisation limit (after a first
    /// successful iteration, so this is not an error).
    Stopped,
}

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// One iteration of [`Session::iterate`](crate::Session::iterate) (see
    /// there) of the solve started at `started`.
    pub(super) fn iterate<D, C, P>(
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
        if let BackwardOutcome::Stopped = self.regularised_backward(problem.dynamics)? {
            return Ok(self.report());
        }
        self.adopt_backward();
        let cfg = self.config;
        let tolerance = cfg.cost_tolerance_absolute + cfg.cost_tolerance_relative * self.cost.abs();
        self.sol.stats.iterations += 1;
        if let Some(why) = self.step_too_small(tolerance) {
            self.stop(why);
            return Ok(self.report());
        }
        let last_iteration = self.sol.stats.iterations >= self.max_iterations();
        match self.line_search(problem, last_iteration) {
            Some(accepted) => {
                if self.take_step(problem, &accepted, tolerance, last_iteration) {
                    self.stop(Termination::CostTolerance);
                    return Ok(self.report());
                }
            }
            None => {
                if !self.reject_step() {
                    self.stop(Termination::RegularisationLimit);
                    return Ok(self.report());
                }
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

    /// Backward pass, raising the regularisation until it factors. Errors:
    /// non-finite derivatives, or no factorisation at the largest
    /// regularisation in the first iteration of the solve.
    fn regularised_backward<D>(&mut self, dynamics: &D) -> Result<BackwardOutcome, IlqgError>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        loop {
            match self.backward(dynamics) {
                Backward::Ok => return Ok(BackwardOutcome::Factored),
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
                        self.stop(Termination::RegularisationLimit);
                        if !self.has_backward {
                            return Err(IlqgError::BackwardPassFailed {
                                knot,
                                regularisation: self.reg,
                            });
                        }
                        return Ok(BackwardOutcome::Stopped);
                    }
                }
            }
        }
    }

    /// Moves the backward pass's gains, steps and Hessians into the plan.
    fn adopt_backward(&mut self) {
        self.has_backward = true;
        std::mem::swap(&mut self.sol.gains, &mut self.b_gains);
        std::mem::swap(&mut self.sol.feedforward, &mut self.b_ff);
        std::mem::swap(&mut self.sol.clamped, &mut self.b_clamped);
        std::mem::swap(&mut self.quu, &mut self.b_quu);
        std::mem::swap(&mut self.quu_reg, &mut self.b_quu_reg);
    }

    /// The convergence tests before the line search: the gradient measure
    /// of the new step, and its predicted improvement against `tolerance`.
    /// Records the step's statistics; `Some` if the solve has converged.
    fn step_too_small(&mut self, tolerance: f64) -> Option<Termination> {
        let gradient = self.gradient_measure();
        self.sol.stats.gradient = gradient;
        let full_expected = -(self.dv1 + 0.5 * self.dv2);
        let why = if gradient < self.config.gradient_tolerance {
            Termination::GradientTolerance
        } else if full_expected <= tolerance {
            Termination::NoExpectedImprovement
        } else {
            return None;
        };
        let s = &mut self.sol.stats;
        s.expected_improvement = full_expected;
        s.actual_improvement = 0.0;
        s.step = 0.0;
        Some(why)
    }

    /// Backtracking line search with the Armijo test. The first trial
    /// computes the derivatives on the fly (an accepted trial then needs no
    /// extra pass); later trials, and every trial of the last budgeted
    /// iteration, only simulate. Records the expected improvement of the
    /// last step tried.
    fn line_search<D, C, P>(
        &mut self,
        problem: &Problem<'_, D, C, P>,
        last_iteration: bool,
    ) -> Option<Accepted>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let ls = self.config.line_search;
        let mut alpha = ls.initial_step;
        let mut accepted = None;
        let mut expected = 0.0;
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
                    accepted = Some(Accepted {
                        step: alpha,
                        cost: trial,
                        improvement: actual,
                        fused: trial_fused,
                    });
                    break;
                }
            }
            alpha *= ls.factor;
        }
        self.sol.stats.expected_improvement = expected;
        accepted
    }

    /// Makes the accepted trial the plan (differentiating it first if it
    /// was only simulated and another iteration will need it) and lowers
    /// the regularisation. Returns whether the improvement was below
    /// `tolerance` (converged).
    fn take_step<D, C, P>(
        &mut self,
        problem: &Problem<'_, D, C, P>,
        accepted: &Accepted,
        tolerance: f64,
        last_iteration: bool,
    ) -> bool
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let converged = accepted.improvement <= tolerance;
        if !accepted.fused && !last_iteration && !converged {
            self.trial_derivatives(problem);
            self.t_derivatives = true;
        }
        self.accept_trial(accepted.cost);
        self.release_pins(problem.dynamics);
        self.decrease_reg();
        let s = &mut self.sol.stats;
        s.actual_improvement = accepted.improvement;
        s.step = accepted.step;
        s.cost = self.cost;
        s.task_cost = self.task_cost;
        s.regularisation = self.reg;
        converged
    }

    /// Records a failed line search. If its smallest trial clamped the
    /// feedback of controls not pinned yet, those are pinned at the bound
    /// they hit (see [`Pin`]) and the regularisation is kept: the step
    /// failed because the local model assumed corrections the box forbids,
    /// which more regularisation would not fix. Otherwise the
    /// regularisation is raised. Returns `false` if it passed its maximum
    /// (the solve stops).
    fn reject_step(&mut self) -> bool {
        let s = &mut self.sol.stats;
        s.line_search_failures += 1;
        s.actual_improvement = 0.0;
        s.step = 0.0;
        let mut pinned = false;
        for (pins, hits) in self.pins.iter_mut().zip(&self.t_feedback_clamped) {
            for (pin, &hit) in pins.iter_mut().zip(hits) {
                if hit != Pin::Free && *pin == Pin::Free {
                    *pin = hit;
                    pinned = true;
                }
            }
        }
        if pinned {
            return true;
        }
        let within = self.increase_reg();
        if !within {
            self.reg = self.config.regularisation.max;
        }
        self.sol.stats.regularisation = self.reg;
        within
    }

    /// Releases the pins of controls that reached a bound (from there the
    /// box QP decides whether they stay, and they get no feedback anyway).
    fn release_pins<D>(&mut self, dynamics: &D)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let (lower, upper) = (dynamics.control_lower(), dynamics.control_upper());
        for (pins, u) in self.pins.iter_mut().zip(&self.sol.controls) {
            for i in 0..NU {
                if u[i] <= lower[i] || u[i] >= upper[i] {
                    pins[i] = Pin::Free;
                }
            }
        }
    }

    /// Normalised feed-forward size `mean_t max_i |k_t,i| / (|u_t,i| + 1)`.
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
