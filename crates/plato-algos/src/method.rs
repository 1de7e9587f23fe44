//! The paper's methods as one serde enum ([`Method`]), the form experiment
//! files and records name them by.

use serde::{Deserialize, Serialize};

use plato_policy::{Dataset, Policy};

use crate::dart::Dart;
use crate::error::AlgoError;
use crate::methods;
use crate::schedule::BetaSchedule;
use crate::seeds::TaskRng;
use crate::training_method::{
    ActionSource, Actor, Choice, Controllers, StepContext, Teacher, TrainingMethod,
};

/// A teacher/supervisor pair (the paper's Table I plus MPC-GPS).
///
/// | method | executed action | label |
/// |---|---|---|
/// | [`Supervised`](Method::Supervised) | `u ~ π*` | `π*` |
/// | [`Dagger`](Method::Dagger) | per step: `u ~ π*` with prob. `β_i`, else `u ~ π_θ` | `π*` |
/// | [`DaggerCoaching`](Method::DaggerCoaching) | per step: `u ~ π*` with prob. `β_i`, else `u ~ π_θ` | `π_λ` (the coach) |
/// | [`Plato`](Method::Plato) | `u ~ π_λ` | `π*` |
/// | [`MpcGps`](Method::MpcGps) | `u ~ π_λ^GPS` (episodic, deterministic resets) | `π_λ^GPS` |
/// | [`PlatoEpisodic`](Method::PlatoEpisodic) | `u ~ π_λ` (MPC-GPS's episodes and resets) | `π*` |
/// | [`Dart`](Method::Dart) (not in the paper) | `u ~ N(μ*, Σ_DART)` | `π*` |
///
/// * `π*` is the MPC (max-entropy iLQG) controller for the task cost alone,
///   solved from the true state `x_t`.
/// * `π_λ` is the MPC controller for `J_t(π | x_t) + λ KL(π(u_t|x_t) ‖ π_θ(u_t|o_t))`:
///   the KL acts on the first control of the horizon only (the observation
///   `o_t` is only known now), through an action prior.
/// * `π_θ` is the learned Gaussian MLP evaluated at the (noisy) observation.
/// * `π_λ^GPS` is MPC with a KL term at every knot of the horizon towards the
///   policy linearised around the previous rollout of the same start state
///   (see [`TaskTrainer`](crate::TaskTrainer) for the exact construction).
///
/// DAgger mixes *per control step*: at every step an independent
/// `Bernoulli(β_i)` draw decides whether the expert's or the learner's sample
/// is executed (as the `imitation` library does), rather than per flight.
/// With `λ = 0`, [`Plato`](Method::Plato) is exactly
/// [`Supervised`](Method::Supervised) (the prior solve is skipped and the
/// random streams are consumed identically); `λ → ∞` approaches DAgger 1-0.
///
/// Until the learner has been fitted once, it carries no information: the KL
/// terms of [`Plato`](Method::Plato), [`DaggerCoaching`](Method::DaggerCoaching)
/// and [`MpcGps`](Method::MpcGps) are dropped (the unfitted learner is taken as
/// infinitely broad), so the first iteration of every method is supervised
/// learning with `π*` (all β schedules start at 1).
///
/// In an experiment file (TOML) a method is a table with its `kind` and
/// parameters: `{ kind = "plato", lambda = 10.0 }`, `{ kind = "dagger",
/// schedule = "one_zero" }`, `{ kind = "coaching", schedule =
/// "linear_half", lambda = 10.0 }`, `{ kind = "mpc_gps", lambda = 10.0,
/// conditions = 4 }`, `{ kind = "supervised" }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Method {
    /// Execute and label the expert `π*` (`λ = 0`).
    Supervised,
    /// DAgger: execute the per-step mixture `β_i π* + (1 − β_i) π_θ`, label `π*`.
    Dagger {
        /// Mixing schedule.
        schedule: BetaSchedule,
    },
    /// DAgger with coaching (He et al. 2012): execute the per-step mixture
    /// `β_i π* + (1 − β_i) π_θ`, label the coach `π_λ` (PLATO's adaptive
    /// teacher, as in the paper's experiments). Its `kind` is `"coaching"`.
    #[serde(rename = "coaching", alias = "dagger_coaching")]
    DaggerCoaching {
        /// Mixing schedule.
        schedule: BetaSchedule,
        /// KL weight of the coach, in `[0, 1e9]` (dimensionless: it multiplies
        /// a KL divergence added to a task cost).
        lambda: f64,
    },
    /// PLATO: execute the adaptive teacher `π_λ`, label `π*`.
    Plato {
        /// KL weight, in `[0, 1e9]`.
        lambda: f64,
    },
    /// MPC-GPS (Zhang et al. 2016): episodic training with deterministic
    /// resets to `conditions` fixed start states (each with its own fixed
    /// world); the MPC carries a KL term towards the learner linearised
    /// around the previous rollout at every knot. Each iteration's flight
    /// time is split evenly over the conditions.
    MpcGps {
        /// KL weight, in `[0, 1e9]`.
        lambda: f64,
        /// Number of fixed start states (episodes per iteration), in `1..=64`.
        conditions: usize,
    },
    /// PLATO on MPC-GPS's episodic conditions: the same fixed start states,
    /// worlds and resets as [`MpcGps`](Method::MpcGps) with the same
    /// `conditions`, PLATO's teacher `π_λ` and label `π*`. Against MPC-GPS
    /// it isolates the algorithms from the resets; against
    /// [`Plato`](Method::Plato), the resets from the algorithm.
    PlatoEpisodic {
        /// KL weight, in `[0, 1e9]`.
        lambda: f64,
        /// Number of fixed start states (episodes per iteration), in `1..=64`.
        conditions: usize,
    },
    /// DART (Laskey et al. 2017), not in the paper: the expert acts with
    /// injected noise matched to the learner's error, the noise-free expert
    /// labels (see [`Dart`]).
    Dart {
        /// Multiplier of the learner's error covariance, in `[0, 1e6]`.
        scale: f64,
    },
}

