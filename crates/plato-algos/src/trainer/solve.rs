//! The first phase of a training step: the controllers a method needs,
//! solved from the true state (the expert `π*`, the teacher `π_λ` or
//! MPC-GPS's `π_λ^GPS`).

use std::time::Instant;

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_ilqg::{Cost, Ilqg, IlqgConfig, KlPrior, Mpc, MpcStep, Problem, Recovery, gaussian_kl};
use plato_policy::GaussianAction;

use super::Tally;
use super::episodes::{GpsPrior, Offset};
use crate::config::{AdaptiveSolve, TeacherConfig};
use crate::error::AlgoError;
use crate::lambda::AdaptiveLambda;
use crate::teacher::{adaptive_first_knot, adaptive_step, gaussian_of, label_accepted};
use crate::training_method::{ActionSource, Controller, Controllers, Teacher};

/// Runs `f` and adds its wall-clock duration to `acc` (seconds).
fn timed<T>(acc: &mut f64, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    *acc += t0.elapsed().as_secs_f64();
    out
}

/// The MPC teachers of a trainer and their failure counts.
#[derive(Debug)]
pub(super) struct Solvers<const NX: usize, const NDX: usize, const NU: usize> {
    config: TeacherConfig,
    /// The expert `π*` (its own receding-horizon warm start).
    pub(super) expert: Mpc<NX, NDX, NU>,
    /// The method's teacher (`π_λ`, MPC-GPS's MPC).
    pub(super) teacher: Mpc<NX, NDX, NU>,
    /// PLATO's label from the teacher's plan (`label_from_teacher_plan`).
    pub(super) label_solver: Ilqg<NX, NDX, NU>,
    label_failures: usize,
}

/// What a step asks of the solvers.
pub(super) struct Request<'a, D, C, const NX: usize, const NDX: usize, const NU: usize> {
    pub(super) dynamics: &'a D,
    pub(super) cost: &'a C,
    pub(super) x: &'a SVector<f64, NX>,
    pub(super) teacher: Teacher,
    /// Whether the teacher's KL term applies (a fitted learner, `λ > 0`, or
    /// MPC-GPS's prior).
    pub(super) uses_prior: bool,
    /// The teacher's KL weight at this step.
    pub(super) lambda: f64,
    /// Whether the method's teacher acts (PLATO) rather than coaches.
    pub(super) teacher_acts: bool,
    /// The learner's Gaussian at this observation, when queried.
    pub(super) learner: Option<GaussianAction<NU>>,
    /// MPC-GPS's prior at this episode step.
    pub(super) gps: Option<GpsPrior<'a, NX, NDX, NU>>,
}

/// The controllers of a step and what the step records about them.
pub(super) struct Solved<const NU: usize> {
    pub(super) controllers: Controllers<NU>,
    /// `KL(π_λ ‖ π_θ)` of the first control (nats), when a teacher was solved.
    pub(super) kl: Option<f64>,
    /// Whether the expert's label came from the label solver.
    pub(super) label_from_solver: bool,
}

/// A controller from an MPC step; a step that fell back to the nominal
/// control does not label.
fn controller<const NDX: usize, const NU: usize>(
    source: ActionSource,
    s: &MpcStep<NDX, NU>,
) -> Controller<NU> {
    Controller {
        source,
        action: gaussian_of(s),
        labellable: s.recovery != Some(Recovery::Nominal),
    }
}

fn kl_of<const NU: usize>(a: &GaussianAction<NU>, l: &GaussianAction<NU>) -> f64 {
    gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance)
}

impl<const NX: usize, const NDX: usize, const NU: usize> Solvers<NX, NDX, NU> {
    /// The solvers of `config`.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming `TeacherConfig::mpc`.
    pub(super) fn new(config: &TeacherConfig) -> Result<Self, AlgoError> {
        let invalid = |e| AlgoError::rejected("TeacherConfig::mpc", e, "a valid MpcConfig");
        let label_config = IlqgConfig {
            max_iterations: config.label_iterations,
            ..config.mpc.solver
        };
        Ok(Solvers {
            config: *config,
            expert: Mpc::new(config.horizon, config.mpc).map_err(invalid)?,
            teacher: Mpc::new(config.horizon, config.mpc).map_err(invalid)?,
            label_solver: Ilqg::new(config.horizon, label_config).map_err(invalid)?,
            label_failures: 0,
        })
    }

    /// Drops both MPCs' warm starts.
    pub(super) fn reset(&mut self) {
        self.expert.reset();
        self.teacher.reset();
    }

    /// Solves that needed a numerical recovery, over all solvers.
    pub(super) fn failures(&self) -> usize {
        self.expert.failures() + self.teacher.failures() + self.label_failures
    }

