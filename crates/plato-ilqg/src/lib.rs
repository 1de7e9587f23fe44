//! Max-entropy iLQG with a pluggable KL prior, box control limits and a
//! receding-horizon MPC, generic over any [`plato_dynamics::Dynamics`].
//!
//! # Scope
//!
//! This crate optimises finite-horizon trajectories of discrete-time systems
//! whose state may live on a manifold (tangent-space Jacobians,
//! `integrate`/`difference`), with controls in a box. It provides:
//!
//! * [`Cost`] (second-order tangent-space expansion, [`StageExpansion`],
//!   [`TerminalExpansion`]) and a generic [`QuadraticCost`];
//! * [`KlPrior`] with `()` (no prior), [`ActionPrior`] (a Gaussian on the
//!   first control: PLATO's learner) and [`LinearGaussianPrior`] (a
//!   linear-Gaussian policy at every knot: MPC-GPS), and [`gaussian_kl`];
//! * the solver [`Ilqg`] (iLQR with Gauss–Newton expansions,
//!   Levenberg–Marquardt regularisation, a projected-Newton box QP inside the
//!   backward pass, a backtracking Armijo line search) returning a
//!   [`Solution`] with its linear-Gaussian controller: in one call
//!   ([`Ilqg::solve`]) or step by step, a [`Problem`] (dynamics, cost, prior,
//!   `λ`) being handed to [`Ilqg::start`] and the returned [`Session`]
//!   iterated and finished;
//! * the receding-horizon [`Mpc`] (shift warm start, iteration budget,
//!   numerical-failure recovery that never yields NaN);
//! * [`LinearGaussianController`] and the public [`box_qp`].
//!
//! Task costs (the PLATO quadrotor cost, obstacle terms) live in
//! `plato-algos`; models in `plato-dynamics`.
//!
//! # Objective
//!
//! Over Gaussian policies `π_t(u | x) = N(ū_t + K_t (x ⊖ x̄_t), Σ_t)` the
//! solver minimises
//!
//! ```text
//! J(π) = E[ Σ_{t<T} l_t(x_t, u_t) + l_f(x_T) ] − α Σ_t H(π_t) + λ Σ_t KL(π_t ‖ p_t)
//! ```
//!
//! with temperature `α` ([`IlqgConfig::temperature`], default 1), KL weight
//! `λ >= 0` (part of the [`Problem`], an argument of every solve) and prior `p_t(u | x) = N(μ_p(x),
//! Σ_p)` on the knots where [`KlPrior::term`] returns one (`λ_t = λ` there, 0
//! elsewhere). Around a nominal plan let the local Q-function be
//! `Q(δx, δu) = ½ δuᵀ Quu δu + δuᵀ (Qu + Qux δx) + …`. For a Gaussian with
//! mean `μ` and covariance `Σ`,
//!
//! ```text
//! E[Q] = Q(μ) + ½ tr(Quu Σ),     H = ½ ln det(2πe Σ),
//! KL(π ‖ p) = ½ [tr(P Σ) + (μ − μ_p)ᵀ P (μ − μ_p) − m + ln det Σ_p − ln det Σ],  P = Σ_p⁻¹.
//! ```
//!
//! The mean and the covariance separate:
//!
//! * **Mean.** It minimises `Q(μ) + λ/2 (μ − μ_p(x))ᵀ P (μ − μ_p(x))`, so the
//!   prior enters the deterministic problem as the extra stage cost
//!   [`prior_penalty`], quadratic in `u` and, through the prior gain
//!   `μ_p(x) = k_p + K_p (x ⊖ x_ref)`, in `x`. It adds `λ P` to `Quu`,
//!   `λ P (u − μ_p)` to `Qu`, `−λ P K_p` to `Qux` and `λ K_pᵀ P K_p` to `Qxx`
//!   ([`prior_penalty_expansion`]). The feedback gains and feed-forward
//!   terms are those of iLQR on this augmented cost. Hence `λ = 0` changes
//!   nothing, and as `λ → ∞` the mean tends to `μ_p`.
//! * **Covariance.** Stationarity of `½ tr((Quu + λ_t P) Σ) − (α + λ_t)/2
//!   ln det Σ` gives `Σ_t = (α + λ_t) Q̃uu⁻¹` with `Q̃uu = Quu + λ_t P` the full
//!   control Hessian of the augmented problem. It is the **unregularised**
//!   Hessian of the last backward pass (the Levenberg–Marquardt term is a
//!   numerical device, not part of the objective); only if that one is not
//!   positive definite (non-convex costs) is the regularised one used. As
//!   `λ → ∞`, `Σ_t → Σ_p`.
//!
//! As in iLQG for Gaussian policies under linearised dynamics, the expected
//! cost of the mean trajectory is used (certainty equivalence): the
//! covariances do not change the mean, only constants of `J`. The reported
//! [`SolveStats::cost`] is the deterministic augmented objective of the mean
//! plan (task cost plus prior penalties); [`SolveStats::task_cost`] omits the
//! penalties and [`SolveStats::kl`] is `Σ_t KL(π_t ‖ p_t)` of the final
//! controller. A box-clamped control keeps the same covariance formula.
//!
//! # Algorithm and conventions
//!
//! * Knots `t = 0 .. T−1` carry controls, states run `x_0 .. x_T`.
//!   Derivatives are taken in the tangent space: `fx = ∂(f(x ⊕ dx, u) ⊖
//!   f(x, u))/∂dx`, and the feedback acts on `x ⊖ x̄_t =
//!   dynamics.difference(x̄_t, x)`.
//! * Backward pass: `Qx = lx + fxᵀ V'x`, `Qu = lu + fuᵀ V'x`, `Qxx = lxx +
//!   fxᵀ V'xx fx`, `Quu = luu + fuᵀ V'xx fu`, `Qux = lux + fuᵀ V'xx fx`
//!   (Gauss–Newton: no second derivatives of the dynamics). The step `k_t`
//!   solves the box QP `min ½ δuᵀ Q̂uu δu + Quᵀ δu` s.t. `ū_t + δu` in the
//!   control box by projected Newton ([`box_qp`]; Tassa, Mansard & Todorov
//!   2014); the gain is `K_t = −Q̂uu,ff⁻¹ Q̂ux,f` on the free dimensions and
//!   zero on the clamped ones. A free control that sits exactly on its bound
//!   also gets no feedback (it keeps its step `k`): a feedback on it would be
//!   clamped in the forward pass, and the model would credit corrections that
//!   cannot happen (a first-order ascent that otherwise stalls the line
//!   search). If the smallest trial of a failed line search still clamps
//!   the feedback of a control (one just inside its bound, on a system
//!   that amplifies the deviations the feedback corrects), that control is
//!   pinned at the bound it hit: later backward passes hold it there
//!   without feedback until a step brings it onto the bound, and the
//!   regularisation is not raised for that failure (it would not help).
//!   [`Solution::clamped`] lists the dimensions without feedback.
//!   `V` is updated with the unregularised Q terms,
//!   `Vx = Qx + Kᵀ Quu k + Kᵀ Qu + Quxᵀ k`, `Vxx = Qxx + Kᵀ Quu K + Kᵀ Qux +
//!   Quxᵀ K`.
//! * Regularisation ([`RegularisationKind`]): `Q̂uu = Quu + μ I` (control,
//!   default) or `Q̂uu = Quu + μ fuᵀ fu`, `Q̂ux = Qux + μ fuᵀ fx` (state,
//!   i.e. `V'xx + μ I`). A failed factorisation raises `μ` and retries.
//! * Forward pass: `u_t = clamp(ū_t + a k_t + K_t (x_t ⊖ x̄_t))` for
//!   `a = 1, ½, …` with the Armijo test `ΔJ >= c₁ (−a ΔV₁ − a²/2 ΔV₂)`,
//!   `ΔV₁ = Σ kᵀ Qu`, `ΔV₂ = Σ kᵀ Quu k` (`Quu` unregularised). The first
//!   trial of an iteration calls
//!   [`Dynamics::step_with_jacobians`](plato_dynamics::Dynamics::step_with_jacobians)
//!   and [`Cost::stage_expansion`] once per knot, so an accepted full step
//!   already holds the derivatives of the next backward pass; later
//!   (backtracked) trials and every trial of the last budgeted iteration only
//!   simulate (`step`, `stage_cost`), and an accepted one is differentiated
//!   afterwards if needed. Non-finite trials are rejected. A warm start from
//!   exactly the predicted state re-uses the shifted plan's Jacobians (the
//!   dynamics are deterministic, so this is exact). [`SolveStats::rollouts`]
//!   and [`SolveStats::jacobian_evaluations`] count the work.
//! * Convergence: accepted improvement below `cost_tolerance_absolute +
//!   cost_tolerance_relative · |J|`, predicted improvement below it, or the
//!   normalised feed-forward below `gradient_tolerance`.
//! * Failures: a non-finite initial rollout, non-finite derivatives, or a
//!   backward pass that cannot be factored in the first iteration at the
//!   largest regularisation are errors ([`IlqgError`]); later, the best plan
//!   found is kept ([`Termination::RegularisationLimit`]). [`Mpc::step`]
//!   never fails: it recovers (see [`Recovery`]).
//! * Units are those of the dynamics (the quadrotor: metres, seconds, rad/s
//!   for the motor speeds); costs are dimensionless.
//!
//! # Example
//!
//! A double integrator (position, velocity; force control in `[-1, 1]`)
//! driven to rest at position 1:
//!
//! ```
//! use nalgebra::{SMatrix, SVector, Vector1, Vector2};
//! use plato_dynamics::Dynamics;
//! use plato_ilqg::{ActionPrior, Ilqg, IlqgConfig, Problem, QuadraticCost};
//!
//! #[derive(Clone)]
//! struct DoubleIntegrator;
//!
//! impl Dynamics<2, 2, 1> for DoubleIntegrator {
//!     fn dt(&self) -> f64 { 0.1 }
//!     fn step(&self, x: &Vector2<f64>, u: &Vector1<f64>) -> Vector2<f64> {
//!         let u = self.clamp_control(u)[0];
//!         Vector2::new(x[0] + 0.1 * x[1] + 0.005 * u, x[1] + 0.1 * u)
//!     }
//!     fn step_with_jacobians(
//!         &self, x: &Vector2<f64>, u: &Vector1<f64>,
//!         fx: &mut SMatrix<f64, 2, 2>, fu: &mut SMatrix<f64, 2, 1>,
//!     ) -> Vector2<f64> {
//!         *fx = SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0);
//!         *fu = SMatrix::<f64, 2, 1>::new(0.005, 0.1);
//!         self.step(x, u)
//!     }
//!     fn integrate(&self, x: &Vector2<f64>, dx: &Vector2<f64>) -> Vector2<f64> { x + dx }
//!     fn difference(&self, x0: &Vector2<f64>, x1: &Vector2<f64>) -> Vector2<f64> { x1 - x0 }
//!     fn control_lower(&self) -> Vector1<f64> { Vector1::new(-1.0) }
//!     fn control_upper(&self) -> Vector1<f64> { Vector1::new(1.0) }
//!     fn nominal_control(&self) -> Vector1<f64> { Vector1::zeros() }
//! }
//!
//! let cost = QuadraticCost::diagonal(
//!     DoubleIntegrator,
//!     Vector2::new(1.0, 0.0),          // reference state
//!     Vector1::zeros(),                // reference control
//!     Vector2::new(1.0, 0.1),          // Q
//!     Vector1::new(0.01),              // R
//!     Vector2::new(100.0, 10.0),       // Q_f
//! )?;
//! let mut solver = Ilqg::<2, 2, 1>::new(40, IlqgConfig::default())?;
//! let solution = solver.solve(Problem::without_prior(&DoubleIntegrator, &cost), &Vector2::zeros(), None)?;
//! let end = solution.states.last().unwrap();
//! assert!((end[0] - 1.0).abs() < 0.05);
//! assert!(solution.controls.iter().all(|u| u[0].abs() <= 1.0));
//! assert!(solution.stats.converged);
//! let converged_cost = solution.stats.cost;
//!
//! // The same solve step by step, pulled towards a prior on the first
//! // control, N(0.5, 0.1), with weight λ = 1: the session holds the problem,
//! // so every iteration and the final `finish` see the same one.
//! let prior = ActionPrior::new(Vector1::new(0.5), SMatrix::<f64, 1, 1>::new(0.1))?;
//! let problem = Problem::new(&DoubleIntegrator, &cost, &prior, 1.0)?;
//! let mut session = solver.start(problem, &Vector2::zeros(), None)?;
//! while session.iterate()?.termination.is_none() {}
//! let solution = session.finish(); // covariances and the KL statistic
//! assert!(solution.stats.task_cost >= converged_cost - 1e-9);
//! assert!(solution.stats.kl.is_finite());
//! # Ok::<(), plato_ilqg::IlqgError>(())
//! ```
#![warn(missing_docs)]

mod boxqp;
mod config;
mod controller;
mod cost;
mod error;
mod mpc;
mod prior;
mod problem;
mod products;
mod solution;
mod solver;
mod stats;

pub use boxqp::{BoxQpSolution, box_qp};
pub use config::{
    BoxQpConfig, IlqgConfig, LineSearchConfig, RegularisationConfig, RegularisationKind,
};
pub use controller::LinearGaussianController;
pub use cost::{Cost, QuadraticCost, StageExpansion, TangentJacobian, TerminalExpansion};
pub use error::IlqgError;
pub use mpc::{Mpc, MpcConfig, MpcStep, Recovery, ShiftFill};
pub use prior::{
    ActionPrior, KlPrior, LinearGaussianPrior, PriorFeedback, PriorTerm, gaussian_kl,
    prior_penalty, prior_penalty_expansion,
};
pub use problem::Problem;
pub use solution::Solution;
pub use solver::Ilqg;
pub use solver::session::Session;
pub use stats::{IterationReport, SolveStats, Termination};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
