//! The training methods: who acts and who labels.

use serde::{Deserialize, Serialize};

use crate::error::AlgoError;
use crate::methods::{self, Actor, Teacher, TrainingMethod};
use crate::schedule::BetaSchedule;

/// Largest accepted KL weight `λ` (beyond it the teacher is numerically the
/// learner; use DAgger with [`BetaSchedule::OneZero`] for `λ → ∞`).
pub const MAX_LAMBDA: f64 = 1e9;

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
///
/// * `π*` is the MPC (max-entropy iLQG) controller for the task cost alone,
///   solved from the true state `x_t`.
/// * `π_λ` is the MPC controller for `J_t(π | x_t) + λ KL(π(u_t|x_t) ‖ π_θ(u_t|o_t))`:
///   the KL acts on the first control of the horizon only (the observation
///   `o_t` is only known now), through an action prior.
/// * `π_θ` is the learned Gaussian MLP evaluated at the (noisy) observation.
/// * `π_λ^GPS` is MPC with a KL term at every knot of the horizon towards the
///   policy linearised around the previous rollout of the same start state
///   (see [`Trainer`](crate::Trainer) for the exact construction).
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
    /// teacher, as in the paper's experiments).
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
}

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

impl Method {
    /// Calls `f` with the method's unit (its row of Table I, [`crate::methods`]).
    pub fn with_unit<R>(&self, f: impl FnOnce(&dyn TrainingMethod) -> R) -> R {
        match *self {
            Method::Supervised => f(&methods::Supervised),
            Method::Dagger { schedule } => f(&methods::Dagger { schedule }),
            Method::DaggerCoaching { schedule, lambda } => {
                f(&methods::Coaching { schedule, lambda })
            }
            Method::Plato { lambda } => f(&methods::Plato { lambda }),
            Method::MpcGps { lambda, conditions } => f(&methods::MpcGps { lambda, conditions }),
            Method::PlatoEpisodic { lambda, conditions } => {
                f(&methods::PlatoEpisodic { lambda, conditions })
            }
        }
    }

    /// A stable identifier including the parameters, e.g. `"plato(lambda=1)"`,
    /// `"dagger(one_zero)"`, `"coaching(linear_half,lambda=1)"`,
    /// `"mpc_gps(lambda=1,conditions=4)"`, `"supervised"`.
    pub fn name(&self) -> String {
        self.with_unit(|m| m.name())
    }

    /// The KL weight `λ` of the adaptive teacher (0 for methods without one).
    pub fn lambda(&self) -> f64 {
        self.with_unit(|m| m.lambda())
    }

    /// Mixing weight `β_i` of iteration `iteration` of `iterations`: the
    /// per-step probability of executing the expert in the DAgger variants.
    /// 1 for [`Supervised`](Method::Supervised) and for
    /// [`Plato`](Method::Plato) with `λ = 0` (which is supervised learning);
    /// 0 for [`Plato`](Method::Plato) with `λ > 0` and
    /// [`MpcGps`](Method::MpcGps), which execute `π_λ` instead.
    pub fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        self.with_unit(|m| m.beta(iteration, iterations))
    }

    /// Whether training is episodic with deterministic resets (MPC-GPS and
    /// PLATO on its conditions).
    pub fn is_episodic(&self) -> bool {
        self.conditions().is_some()
    }

    /// The fixed start conditions of an episodic method.
    pub fn conditions(&self) -> Option<usize> {
        self.with_unit(|m| m.conditions())
    }

    /// Which controller labels the dataset.
    pub fn label_source(&self) -> ActionSource {
        self.with_unit(|m| m.label())
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field (`"Method::Plato::lambda"`, …).
    pub fn validate(&self) -> Result<(), AlgoError> {
        self.with_unit(|m| m.validate())
    }
}

/// The configuration enum is a method too: it delegates to its unit.
impl TrainingMethod for Method {
    fn name(&self) -> String {
        Method::name(self)
    }
    fn teacher(&self) -> Teacher {
        self.with_unit(|m| m.teacher())
    }
    fn lambda(&self) -> f64 {
        Method::lambda(self)
    }
    fn actor(&self) -> Actor {
        self.with_unit(|m| m.actor())
    }
    fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        Method::beta(self, iteration, iterations)
    }
    fn label(&self) -> ActionSource {
        self.label_source()
    }
    fn conditions(&self) -> Option<usize> {
        Method::conditions(self)
    }
    fn adapts_lambda(&self) -> bool {
        self.with_unit(|m| m.adapts_lambda())
    }
    fn validate(&self) -> Result<(), AlgoError> {
        Method::validate(self)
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