impl Method {
    /// Calls `f` with the method's unit (its row of Table I: [`Supervised`](crate::Supervised),
    /// [`Dagger`](crate::Dagger), [`Coaching`](crate::Coaching), [`Plato`](crate::Plato),
    /// [`MpcGps`](crate::MpcGps), [`PlatoEpisodic`](crate::PlatoEpisodic); or [`Dart`]).
    pub fn with_unit<const NU: usize, R>(&self, f: impl FnOnce(&dyn TrainingMethod<NU>) -> R) -> R {
        f(self.unit::<NU>().as_ref())
    }

    /// The method's unit, to train with ([`TaskTrainer`](crate::TaskTrainer)
    /// takes it as its method): a fresh one, so a stateful unit
    /// ([`Dart`]) starts from scratch.
    pub fn unit<const NU: usize>(&self) -> MethodUnit<NU> {
        match *self {
            Method::Supervised => Box::new(methods::Supervised),
            Method::Dagger { schedule } => Box::new(methods::Dagger { schedule }),
            Method::DaggerCoaching { schedule, lambda } => {
                Box::new(methods::Coaching { schedule, lambda })
            }
            Method::Plato { lambda } => Box::new(methods::Plato { lambda }),
            Method::MpcGps { lambda, conditions } => {
                Box::new(methods::MpcGps { lambda, conditions })
            }
            Method::PlatoEpisodic { lambda, conditions } => {
                Box::new(methods::PlatoEpisodic { lambda, conditions })
            }
            Method::Dart { scale } => Box::new(Dart::<NU>::new(scale)),
        }
    }

    /// A stable identifier including the parameters, e.g. `"plato(lambda=1)"`,
    /// `"dagger(one_zero)"`, `"coaching(linear_half,lambda=1)"`,
    /// `"mpc_gps(lambda=1,conditions=4)"`, `"supervised"`.
    pub fn name(&self) -> String {
        self.with_unit::<1, _>(|m| m.name())
    }

    /// The KL weight `λ` of the adaptive teacher (0 for methods without one).
    pub fn lambda(&self) -> f64 {
        self.with_unit::<1, _>(|m| m.lambda())
    }