    /// Whether `π_λ` is solved in closed form from `π*`'s first knot.
    fn first_knot(&self) -> bool {
        self.config.adaptive == AdaptiveSolve::FirstKnot && self.config.mpc.solver.temperature > 0.0
    }

    /// `π_λ` from the teacher MPC with weight `lambda`, timed as a teacher
    /// solve.
    fn teacher_step<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        l: &GaussianAction<NU>,
        lambda: f64,
        tally: &mut Tally,
    ) -> Controller<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let teacher = &mut self.teacher;
        let a = timed(&mut tally.teacher_s, || {
            adaptive_step(teacher, r.dynamics, r.cost, l, lambda, r.x)
        });
        controller(ActionSource::Adaptive, &a)
    }

    /// `π*` from the expert MPC, timed as a label solve.
    fn expert_step<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        tally: &mut Tally,
    ) -> MpcStep<NDX, NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let expert = &mut self.expert;
        timed(&mut tally.label_s, || {
            expert.step(Problem::without_prior(r.dynamics, r.cost), r.x)
        })
    }

    /// The controllers `r` asks for; `lambda` sees the plans' task costs
    /// (its [`RiseSignal::Plan`](crate::RiseSignal::Plan) updates).
    pub(super) fn solve<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        lambda: &mut AdaptiveLambda,
        tally: &mut Tally,
    ) -> Solved<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let learner = r.learner.filter(|_| r.uses_prior);
        match (r.teacher, learner) {
            (Teacher::FirstControlKl, Some(l)) if !r.teacher_acts => self.coach(r, &l, tally),
            (Teacher::FirstControlKl, Some(l)) if self.first_knot() => {
                self.closed_form_teacher(r, &l, lambda, tally)
            }
            (Teacher::FirstControlKl, Some(l)) if lambda.per_step() => {
                self.trust_region_teacher(r, &l, lambda, tally)
            }
            (Teacher::FirstControlKl, Some(l)) => self.plato_teacher(r, &l, lambda, tally),
            (Teacher::TrajectoryKl, _) => self.gps_teacher(r, tally),
            _ => {
                let e = self.expert_step(r, tally);
                expert_only(controller(ActionSource::Expert, &e))
            }
        }
    }

    /// The coach of DAgger with coaching: `π*`, then `π_λ` (closed form
    /// from `π*` when configured and `π*` needed no recovery, else its MPC).
    fn coach<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        l: &GaussianAction<NU>,
        tally: &mut Tally,
    ) -> Solved<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let e = self.expert_step(r, tally);
        let expert = controller(ActionSource::Expert, &e);
        let closed = (self.first_knot() && e.recovery.is_none())
            .then(|| {
                adaptive_first_knot(
                    &expert.action,
                    l,
                    self.config.mpc.solver.temperature,
                    r.lambda,
                    r.dynamics,
                )
            })
            .flatten();
        let adaptive = match closed {
            Some(action) => Controller {
                source: ActionSource::Adaptive,
                action,
                labellable: expert.labellable,
            },
            None => self.teacher_step(r, l, r.lambda, tally),
        };
        with_teacher(expert, adaptive, l, false)
    }

    /// PLATO's teacher in closed form from `π*`'s first knot (the expert
    /// acts instead when `π*` needed a recovery: no usable Q-function).
    fn closed_form_teacher<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        l: &GaussianAction<NU>,
        lambda: &AdaptiveLambda,
        tally: &mut Tally,
    ) -> Solved<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let e = self.expert_step(r, tally);
        let expert = controller(ActionSource::Expert, &e);
        let alpha = self.config.mpc.solver.temperature;
        let weight = if lambda.per_step() {
            lambda.trust_region(&expert.action, l, alpha)
        } else {
            Some(r.lambda)
        };
        let closed = e
            .recovery
            .is_none()
            .then(|| {
                weight.and_then(|w| adaptive_first_knot(&expert.action, l, alpha, w, r.dynamics))
            })
            .flatten();
        let mut solved = expert_only(expert);
        if let Some(action) = closed {
            solved.kl = Some(kl_of(&action, l));
            solved.controllers.adaptive = Some(Controller {
                source: ActionSource::Adaptive,
                action,
                labellable: expert.labellable,
            });
        }
        solved
    }

    /// PLATO's teacher: its MPC, then the label `π*` (the expert MPC, or a
    /// solve from the teacher's plan when configured).
    fn plato_teacher<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        l: &GaussianAction<NU>,
        lambda: &mut AdaptiveLambda,
        tally: &mut Tally,
    ) -> Solved<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let adaptive = self.teacher_step(r, l, r.lambda, tally);
        let from_plan = self.label_from_plan(r, tally);
        tally.lambda_sum += r.lambda;
        tally.lambda_count += 1;
        let expert = match from_plan {
            Some(g) => g,
            None => {
                if self.config.label_from_teacher_plan {
                    // Its warm start is stale: solve cold.
                    self.expert.reset();
                }
                controller(ActionSource::Expert, &self.expert_step(r, tally))
            }
        };
        if lambda.wants_plan_costs() {
            let label_cost = if from_plan.is_some() {
                self.label_solver.solution().stats.task_cost
            } else {
                self.expert.solution().stats.task_cost
            };
            let teacher_cost = self.teacher.solution().stats.task_cost;
            lambda.after_step(r.lambda, teacher_cost, label_cost);
        }
        with_teacher(expert, adaptive, l, from_plan.is_some())
    }

    /// PLATO with a per-step trust region ([`RiseSignal::TrustRegion`](crate::RiseSignal::TrustRegion)):
    /// the label `π*` first, then the teacher's MPC at the weight that keeps
    /// its first control within the trust region around `π*` (the expert
    /// acts when that weight cannot be computed).
    fn trust_region_teacher<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        l: &GaussianAction<NU>,
        lambda: &AdaptiveLambda,
        tally: &mut Tally,
    ) -> Solved<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let e = self.expert_step(r, tally);
        let expert = controller(ActionSource::Expert, &e);
        let alpha = self.config.mpc.solver.temperature;
        let Some(weight) = lambda.trust_region(&expert.action, l, alpha) else {
            return expert_only(expert);
        };
        let adaptive = self.teacher_step(r, l, weight, tally);
        tally.lambda_sum += weight;
        tally.lambda_count += 1;
        with_teacher(expert, adaptive, l, false)
    }

    /// PLATO's label solved from the teacher's plan, if configured and
    /// accepted (a refused or failed solve is counted as a fallback).
    fn label_from_plan<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        tally: &mut Tally,
    ) -> Option<Controller<NU>>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        if !self.config.label_from_teacher_plan {
            return None;
        }
        let plan = self.teacher.planned_controls();
        let solver = &mut self.label_solver;
        let solved = timed(&mut tally.label_s, || {
            solver.solve(Problem::without_prior(r.dynamics, r.cost), r.x, Some(plan))
        });
        match solved {
            Ok(sol) if label_accepted(sol) => Some(Controller {
                source: ActionSource::Expert,
                action: GaussianAction {
                    mean: r.dynamics.clamp_control(&sol.controls[0]),
                    covariance: sol.covariances[0],
                },
                labellable: true,
            }),
            Ok(_) => {
                tally.label_fallbacks += 1;
                None
            }
            Err(_) => {
                self.label_failures += 1;
                tally.label_fallbacks += 1;
                None
            }
        }
    }

    /// MPC-GPS: the per-knot KL teacher (its own MPC), or that MPC without
    /// a prior before the learner has a linearisation.
    fn gps_teacher<D, C>(
        &mut self,
        r: &Request<'_, D, C, NX, NDX, NU>,
        tally: &mut Tally,
    ) -> Solved<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let teacher = &mut self.teacher;
        let Some((prior, offset, lam)) = r.gps else {
            let e = timed(&mut tally.teacher_s, || {
                teacher.step(Problem::without_prior(r.dynamics, r.cost), r.x)
            });
            return expert_only(controller(ActionSource::Expert, &e));
        };
        let view = Offset { prior, offset };
        let a = timed(&mut tally.teacher_s, || {
            match Problem::new(r.dynamics, r.cost, &view, lam) {
                Ok(problem) => teacher.step(problem, r.x),
                Err(_) => teacher.step(Problem::without_prior(r.dynamics, r.cost), r.x),
            }
        });
        let kl = view.term(0).map(|term| {
            let pm = term.mean_at(r.dynamics, r.x);
            gaussian_kl(&a.mean, &a.covariance, &pm, term.covariance)
        });
        Solved {
            kl,
            controllers: Controllers {
                expert: None,
                adaptive: Some(controller(ActionSource::Adaptive, &a)),
                learner: None,
            },
            label_from_solver: false,
        }
    }
}

/// `π*` and a teacher were solved; `learner` is the Gaussian the teacher
/// was pulled toward.
fn with_teacher<const NU: usize>(
    expert: Controller<NU>,
    adaptive: Controller<NU>,
    learner: &GaussianAction<NU>,
    label_from_solver: bool,
) -> Solved<NU> {
    Solved {
        kl: Some(kl_of(&adaptive.action, learner)),
        controllers: Controllers {
            expert: Some(expert),
            adaptive: Some(adaptive),
            learner: None,
        },
        label_from_solver,
    }
}

/// Only `π*` was solved.
fn expert_only<const NU: usize>(expert: Controller<NU>) -> Solved<NU> {
    Solved {
        controllers: Controllers {
            expert: Some(expert),
            adaptive: None,
            learner: None,
        },
        kl: None,
        label_from_solver: false,
    }
}
