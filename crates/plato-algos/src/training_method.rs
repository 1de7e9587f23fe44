//! What a training method decides: the [`TrainingMethod`] trait.

use plato_policy::{Dataset, GaussianAction, Policy};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_f64};
use crate::seeds::TaskRng;

/// Largest accepted KL weight `λ` (beyond it the teacher is numerically the
/// learner; use DAgger 1-0 for `λ → ∞`).
pub const MAX_LAMBDA: f64 = 1e9;

/// Which controller produced an action (executed or label).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSource {
    /// The MPC expert `π*` (task cost only).
    Expert,
    /// The adaptive MPC teacher `π_λ` (task cost plus KL towards the learner);
    /// for MPC-GPS, its per-knot variant.
    Adaptive,
    /// The learned policy `π_θ`.
    Learner,
}

/// The teacher a method solves besides the expert `π*` (the MPC on the task
/// cost alone).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Teacher {
    /// None: only `π*`.
    ExpertOnly,
    /// `π_λ`: the MPC on `J + λ KL(π ‖ π_θ(·|o_t))`, the KL on the first
    /// control (an [`ActionPrior`](plato_ilqg::ActionPrior)). Used once the
    /// learner has been fitted and `λ > 0`; `π*` otherwise.
    FirstControlKl,
    /// `π_λ^GPS`: the MPC with a KL term at every knot towards the learner
    /// linearised along the previous episode of the same condition
    /// (MPC-GPS; episodic methods only).
    TrajectoryKl,
}

/// Who executes the control at a training step (the paper's grid).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Actor {
    /// The method's teacher (`π_λ` when it was solved, else `π*`).
    Teacher,
    /// Per step, `π*` with probability `β_i` ([`TrainingMethod::beta`]),
    /// else the learner `π_θ` (DAgger's mixture, one draw per step).
    Mixture,
}

/// One controller of a step: a Gaussian over the controls and where it
/// came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<const NU: usize> {
    /// Which controller it is.
    pub source: ActionSource,
    /// Its Gaussian (control units).
    pub action: GaussianAction<NU>,
    /// Whether it may label the dataset (false for a solve that fell back to
    /// the nominal control, and for the learner).
    pub labellable: bool,
}

/// The controllers solved at one step (see [`TrainingMethod`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controllers<const NU: usize> {
    /// The expert `π*`, when solved.
    pub expert: Option<Controller<NU>>,
    /// The method's teacher `π_λ` (or `π_λ^GPS`), when solved.
    pub adaptive: Option<Controller<NU>>,
    /// The learner `π_θ`, when queried.
    pub learner: Option<Controller<NU>>,
}

impl<const NU: usize> Controllers<NU> {
    /// The teacher when it was solved, else the expert.
    pub fn teacher_or_expert(&self) -> Option<Controller<NU>> {
        self.adaptive.or(self.expert)
    }
}

/// Where a step stands in the run, for [`TrainingMethod::choose`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct StepContext {
    /// Training iteration, from 0.
    pub iteration: usize,
    /// Planned iterations `N`.
    pub iterations: usize,
    /// [`TrainingMethod::beta`] of this iteration.
    pub beta: f64,
    /// Whether the learner has been fitted at least once.
    pub fitted: bool,
}

/// A method's decision at one step: the controller executed (a sample of
/// it, plus control noise) and the label appended to the dataset (none: the
/// step does not label).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice<const NU: usize> {
    /// The executed controller.
    pub executed: Controller<NU>,
    /// The label, if any.
    pub label: Option<Controller<NU>>,
}

/// One training method: which controllers it needs, who acts and who
/// labels. Everything else (solving, noise, the dataset, fits, failures and
/// respawns, records) is common to all methods.
///
/// At every control step the trainer (1) solves the expert `π*` and, if the
/// method asks for one, a [`Teacher`] (`π_λ`), and queries the learner
/// `π_θ` when the method needs it; (2) asks the method's
/// [`choose`](TrainingMethod::choose) who acts and who labels; (3) executes
/// a sample of the chosen controller ([`Choice`]) and appends the label to
/// the dataset. The solved controllers are a [`Controllers`].
/// The default `choose` is the paper's grid (Table I) from
/// [`actor`](TrainingMethod::actor) and [`label`](TrainingMethod::label);
/// a method outside it overrides `choose` (and, if it learns from the
/// learner's fits, [`after_fit`](TrainingMethod::after_fit)).
///
/// Only [`name`](TrainingMethod::name) is required; the defaults are
/// supervised learning (the expert acts and labels). The paper's methods
/// set [`teacher`](TrainingMethod::teacher), [`actor`](TrainingMethod::actor)
/// and [`label`](TrainingMethod::label); a method outside the paper's grid
/// overrides [`choose`](TrainingMethod::choose).
pub trait TrainingMethod<const NU: usize> {
    /// A stable identifier including the parameters, e.g.
    /// `"plato(lambda=10)"` (used in records).
    fn name(&self) -> String;