    /// Mixing weight `β_i` of iteration `iteration` of `iterations`: the
    /// per-step probability of executing the expert in the DAgger variants.
    /// 1 for [`Supervised`](Method::Supervised) and for
    /// [`Plato`](Method::Plato) with `λ = 0` (which is supervised learning);
    /// 0 for [`Plato`](Method::Plato) with `λ > 0` and
    /// [`MpcGps`](Method::MpcGps), which execute `π_λ` instead.
    pub fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        self.with_unit::<1, _>(|m| m.beta(iteration, iterations))
    }

    /// Whether training is episodic with deterministic resets (MPC-GPS and
    /// PLATO on its conditions).
    pub fn is_episodic(&self) -> bool {
        self.conditions().is_some()
    }

    /// The fixed start conditions of an episodic method.
    pub fn conditions(&self) -> Option<usize> {
        self.with_unit::<1, _>(|m| m.conditions())
    }

    /// Which controller labels the dataset.
    pub fn label_source(&self) -> ActionSource {
        self.with_unit::<1, _>(|m| m.label())
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field (`"Method::Plato::lambda"`, …).
    pub fn validate(&self) -> Result<(), AlgoError> {
        self.with_unit::<1, _>(|m| m.validate())
    }
}

/// A method's unit as the trainer owns it (the unit may keep state across
/// iterations, e.g. [`Dart`]'s noise).
pub type MethodUnit<const NU: usize> = Box<dyn TrainingMethod<NU> + Send>;

impl<const NU: usize> TrainingMethod<NU> for MethodUnit<NU> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn teacher(&self) -> Teacher {
        (**self).teacher()
    }
    fn lambda(&self) -> f64 {
        (**self).lambda()
    }
    fn adapts_lambda(&self) -> bool {
        (**self).adapts_lambda()
    }
    fn actor(&self) -> Actor {
        (**self).actor()
    }
    fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        (**self).beta(iteration, iterations)
    }
    fn label(&self) -> ActionSource {
        (**self).label()
    }
    fn queries_learner(&self) -> bool {
        (**self).queries_learner()
    }
    fn choose(
        &self,
        step: &StepContext,
        controllers: &Controllers<NU>,
        rng: &mut TaskRng,
    ) -> Result<Choice<NU>, AlgoError> {
        (**self).choose(step, controllers, rng)
    }
    fn after_fit(&mut self, learner: &dyn Policy<NU>, data: &Dataset<NU>) -> Result<(), AlgoError> {
        (**self).after_fit(learner, data)
    }
    fn conditions(&self) -> Option<usize> {
        (**self).conditions()
    }
    fn validate(&self) -> Result<(), AlgoError> {
        (**self).validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_stable() {
        let ms = [
            Method::Supervised,
            Method::Dagger {
                schedule: BetaSchedule::OneZero,
            },
            Method::DaggerCoaching {
                schedule: BetaSchedule::LinearHalf,
                lambda: 1.0,
            },
            Method::Plato { lambda: 1.0 },
            Method::Plato { lambda: 0.5 },
            Method::MpcGps {
                lambda: 1.0,
                conditions: 4,
            },
        ];
        let names: std::collections::HashSet<String> = ms.iter().map(|m| m.name()).collect();
        assert_eq!(names.len(), ms.len());
        assert_eq!(ms[3].name(), "plato(lambda=1)");
        assert_eq!(ms[1].name(), "dagger(one_zero)");
    }

    #[test]
    fn roles_follow_table_one() {
        assert_eq!(Method::Supervised.label_source(), ActionSource::Expert);
        assert_eq!(
            Method::Plato { lambda: 2.0 }.label_source(),
            ActionSource::Expert
        );
        let c = Method::DaggerCoaching {
            schedule: BetaSchedule::OneZero,
            lambda: 1.0,
        };
        assert_eq!(c.label_source(), ActionSource::Adaptive);
        assert_eq!(c.beta(0, 5), 1.0);
        assert_eq!(c.beta(1, 5), 0.0);
        assert_eq!(Method::Plato { lambda: 2.0 }.beta(0, 5), 0.0);
        assert_eq!(Method::Plato { lambda: 0.0 }.beta(0, 5), 1.0);
        assert_eq!(Method::Supervised.beta(3, 5), 1.0);
    }

    #[test]
    fn lambda_is_validated_with_field_name() {
        let e = Method::Plato { lambda: -1.0 }.validate().unwrap_err();
        assert!(e.to_string().contains("Method::Plato::lambda"), "{e}");
        let e = Method::Plato { lambda: f64::NAN }.validate().unwrap_err();
        assert!(e.to_string().contains("[0, 1e9]"), "{e}");
        let e = Method::MpcGps {
            lambda: 1.0,
            conditions: 0,
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("conditions"), "{e}");
    }
}
