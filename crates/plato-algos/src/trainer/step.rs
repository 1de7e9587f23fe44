//! One control step of a training flight, in named phases: solve the
//! controllers, let the method choose who acts and who labels, execute,
//! record, advance.

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_ilqg::Cost;

use super::episodes::GpsPrior;
use super::solve::{Request, Solved};
use super::{Run, Tally};
use crate::error::AlgoError;
use crate::learner::Learner;
use crate::observer::{StepInfo, StepObserver};
use crate::seeds::standard_normal;
use crate::task::{Failure, Task};
use crate::teacher::{precision_of, sample};
use crate::training_method::{
    ActionSource, Actor, Choice, Controller, StepContext, Teacher, TrainingMethod,
};

/// What the phases of one step read: the robot's dynamics, the task cost
/// at the state, the state and the step's index in its iteration.
struct StepIn<'a, D, C, const NX: usize> {
    dynamics: &'a D,
    cost: &'a C,
    x: &'a SVector<f64, NX>,
    step: usize,
}

/// The outcome of the execute phase.
struct Executed<const NU: usize> {
    /// The control applied (sampled, noisy, clamped, finite).
    control: SVector<f64, NU>,
    /// Which controller was executed.
    source: ActionSource,
}

/// What the step decided, for the advance phase.
struct Done<'a, const NU: usize> {
    solved: &'a Solved<NU>,
    choice: &'a Choice<NU>,
    executed: &'a Executed<NU>,
    /// The label's source, when one was appended.
    labelled: Option<ActionSource>,
}