    /// The teacher besides `π*`. Default: none ([`Teacher::ExpertOnly`]).
    fn teacher(&self) -> Teacher {
        Teacher::ExpertOnly
    }

    /// The KL weight `λ` of that teacher (0 without one), dimensionless.
    /// Default 0.
    fn lambda(&self) -> f64 {
        0.0
    }

    /// Whether `λ` follows the trainer's
    /// [`LambdaAdaptation`](crate::LambdaAdaptation). Default false.
    fn adapts_lambda(&self) -> bool {
        false
    }

    /// Who acts in the paper's grid. Default: the teacher.
    fn actor(&self) -> Actor {
        Actor::Teacher
    }

    /// The probability that `π*` acts at a step of iteration `iteration`
    /// of `iterations` (recorded as `β`; the mixture's weight for
    /// [`Actor::Mixture`]). Default 1.
    fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        let _ = (iteration, iterations);
        1.0
    }

    /// Who labels in the paper's grid: [`ActionSource::Expert`] (`π*`, the
    /// default) or [`ActionSource::Adaptive`] (the teacher, `π*` when it
    /// was not solved).
    fn label(&self) -> ActionSource {
        ActionSource::Expert
    }

    /// Whether the learner is queried at every step (besides the steps
    /// where the teacher needs it). Default: for [`Actor::Mixture`].
    fn queries_learner(&self) -> bool {
        self.actor() == Actor::Mixture
    }

    /// Who acts and who labels at one step, from the solved `controllers`;
    /// `rng` is the method's own stream (DAgger's mixture draws). Default:
    /// [`paper_choice`] with [`actor`](TrainingMethod::actor) and
    /// [`label`](TrainingMethod::label).
    ///
    /// # Errors
    /// If the controller to execute was not solved.
    fn choose(
        &self,
        step: &StepContext,
        controllers: &Controllers<NU>,
        rng: &mut TaskRng,
    ) -> Result<Choice<NU>, AlgoError> {
        paper_choice(self.actor(), self.label(), step, controllers, rng)
    }

    /// Called after every fit of the learner on the aggregated `data`
    /// (e.g. to estimate a noise level from the learner's errors). Default:
    /// nothing.
    ///
    /// # Errors
    /// The method's own.
    fn after_fit(&mut self, learner: &dyn Policy<NU>, data: &Dataset<NU>) -> Result<(), AlgoError> {
        let _ = (learner, data);
        Ok(())
    }

    /// The number of fixed start conditions of an episodic method (MPC-GPS),
    /// `None` for reset-free training (default).
    fn conditions(&self) -> Option<usize> {
        None
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    fn validate(&self) -> Result<(), AlgoError> {
        Ok(())
    }
}

/// The paper's grid: `actor` executes ([`Actor::Teacher`]: the teacher, or
/// `π*` when it was not solved; [`Actor::Mixture`]: `π*` with probability
/// `β`, one draw from `rng` per step, else the learner) and `label` labels
/// ([`ActionSource::Adaptive`]: the teacher, or `π*`; otherwise `π*`).
///
/// # Errors
/// [`AlgoError::Component`] if the executed controller was not solved.
pub fn paper_choice<const NU: usize>(
    actor: Actor,
    label: ActionSource,
    step: &StepContext,
    controllers: &Controllers<NU>,
    rng: &mut TaskRng,
) -> Result<Choice<NU>, AlgoError> {
    let executed = match actor {
        Actor::Mixture => {
            let draw: f64 = rng.random();
            if draw < step.beta {
                controllers.expert
            } else {
                controllers.learner
            }
        }
        Actor::Teacher => controllers.teacher_or_expert(),
    };
    let label = match label {
        ActionSource::Adaptive => controllers.teacher_or_expert(),
        _ => controllers.expert,
    };
    let executed = executed.ok_or_else(|| {
        AlgoError::component_message("plato-algos", "the chosen controller was not solved")
    })?;
    Ok(Choice { executed, label })
}

/// Checks a KL weight.
pub(crate) fn check_lambda(field: &str, lambda: f64) -> Result<(), AlgoError> {
    check_f64(
        field,
        lambda,
        |v| (0.0..=MAX_LAMBDA).contains(&v),
        "a value in [0, 1e9]",
    )
}
