//! The forward pass (line-search rollout) and the derivative evaluation
//! along a plan of [`Ilqg`]: a child module of
//! `solver`, so it works on the solver's private buffers directly.

use nalgebra::SVector;
use plato_dynamics::Dynamics;

use super::{Ilqg, Pin};
use crate::cost::Cost;
use crate::prior::{KlPrior, prior_penalty, prior_penalty_expansion};
use crate::problem::Problem;

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// Rolls out `u_t = clamp(ū_t + α k_t + K_t (x_t ⊖ x̄_t))` into the trial
    /// buffers, with derivatives if `fused`; returns the objective and the
    /// first knot with a non-finite value.
    ///
    /// With `α = 0` (warm starts), a knot whose state and control equal the
    /// nominal ones bit for bit reuses the nominal Jacobians and next state
    /// when those are known to belong to that pair (`jac_valid`): the
    /// dynamics are deterministic, so this is exact.
    pub(super) fn forward<D, C, P>(
        &mut self,
        problem: &Problem<'_, D, C, P>,
        alpha: f64,
        fused: bool,
    ) -> (f64, Option<usize>)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let &Problem {
            dynamics,
            cost,
            prior,
            lambda,
        } = problem;
        let lower = dynamics.control_lower();
        let upper = dynamics.control_upper();
        let mut total: f64 = 0.0;
        let mut task = 0.0;
        let mut jacobians = 0;
        self.sol.stats.rollouts += 1;
        self.t_states[0] = self.x0;
        let mut on_nominal = alpha == 0.0;
        for t in 0..self.horizon {
            let x = self.t_states[t];
            let (u, same_state) = self.trial_control(dynamics, t, alpha, &lower, &upper);
            self.t_controls[t] = u;
            on_nominal = on_nominal && same_state && self.jac_valid[t] && u == self.sol.controls[t];
            let (l, p, next) = if fused {
                if !on_nominal {
                    jacobians += 1;
                }
                self.fused_knot(problem, t, on_nominal)
            } else {
                let next = if on_nominal {
                    self.sol.states[t + 1]
                } else {
                    dynamics.step(&x, &u)
                };
                let l = cost.stage_cost(t, &x, &u);
                let p = match prior.term(t) {
                    Some(term) => prior_penalty(dynamics, &term, lambda, &x, &u),
                    None => 0.0,
                };
                (l, p, next)
            };
            task += l;
            total += l + p;
            if !(total.is_finite() && next.iter().all(|v| v.is_finite())) {
                self.sol.stats.jacobian_evaluations += jacobians;
                return (f64::INFINITY, Some(t));
            }
            self.t_states[t + 1] = next;
        }
        self.sol.stats.jacobian_evaluations += jacobians;
        let xt = &self.t_states[self.horizon];
        let lf = if fused {
            cost.terminal_expansion(xt, &mut self.t_term)
        } else {
            cost.terminal_cost(xt)
        };
        task += lf;
        total += lf;
        self.t_task_cost = task;
        self.t_derivatives = fused;
        if !total.is_finite() {
            return (f64::INFINITY, Some(self.horizon));
        }
        (total, None)
    }

    /// The trial control of knot `t` at the trial state `t_states[t]`:
    /// `clamp(ū_t + α k_t + K_t (x_t ⊖ x̄_t))`, recording for `α ≠ 0` which
    /// bound a clamp of the feedback hit; also whether the trial state is
    /// the nominal one bit for bit.
    #[inline(always)]
    fn trial_control<D>(
        &mut self,
        dynamics: &D,
        t: usize,
        alpha: f64,
        lower: &SVector<f64, NU>,
        upper: &SVector<f64, NU>,
    ) -> (SVector<f64, NU>, bool)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let x = self.t_states[t];
        let mut u = self.sol.controls[t];
        if alpha != 0.0 {
            u += self.sol.feedforward[t] * alpha;
        }
        // On the nominal state the feedback term is exactly zero (skip
        // `difference`, whose round-off could break the reuse in `forward`).
        // At knot 0 of a warm start the measured `x0` generally differs
        // from the shifted plan's first state: feedback applies there too.
        let same_state = x == self.sol.states[t];
        if !same_state {
            let dx = dynamics.difference(&self.sol.states[t], &x);
            u += self.sol.gains[t] * dx;
        }
        let raw = u;
        let u = u.sup(lower).inf(upper);
        if alpha != 0.0 {
            // `ū + α k` lies in the box for `α <= 1`: a clamp here is the
            // feedback's (or rounding's, on a dimension without feedback).
            let hits = &mut self.t_feedback_clamped[t];
            for i in 0..NU {
                hits[i] = if self.sol.clamped[t][i] || raw[i] == u[i] {
                    Pin::Free
                } else if raw[i] < u[i] {
                    Pin::Lower
                } else {
                    Pin::Upper
                };
            }
        }
        (u, same_state)
    }

    /// Knot `t` of a fused rollout at the trial state and control: the next
    /// state with its Jacobians (the nominal ones when `on_nominal`), the
    /// stage cost and the prior penalty with their expansions.
    #[inline(always)]
    fn fused_knot<D, C, P>(
        &mut self,
        problem: &Problem<'_, D, C, P>,
        t: usize,
        on_nominal: bool,
    ) -> (f64, f64, SVector<f64, NX>)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let &Problem {
            dynamics,
            cost,
            prior,
            lambda,
        } = problem;
        let (x, u) = (self.t_states[t], self.t_controls[t]);
        let next = if on_nominal {
            self.t_fx[t] = self.fx[t];
            self.t_fu[t] = self.fu[t];
            self.sol.states[t + 1]
        } else {
            dynamics.step_with_jacobians(&x, &u, &mut self.t_fx[t], &mut self.t_fu[t])
        };
        let e = &mut self.t_exp[t];
        let l = cost.stage_expansion(t, &x, &u, e);
        let p = match prior.term(t) {
            Some(term) => prior_penalty_expansion(dynamics, &term, lambda, &x, &u, e),
            None => 0.0,
        };
        (l, p, next)
    }

    /// Derivatives of the trial plan (after a simulation-only trial).
    pub(super) fn trial_derivatives<D, C, P>(&mut self, problem: &Problem<'_, D, C, P>)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let &Problem {
            dynamics,
            cost,
            prior,
            lambda,
        } = problem;
        for t in 0..self.horizon {
            let x = self.t_states[t];
            let u = self.t_controls[t];
            dynamics.step_with_jacobians(&x, &u, &mut self.t_fx[t], &mut self.t_fu[t]);
            let e = &mut self.t_exp[t];
            cost.stage_expansion(t, &x, &u, e);
            if let Some(term) = prior.term(t) {
                prior_penalty_expansion(dynamics, &term, lambda, &x, &u, e);
            }
        }
        self.sol.stats.jacobian_evaluations += self.horizon;
        cost.terminal_expansion(&self.t_states[self.horizon], &mut self.t_term);
    }

    /// Derivatives of the nominal plan, in place.
    pub(super) fn nominal_derivatives<D, C, P>(&mut self, problem: &Problem<'_, D, C, P>)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        self.t_states.copy_from_slice(&self.sol.states);
        self.t_controls.copy_from_slice(&self.sol.controls);
        self.trial_derivatives(problem);
        let (cost_value, task) = (self.cost, self.task_cost);
        self.t_task_cost = task;
        self.t_derivatives = true;
        self.accept_trial(cost_value);
    }
}
