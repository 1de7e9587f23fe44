//! The settings of the training loop that do not depend on the robot:
//! [`LoopConfig`] and the MPC teachers ([`TeacherConfig`], [`AdaptiveSolve`]);
//! the evaluation protocol ([`EvalProtocol`]) has a module of its own.

use serde::{Deserialize, Serialize};

use crate::diagnostics::DiagnosticsConfig;
use crate::error::{AlgoError, check_f64, check_usize};
use crate::lambda::LambdaAdaptation;
use crate::protocol::EvalProtocol;

/// The settings of the training loop that do not depend on the robot.
///
/// `F` is the learner's fit configuration ([`Learner::FitConfig`](crate::Learner::FitConfig)).
/// The default is 10 iterations of 60 s of flight with the default
/// teachers, sampled actions, no control noise and the default evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopConfig<F> {
    /// Training iterations `N`, in `1..=10000`.
    pub iterations: usize,
    /// Simulated time of the training flight per iteration (s), in
    /// `(0, 1e6]` (for episodic methods, split evenly over the conditions).
    pub flight_time_s: f64,
    /// The MPC teachers.
    pub teacher: TeacherConfig,
    /// If true (Algorithm 1), the executed action is a sample of the chosen
    /// Gaussian controller; if false its mean. Control noise is added in
    /// both cases.
    pub sample_actions: bool,
    /// Standard deviation of the Gaussian noise added to every executed
    /// control entry (in the control's units), `≥ 0`.
    pub control_noise: f64,
    /// The learner's fit, once per iteration (its seed is derived from the
    /// run's).
    pub fit: F,
    /// Opt-in learning diagnostics.
    pub diagnostics: DiagnosticsConfig,
    /// How the learner is evaluated after every iteration.
    pub evaluation: EvalProtocol,
}

impl<F: Default> Default for LoopConfig<F> {
    fn default() -> Self {
        Self {
            iterations: 10,
            flight_time_s: 60.0,
            teacher: TeacherConfig::default(),
            sample_actions: true,
            control_noise: 0.0,
            fit: F::default(),
            diagnostics: DiagnosticsConfig::default(),
            evaluation: EvalProtocol::default(),
        }
    }
}

impl<F> LoopConfig<F> {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("LoopConfig::iterations", self.iterations, 1, 10000)?;
        check_f64(
            "LoopConfig::flight_time_s",
            self.flight_time_s,
            |v| v > 0.0 && v <= 1e6,
            "a duration in (0, 1e6] s",
        )?;
        check_f64(
            "LoopConfig::control_noise",
            self.control_noise,
            |v| v >= 0.0,
            "a standard deviation >= 0",
        )?;
        self.teacher.validate()?;
        self.diagnostics.validate()?;
        self.evaluation.validate()
    }
}

/// How the adaptive teacher `π_λ` (PLATO's executed controller, the coach
/// of DAgger with coaching) is obtained at each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdaptiveSolve {
    /// A second receding-horizon MPC (its own warm start) with the learner
    /// `N(μ_θ(o_t), Σ_θ)` as an [`ActionPrior`](plato_ilqg::ActionPrior) on
    /// the first control, weighted `λ`; PLATO's label `π*` is then solved
    /// by the expert MPC (or from that MPC's plan, see
    /// [`TeacherConfig::label_from_teacher_plan`]). Two solves per step. The
    /// default.
    #[default]
    Mpc,
    /// Closed form from the expert's solve: the KL term acts on the first
    /// control only, so `π_λ` and `π*` share the cost-to-go from knot 1
    /// on, and in iLQG's local quadratic model
    /// `π_λ(u_0) ∝ exp(−Q*(u_0)/(α+λ)) · π_θ(u_0)^{λ/(α+λ)}` with
    /// `Q*(u) ≈ ½ (u − μ*)ᵀ Quu (u − μ*)`, `Quu = α Σ*⁻¹`:
    /// `Σ_λ = (α+λ) (Quu + λ Σ_θ⁻¹)⁻¹`, and `μ_λ` minimises
    /// `½ (u − μ*)ᵀ Quu (u − μ*) + λ/2 (u − μ_θ)ᵀ Σ_θ⁻¹ (u − μ_θ)` over the
    /// control box (plato-ilqg's box QP). One MPC solve per step; requires
    /// `α > 0` (falls back to [`Mpc`](AdaptiveSolve::Mpc) otherwise).
    FirstKnot,
}

/// The MPC teachers: receding-horizon max-entropy iLQG (plato-ilqg's [`Mpc`](plato_ilqg::Mpc)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeacherConfig {
    /// Control knots of the horizon, in `1..=500`. Default 20.
    pub horizon: usize,
    /// Receding-horizon settings of every MPC (`π*`, `π_λ`). Default
    /// [`MpcConfig::default`](plato_ilqg::MpcConfig). Its temperature `α`
    /// sets the controller covariance `(α + λ) Q̃uu⁻¹`: the executed samples
    /// of this Gaussian are the teacher's exploration, and `α` also sets the
    /// scale of the labels' precisions, hence of the learner's covariance
    /// and of the KL weight (`λ` acts relative to `α`).
    pub mpc: plato_ilqg::MpcConfig,
    /// If false (default), PLATO's label `π*` is the expert MPC with its
    /// own receding-horizon warm start, as in the paper ("a second MPC
    /// solve without the KL term labels the data"). If true, `π*` is a
    /// KL-free iLQG solve started from the adaptive teacher's plan of the
    /// same step with `label_iterations` iterations (one solve cheaper per
    /// step, but measured on tuning seeds such labels keep part of the
    /// teacher's pull toward the learner and the learner ends clearly worse:
    /// see docs/RESULTS.md). Only used by a method whose teacher is
    /// [`Teacher::FirstControlKl`](crate::Teacher) and whose teacher acts
    /// (PLATO), with `λ > 0`.
    pub label_from_teacher_plan: bool,
    /// Iterations of the label solve when `label_from_teacher_plan`, in
    /// `1..=1000`. Default 1.
    pub label_iterations: usize,
    /// How `π_λ` is computed. Default [`AdaptiveSolve::Mpc`].
    pub adaptive: AdaptiveSolve,
    /// Online adaptation of PLATO's `λ` from the teacher's task-cost rise
    /// (off by default; see [`LambdaAdaptation`]). Only with
    /// [`AdaptiveSolve::Mpc`].
    pub lambda_adaptation: LambdaAdaptation,
}

impl Default for TeacherConfig {
    fn default() -> Self {
        Self {
            horizon: 20,
            mpc: plato_ilqg::MpcConfig::default(),
            label_from_teacher_plan: false,
            label_iterations: 1,
            adaptive: AdaptiveSolve::Mpc,
            lambda_adaptation: LambdaAdaptation::default(),
        }
    }
}

impl TeacherConfig {
    /// Checks the fields (including the MPC's).
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("TeacherConfig::horizon", self.horizon, 1, 500)?;
        check_usize(
            "TeacherConfig::label_iterations",
            self.label_iterations,
            1,
            1000,
        )?;
        self.lambda_adaptation.validate()?;
        let a = &self.lambda_adaptation;
        if a.enabled() && a.signal == crate::RiseSignal::TrustRegion && self.label_from_teacher_plan
        {
            return Err(AlgoError::config(
                "TeacherConfig::label_from_teacher_plan",
                true,
                "false with the trust-region lambda (the label is solved before the teacher)",
            ));
        }
        self.mpc.validate().map_err(|e| {
            AlgoError::rejected("TeacherConfig::mpc", e, "a valid plato_ilqg::MpcConfig")
        })
    }
}
