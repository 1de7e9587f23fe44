//! The paper's training methods as small units (Table I): each says which
//! teacher it needs, who acts and who labels. The trainer
//! ([`TaskTrainer`](crate::TaskTrainer)) does the rest for every method, so a
//! new method is one new implementation of [`TrainingMethod`].
//!
//! | unit | teacher besides `π*` | acts | labels |
//! |---|---|---|---|
//! | [`Supervised`] | none | [`Actor::Teacher`] (= `π*`) | `π*` |
//! | [`Dagger`] | none | [`Actor::Mixture`]: `π*` w.p. `β_i`, else `π_θ` | `π*` |
//! | [`Coaching`] | `π_λ` ([`Teacher::FirstControlKl`]) | [`Actor::Mixture`] | `π_λ` |
//! | [`Plato`] | `π_λ` ([`Teacher::FirstControlKl`]) | [`Actor::Teacher`] (= `π_λ`) | `π*` |
//! | [`MpcGps`] | `π_λ^GPS` ([`Teacher::TrajectoryKl`]), episodic | [`Actor::Teacher`] | `π_λ^GPS` |
//! | [`PlatoEpisodic`] | `π_λ`, on MPC-GPS's episodes | [`Actor::Teacher`] | `π*` |

use crate::error::{AlgoError, check_usize};
use crate::schedule::BetaSchedule;
use crate::training_method::{ActionSource, Actor, Teacher, TrainingMethod, check_lambda};

/// Supervised learning: execute and label `π*`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Supervised;

/// DAgger: execute the per-step mixture of `π*` and `π_θ`, label `π*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dagger {
    /// Mixing schedule `β_i`.
    pub schedule: BetaSchedule,
}

/// DAgger with coaching (He et al. 2012): the mixture acts, the coach `π_λ`
/// labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coaching {
    /// Mixing schedule `β_i`.
    pub schedule: BetaSchedule,
    /// The coach's KL weight, in `[0, 1e9]`.
    pub lambda: f64,
}

/// PLATO: the adaptive teacher `π_λ` acts, `π*` labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plato {
    /// KL weight, in `[0, 1e9]`.
    pub lambda: f64,
}

/// MPC-GPS (Zhang et al. 2016): episodes from fixed starts; `π_λ^GPS` acts
/// and labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcGps {
    /// KL weight, in `[0, 1e9]`.
    pub lambda: f64,
    /// Fixed start conditions (episodes per iteration), in `1..=64`.
    pub conditions: usize,
}

/// PLATO on MPC-GPS's episodes: `π_λ` acts, `π*` labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatoEpisodic {
    /// KL weight, in `[0, 1e9]`.
    pub lambda: f64,
    /// Fixed start conditions (episodes per iteration), in `1..=64`.
    pub conditions: usize,
}

/// `β` of a method whose teacher acts: 1 (supervised) when `λ = 0`, else 0.
fn teacher_beta(lambda: f64) -> f64 {
    if lambda == 0.0 { 1.0 } else { 0.0 }
}

impl<const NU: usize> TrainingMethod<NU> for Supervised {
    fn name(&self) -> String {
        "supervised".into()
    }
}

impl<const NU: usize> TrainingMethod<NU> for Dagger {
    fn name(&self) -> String {
        format!("dagger({})", self.schedule.name())
    }
    fn actor(&self) -> Actor {
        Actor::Mixture
    }
    fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        self.schedule.beta(iteration, iterations)
    }
    fn validate(&self) -> Result<(), AlgoError> {
        self.schedule.validate("Method::Dagger::schedule")
    }
}

impl<const NU: usize> TrainingMethod<NU> for Coaching {
    fn name(&self) -> String {
        format!("coaching({},lambda={})", self.schedule.name(), self.lambda)
    }
    fn teacher(&self) -> Teacher {
        Teacher::FirstControlKl
    }
    fn lambda(&self) -> f64 {
        self.lambda
    }
    fn actor(&self) -> Actor {
        Actor::Mixture
    }
    fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        self.schedule.beta(iteration, iterations)
    }
    fn label(&self) -> ActionSource {
        ActionSource::Adaptive
    }
    fn validate(&self) -> Result<(), AlgoError> {
        self.schedule.validate("Method::DaggerCoaching::schedule")?;
        check_lambda("Method::DaggerCoaching::lambda", self.lambda)
    }
}

impl<const NU: usize> TrainingMethod<NU> for Plato {
    fn name(&self) -> String {
        format!("plato(lambda={})", self.lambda)
    }
    fn teacher(&self) -> Teacher {
        Teacher::FirstControlKl
    }
    fn lambda(&self) -> f64 {
        self.lambda
    }
    fn beta(&self, _: usize, _: usize) -> f64 {
        teacher_beta(self.lambda)
    }
    fn adapts_lambda(&self) -> bool {
        true
    }
    fn validate(&self) -> Result<(), AlgoError> {
        check_lambda("Method::Plato::lambda", self.lambda)
    }
}

/// Name of an episodic method: `kind(lambda=…,conditions=…)`.
fn episodic_name(kind: &str, lambda: f64, conditions: usize) -> String {
    format!("{kind}(lambda={lambda},conditions={conditions})")
}

/// Checks an episodic method's `λ` and conditions (`Method::<variant>::…`).
fn check_episodic(variant: &str, lambda: f64, conditions: usize) -> Result<(), AlgoError> {
    check_lambda(&format!("Method::{variant}::lambda"), lambda)?;
    check_usize(&format!("Method::{variant}::conditions"), conditions, 1, 64)
}

impl<const NU: usize> TrainingMethod<NU> for MpcGps {
    fn name(&self) -> String {
        episodic_name("mpc_gps", self.lambda, self.conditions)
    }
    fn teacher(&self) -> Teacher {
        Teacher::TrajectoryKl
    }
    fn lambda(&self) -> f64 {
        self.lambda
    }
    fn beta(&self, _: usize, _: usize) -> f64 {
        0.0
    }
    fn label(&self) -> ActionSource {
        ActionSource::Adaptive
    }
    fn conditions(&self) -> Option<usize> {
        Some(self.conditions)
    }
    fn validate(&self) -> Result<(), AlgoError> {
        check_episodic("MpcGps", self.lambda, self.conditions)
    }
}

impl<const NU: usize> TrainingMethod<NU> for PlatoEpisodic {
    fn name(&self) -> String {
        episodic_name("plato_episodic", self.lambda, self.conditions)
    }
    fn teacher(&self) -> Teacher {
        Teacher::FirstControlKl
    }
    fn lambda(&self) -> f64 {
        self.lambda
    }
    fn beta(&self, _: usize, _: usize) -> f64 {
        teacher_beta(self.lambda)
    }
    fn conditions(&self) -> Option<usize> {
        Some(self.conditions)
    }
    fn validate(&self) -> Result<(), AlgoError> {
        check_episodic("PlatoEpisodic", self.lambda, self.conditions)
    }
}
