//! One control step of a training flight: the controllers the method
//! needs, who acts and who labels (the method's unit), the label, the
//! simulated step and the respawn after a failure.

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_ilqg::{Cost, KlPrior, LinearGaussianPrior, Mpc, Recovery, gaussian_kl};
use rand::Rng;

use super::episodes::Offset;
use super::{Tally, TaskTrainer, timed};
use crate::config::AdaptiveSolve;
use crate::error::AlgoError;
use crate::lambda::RiseSignal;
use crate::learner::{Learner, policy_error};
use crate::method::ActionSource;
use crate::methods::{Actor, Teacher, TrainingMethod};
use crate::observer::{StepInfo, StepObserver};
use crate::task::{Failure, Task};
use crate::teacher::{
    Gauss, adaptive_first_knot, adaptive_step, label_accepted, precision_of, sample,
    standard_normal,
};

/// MPC-GPS's prior at an episode step: the linearised learner, the knot
/// offset into it and its KL weight.
pub(super) type GpsPrior<'a, const NX: usize, const NDX: usize, const NU: usize> =
    (&'a LinearGaussianPrior<NX, NDX, NU>, usize, f64);

impl<T, L, M, const NX: usize, const NDX: usize, const NU: usize> TaskTrainer<T, L, M, NX, NDX, NU>
where
    T: Task<NX, NDX, NU> + Sync,
    L: Learner<NU> + Sync,
    M: TrainingMethod,
{
    /// One control step of a training flight. Returns whether it failed.
    pub(super) fn training_step(
        &mut self,
        iteration: usize,
        step: usize,
        beta: f64,
        gps: Option<GpsPrior<'_, NX, NDX, NU>>,
        observer: &mut dyn StepObserver<NX, NU>,
        tally: &mut Tally,
    ) -> Result<bool, AlgoError> {
        let TaskTrainer {
            config,
            method,
            task: task_mut,
            learner: policy,
            dataset,
            fits,
            x: flight,
            expert,
            teacher,
            label_solver,
            label_failures,
            diagnostics,
            lambda_now,
            rng_action,
            rng_obs,
            rng_mix,
            rng_task,
            obs,
            ..
        } = self;
        let Some(x) = *flight else {
            return Ok(false);
        };
        task_mut.prepare(&x);
        let task: &T = task_mut;
        let dynamics = task.dynamics();
        let cost = task.cost(&x);
        // Observation (always built: same noise consumption for every method).
        task.observe(&x, rng_obs, obs)?;

        let fitted = *fits > 0;
        let lambda = if method.adapts_lambda() {
            *lambda_now
        } else {
            method.lambda()
        };
        let alpha = config.teacher.mpc.solver.temperature;
        let first_knot = config.teacher.adaptive == AdaptiveSolve::FirstKnot && alpha > 0.0;
        let kind = method.teacher();
        let actor = method.actor();
        let uses_prior = match kind {
            Teacher::ExpertOnly => false,
            Teacher::FirstControlKl => fitted && lambda > 0.0,
            Teacher::TrajectoryKl => gps.is_some(),
        };
        let mixes = actor == Actor::Mixture;
        let learner = if (uses_prior && kind == Teacher::FirstControlKl) || mixes {
            let a = policy.act(obs).map_err(policy_error)?;
            Some(Gauss {
                mean: a.mean,
                covariance: a.covariance,
            })
        } else {
            None
        };

        // The controllers.
        let mut expert_g: Option<Gauss<NU>> = None;
        let mut adaptive_g: Option<Gauss<NU>> = None;
        let mut label_ok = true;
        // PLATO's label came from the label solver (else from an MPC).
        let mut label_from_solver = false;
        let mut kl = None;
        // π*: the expert MPC on the task cost, timed as a label solve; a
        // step that fell back to the nominal control does not label.
        let solve_expert =
            |expert: &mut Mpc<NX, NDX, NU>, tally: &mut Tally, label_ok: &mut bool| {
                let e = timed(&mut tally.label_s, || {
                    expert.step(dynamics, &cost, &(), 0.0, &x)
                });
                *label_ok = e.recovery != Some(Recovery::Nominal);
                e
            };
        match (kind, actor) {
            (Teacher::ExpertOnly, _) => {
                expert_g = Some((&solve_expert(expert, tally, &mut label_ok)).into())
            }
            // The coach: π_λ beside π*, the mixture acts.
            (Teacher::FirstControlKl, Actor::Mixture) => {
                let e = solve_expert(expert, tally, &mut label_ok);
                let eg: Gauss<NU> = (&e).into();
                expert_g = Some(eg);
                if let (true, Some(l)) = (uses_prior, learner) {
                    let closed = (first_knot && e.recovery.is_none())
                        .then(|| adaptive_first_knot(&eg, &l, alpha, lambda, dynamics))
                        .flatten();
                    let a = match closed {
                        Some(a) => a,
                        None => {
                            let a = timed(&mut tally.teacher_s, || {
                                adaptive_step(teacher, dynamics, &cost, &l, lambda, &x)
                            });
                            label_ok = a.recovery != Some(Recovery::Nominal);
                            (&a).into()
                        }
                    };
                    kl = Some(gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance));
                    adaptive_g = Some(a);
                }
            }
            // PLATO's teacher in closed form from π*'s first knot.
            (Teacher::FirstControlKl, Actor::Teacher) if first_knot && uses_prior => {
                let e = solve_expert(expert, tally, &mut label_ok);
                let eg: Gauss<NU> = (&e).into();
                expert_g = Some(eg);
                if let Some(l) = learner {
                    let closed = if e.recovery.is_none() {
                        adaptive_first_knot(&eg, &l, alpha, lambda, dynamics)
                    } else {
                        None
                    };
                    // A failed expert solve gives no usable Q-function: the
                    // recovered expert action is executed instead.
                    if let Some(a) = closed {
                        kl = Some(gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance));
                        adaptive_g = Some(a);
                    }
                }
            }
            // PLATO's teacher: a second MPC, then π* for the label.
            (Teacher::FirstControlKl, Actor::Teacher) => match (uses_prior, learner) {
                (true, Some(l)) => {
                    let a = timed(&mut tally.teacher_s, || {
                        adaptive_step(teacher, dynamics, &cost, &l, lambda, &x)
                    });
                    kl = Some(gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance));
                    adaptive_g = Some((&a).into());
                    let label = if config.teacher.label_from_teacher_plan {
                        let plan = teacher.planned_controls();
                        match timed(&mut tally.label_s, || {
                            label_solver.solve(dynamics, &cost, &(), 0.0, &x, Some(plan))
                        }) {
                            Ok(sol) if label_accepted(sol) => Some(Gauss {
                                mean: dynamics.clamp_control(&sol.controls[0]),
                                covariance: sol.covariances[0],
                            }),
                            Ok(_) => {
                                tally.label_fallbacks += 1;
                                None
                            }
                            Err(_) => {
                                *label_failures += 1;
                                tally.label_fallbacks += 1;
                                None
                            }
                        }
                    } else {
                        None
                    };
                    label_from_solver = label.is_some();
                    tally.lambda_sum += lambda;
                    tally.lambda_count += 1;
                    expert_g = Some(match label {
                        Some(g) => g,
                        None => {
                            if config.teacher.label_from_teacher_plan {
                                // Its warm start is stale: solve cold.
                                expert.reset();
                            }
                            (&solve_expert(expert, tally, &mut label_ok)).into()
                        }
                    });
                    let adaptation = &config.teacher.lambda_adaptation;
                    if adaptation.enabled() && adaptation.signal == RiseSignal::Plan {
                        let label_cost = if label_from_solver {
                            label_solver.solution().stats.task_cost
                        } else {
                            expert.solution().stats.task_cost
                        };
                        let teacher_cost = teacher.solution().stats.task_cost;
                        *lambda_now = adaptation.update(lambda, teacher_cost, label_cost);
                    }
                }
                _ => expert_g = Some((&solve_expert(expert, tally, &mut label_ok)).into()),
            },
            // MPC-GPS: the per-knot KL teacher (its own MPC) acts and labels.
            (Teacher::TrajectoryKl, _) => {
                if let Some((prior, t, lam)) = gps {
                    let view = Offset { prior, offset: t };
                    let a = timed(&mut tally.teacher_s, || {
                        teacher.step(dynamics, &cost, &view, lam, &x)
                    });
                    label_ok = a.recovery != Some(Recovery::Nominal);
                    if let Some(term) = view.term(0) {
                        let pm = term.mean_at(dynamics, &x);
                        kl = Some(gaussian_kl(&a.mean, &a.covariance, &pm, term.covariance));
                    }
                    adaptive_g = Some((&a).into());
                } else {
                    let e = timed(&mut tally.teacher_s, || {
                        teacher.step(dynamics, &cost, &(), 0.0, &x)
                    });
                    label_ok = e.recovery != Some(Recovery::Nominal);
                    expert_g = Some((&e).into());
                }
            }
        }

        // Who acts and who labels: the method's unit.
        let teacher_or_expert = || match adaptive_g {
            Some(a) => (ActionSource::Adaptive, Some(a)),
            None => (ActionSource::Expert, expert_g),
        };
        let (executed_src, executed) = match actor {
            Actor::Mixture => {
                let draw: f64 = rng_mix.random();
                if draw < beta {
                    (ActionSource::Expert, expert_g)
                } else {
                    (ActionSource::Learner, learner)
                }
            }
            Actor::Teacher => teacher_or_expert(),
        };
        let (label_src, label) = match method.label() {
            ActionSource::Adaptive => teacher_or_expert(),
            _ => (ActionSource::Expert, expert_g),
        };
        let Some(executed) = executed else {
            return Err(AlgoError::component_message(
                "plato-algos",
                "internal: no executed controller",
            ));
        };

        // Execute.
        let z = standard_normal::<NU>(rng_action);
        let n = standard_normal::<NU>(rng_action);
        let mut u = if config.sample_actions {
            sample(&executed, &z)
        } else {
            executed.mean
        };
        u += n * config.control_noise;
        let u = dynamics.clamp_control(&u);
        let u = if u.iter().all(|v| v.is_finite()) {
            u
        } else {
            dynamics.nominal_control()
        };
        tally.cost_sum += {
            let c = cost.stage_cost(0, &x, &u);
            if c.is_finite() { c.min(1e12) } else { 1e12 }
        };
        if executed_src == ActionSource::Learner {
            tally.learner_steps += 1;
        }
        if let Some(k) = kl.filter(|k| k.is_finite()) {
            tally.kl_sum += k;
            tally.kl_count += 1;
        }

        // Label.
        let mut labelled = None;
        if let Some(l) = label.filter(|_| label_ok)
            && let Some(prec) = precision_of(&l.covariance)
            && dataset.push(obs, l.mean, prec).is_ok()
        {
            labelled = Some(label_src);
        }

        if let Some(d) = diagnostics.as_mut()
            && label_from_solver
            && let Some(l) = &label
        {
            let teacher_mean = adaptive_g.as_ref().map_or(l.mean, |a| a.mean);
            d.shadow_expert(dynamics, &cost, &x, step, l, &teacher_mean);
        }
        if let Some(d) = diagnostics.as_mut()
            && d.samples_step(step)
        {
            let plan: &[SVector<f64, NU>] = if label_from_solver {
                &label_solver.solution().controls
            } else if label_src == ActionSource::Adaptive {
                teacher.planned_controls()
            } else {
                expert.planned_controls()
            };
            // Only a fitted learner is measured (DAgger queries the
            // untrained network in iteration 0).
            let learner_mean = match (&learner, *fits > 0) {
                (_, false) => None,
                (Some(l), true) => Some(l.mean),
                (None, true) => policy.act(obs).ok().map(|a| a.mean),
            };
            d.sample_training_step(
                dynamics,
                &cost,
                &x,
                plan,
                label.as_ref().filter(|_| label_ok).map(|g| &g.mean),
                &executed.mean,
                learner_mean.as_ref(),
            );
        }

        // Step the robot.
        let x_next = dynamics.step(&x, &u);
        let failed = task.failure(&x_next);
        let crashed = failed.is_some();
        tally.steps += 1;
        observer.on_step(&StepInfo {
            iteration,
            step,
            state: &x,
            observation: obs,
            executed: executed_src,
            control: &u,
            labelled,
            label_mean: labelled.and(label.as_ref().map(|g| &g.mean)),
            learner_mean: learner.as_ref().map(|g| &g.mean),
            expert_mean: expert_g.as_ref().map(|g| &g.mean),
            adaptive_mean: adaptive_g.as_ref().map(|g| &g.mean),
            crashed,
        });
        drop(cost);
        let mut x_now = x;
        if let Some(f) = failed {
            match f {
                Failure::Crash => tally.crashes += 1,
                Failure::LeftEnvelope => tally.envelope_exits += 1,
            }
            if method.conditions().is_none() {
                x_now = task_mut.respawn(&x, rng_task)?;
                expert.reset();
                teacher.reset();
                if let Some(d) = diagnostics.as_mut() {
                    d.reset_shadow();
                }
            }
        } else {
            x_now = x_next;
        }
        *flight = Some(x_now);
        task_mut.after_step(&x_now, rng_task);
        Ok(crashed)
    }
}