impl<L, M, const NX: usize, const NDX: usize, const NU: usize> Run<L, M, NX, NDX, NU>
where
    L: Learner<NU>,
    M: TrainingMethod<NU>,
{
    /// One control step of a training flight in `task` (iteration
    /// `iteration`, step `step` of it). Returns whether it failed.
    pub(super) fn training_step<T: Task<NX, NDX, NU>>(
        &mut self,
        task: &mut T,
        iteration: usize,
        step: usize,
        gps: Option<GpsPrior<'_, NX, NDX, NU>>,
        observer: &mut dyn StepObserver<NX, NU>,
        tally: &mut Tally,
    ) -> Result<bool, AlgoError> {
        let Some(x) = self.x else {
            return Ok(false);
        };
        task.prepare(&x);
        let context = StepContext {
            iteration,
            iterations: self.config.iterations,
            beta: self.method.beta(iteration, self.config.iterations),
            fitted: self.fits > 0,
        };
        let (solved, choice, executed, labelled) = {
            let task: &T = task;
            let cost = task.cost(&x);
            // The observation is always built: every method consumes the
            // observation noise identically.
            task.observe(&x, &mut self.streams.observation, &mut self.obs)?;
            let at = StepIn {
                dynamics: task.dynamics(),
                cost: &cost,
                x: &x,
                step,
            };
            let solved = self.solve_phase(&at, &context, gps, tally)?;
            let choice =
                (self.method).choose(&context, &solved.controllers, &mut self.streams.method)?;
            let executed = self.execute(&at, &choice, tally);
            let labelled = self.record(&at, &solved, &choice, &executed, tally);
            (solved, choice, executed, labelled)
        };
        let done = Done {
            solved: &solved,
            choice: &choice,
            executed: &executed,
            labelled,
        };
        self.advance(task, x, iteration, step, &done, observer, tally)
    }

    /// Queries the learner where needed and solves the controllers the
    /// method asks for.
    fn solve_phase<D, C>(
        &mut self,
        at: &StepIn<'_, D, C, NX>,
        context: &StepContext,
        gps: Option<GpsPrior<'_, NX, NDX, NU>>,
        tally: &mut Tally,
    ) -> Result<Solved<NU>, AlgoError>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let kind = self.method.teacher();
        let lambda = self.lambda.current(self.method.lambda());
        let uses_prior = match kind {
            Teacher::ExpertOnly => false,
            Teacher::FirstControlKl => context.fitted && lambda > 0.0,
            Teacher::TrajectoryKl => gps.is_some(),
        };
        let wants_learner =
            (uses_prior && kind == Teacher::FirstControlKl) || self.method.queries_learner();
        let learner = match wants_learner {
            true => Some(self.learner.act(&self.obs)?),
            false => None,
        };
        let request = Request {
            dynamics: at.dynamics,
            cost: at.cost,
            x: at.x,
            teacher: kind,
            uses_prior,
            lambda,
            teacher_acts: self.method.actor() == Actor::Teacher,
            learner,
            gps,
        };
        let mut solved = self.solvers.solve(&request, &mut self.lambda, tally);
        solved.controllers.learner = learner.map(|action| Controller {
            source: ActionSource::Learner,
            action,
            labellable: false,
        });
        Ok(solved)
    }

    /// Samples the executed controller, adds the control noise and clamps;
    /// counts the step's task cost.
    fn execute<D, C>(
        &mut self,
        at: &StepIn<'_, D, C, NX>,
        choice: &Choice<NU>,
        tally: &mut Tally,
    ) -> Executed<NU>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let z = standard_normal::<NU>(&mut self.streams.action);
        let n = standard_normal::<NU>(&mut self.streams.action);
        let g = &choice.executed.action;
        let mut u = if self.config.sample_actions {
            sample(g, &z)
        } else {
            g.mean
        };
        u += n * self.config.control_noise;
        let u = at.dynamics.clamp_control(&u);
        let u = if u.iter().all(|v| v.is_finite()) {
            u
        } else {
            at.dynamics.nominal_control()
        };
        tally.cost_sum += {
            let c = at.cost.stage_cost(0, at.x, &u);
            if c.is_finite() { c.min(1e12) } else { 1e12 }
        };
        Executed {
            control: u,
            source: choice.executed.source,
        }
    }

    /// Counts the step's learner use and KL, appends the label to the
    /// dataset (returns its source when it was appended) and feeds the
    /// diagnostics.
    fn record<D, C>(
        &mut self,
        at: &StepIn<'_, D, C, NX>,
        solved: &Solved<NU>,
        choice: &Choice<NU>,
        executed: &Executed<NU>,
        tally: &mut Tally,
    ) -> Option<ActionSource>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        if executed.source == ActionSource::Learner {
            tally.learner_steps += 1;
        }
        if let Some(k) = solved.kl.filter(|k| k.is_finite()) {
            tally.kl_sum += k;
            tally.kl_count += 1;
        }
        let mut labelled = None;
        if let Some(l) = choice.label.filter(|l| l.labellable)
            && let Some(prec) = precision_of(&l.action.covariance)
            && self.dataset.push(&self.obs, l.action.mean, prec).is_ok()
        {
            labelled = Some(l.source);
        }
        if self.diagnostics.is_some() {
            self.diagnose(at, solved, choice);
        }
        labelled
    }

    /// The diagnostics' measurements of this step.
    fn diagnose<D, C>(
        &mut self,
        at: &StepIn<'_, D, C, NX>,
        solved: &Solved<NU>,
        choice: &Choice<NU>,
    ) where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let Some(d) = self.diagnostics.as_mut() else {
            return;
        };
        let label = choice.label;
        if solved.label_from_solver
            && let Some(l) = &label
        {
            let teacher_mean = solved
                .controllers
                .adaptive
                .map_or(l.action.mean, |a| a.action.mean);
            d.shadow_expert(
                at.dynamics,
                at.cost,
                at.x,
                at.step,
                &l.action,
                &teacher_mean,
            );
        }
        if !d.samples_step(at.step) {
            return;
        }
        let plan = if solved.label_from_solver {
            self.solvers.label_solver.solution().controls.as_slice()
        } else if label.map(|l| l.source) == Some(ActionSource::Adaptive) {
            self.solvers.teacher.planned_controls()
        } else {
            self.solvers.expert.planned_controls()
        };
        // Only a fitted learner is measured (DAgger queries the untrained
        // network in iteration 0).
        let learner_mean = match (&solved.controllers.learner, self.fits > 0) {
            (_, false) => None,
            (Some(l), true) => Some(l.action.mean),
            (None, true) => self.learner.act(&self.obs).ok().map(|a| a.mean),
        };
        d.sample_training_step(
            at.dynamics,
            at.cost,
            at.x,
            plan,
            label
                .filter(|l| l.labellable)
                .as_ref()
                .map(|l| &l.action.mean),
            &choice.executed.action.mean,
            learner_mean.as_ref(),
        );
    }

    /// Steps the robot, tests the new state, reports the step to `observer`
    /// and respawns after a failure (reset-free methods). Returns whether
    /// the step failed.
    #[allow(clippy::too_many_arguments)]
    fn advance<T: Task<NX, NDX, NU>>(
        &mut self,
        task: &mut T,
        x: SVector<f64, NX>,
        iteration: usize,
        step: usize,
        done: &Done<'_, NU>,
        observer: &mut dyn StepObserver<NX, NU>,
        tally: &mut Tally,
    ) -> Result<bool, AlgoError> {
        let u = &done.executed.control;
        let x_next = task.dynamics().step(&x, u);
        let failed = task.failure(&x_next);
        tally.steps += 1;
        let c = &done.solved.controllers;
        let mean = |g: &Option<Controller<NU>>| g.as_ref().map(|g| g.action.mean);
        let (learner, expert, adaptive) = (mean(&c.learner), mean(&c.expert), mean(&c.adaptive));
        let label = done.labelled.and(done.choice.label.map(|l| l.action.mean));
        observer.on_step(&StepInfo {
            iteration,
            step,
            state: &x,
            observation: &self.obs,
            executed: done.executed.source,
            control: u,
            labelled: done.labelled,
            label_mean: label.as_ref(),
            learner_mean: learner.as_ref(),
            expert_mean: expert.as_ref(),
            adaptive_mean: adaptive.as_ref(),
            crashed: failed.is_some(),
        });
        let x_now = match failed {
            None => x_next,
            Some(f) => {
                match f {
                    Failure::Crash => tally.crashes += 1,
                    Failure::LeftEnvelope => tally.envelope_exits += 1,
                }
                if self.method.conditions().is_some() {
                    x
                } else {
                    self.respawn(task, &x)?
                }
            }
        };
        self.x = Some(x_now);
        task.after_step(&x_now, &mut self.streams.task);
        Ok(failed.is_some())
    }

    /// The state after a failure from `x`: the task's respawn, with every
    /// warm start dropped.
    fn respawn<T: Task<NX, NDX, NU>>(
        &mut self,
        task: &mut T,
        x: &SVector<f64, NX>,
    ) -> Result<SVector<f64, NX>, AlgoError> {
        let x_now = task.respawn(x, &mut self.streams.task)?;
        self.solvers.reset();
        if let Some(d) = self.diagnostics.as_mut() {
            d.reset_shadow();
        }
        Ok(x_now)
    }
}
