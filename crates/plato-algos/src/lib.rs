//! # plato-algos
//!
//! PLATO (Policy Learning using Adaptive Trajectory Optimization, Kahn,
//! Zhang, Levine & Abbeel, ICRA 2017) and its baselines for any robot,
//! trained on one continuous, reset-free flight and evaluated by the mean
//! time to failure (MTTF) of the learned policy.
//!
//! Scope: the generic layer only —
//!
//! * a robot in its world: [`Task`] (six required functions), where its
//!   policies are evaluated: [`EvaluationFlights`] (one), and optionally
//!   [`EpisodicTask`] for MPC-GPS's fixed start conditions;
//! * a learned policy: [`Learner`] (implemented by plato-policy's
//!   `GaussianMlp`);
//! * a training method: [`TrainingMethod`], one impl per method; the
//!   paper's methods are the units [`Supervised`], [`Dagger`],
//!   [`Coaching`], [`Plato`], [`MpcGps`], [`PlatoEpisodic`], DART
//!   ([`Dart`], a baseline beyond the paper) and the serde enum [`Method`]
//!   over them;
//! * the training loop of Algorithm 1 and MPC-GPS's episodic loop for all
//!   of them ([`TaskTrainer`], [`LoopConfig`]), the MTTF evaluation
//!   ([`evaluate_flights`]), the records ([`IterationRecord`]), seeded
//!   streams ([`derive_seed`]) and statistics ([`mean_interval`]).
//!
//! Not in scope: the dynamics (`plato-dynamics`), the iLQG/MPC solver
//! (`plato-ilqg`), the network (`plato-policy`), the paper's quadrotor tasks
//! (`plato-quadrotor`), experiment files and plots (`plato-experiments`).
//! Nothing in this crate knows the quadrotor: its tasks are one user of it.
//!
//! ## Methods
//!
//! | method | executed at step t | label appended to D |
//! |---|---|---|
//! | [`Supervised`] | `u ~ π*` | `π*` |
//! | [`Dagger`] | `u ~ π*` with prob. `β_i`, else `u ~ π_θ` (per step) | `π*` |
//! | [`Coaching`] | `u ~ π*` with prob. `β_i`, else `u ~ π_θ` (per step) | `π_λ` |
//! | [`Plato`] | `u ~ π_λ` | `π*` |
//! | [`MpcGps`] | `u ~ π_λ^GPS` (episodes, deterministic resets) | `π_λ^GPS` |
//! | [`PlatoEpisodic`] | `u ~ π_λ` (MPC-GPS's episodes) | `π*` |
//! | [`Dart`] (not in the paper) | `u ~ N(μ*, Σ)`, `Σ` the learner's error covariance | `π*` |
//!
//! `π*` is max-entropy iLQG MPC on the task cost from the true state;
//! `π_λ` adds `λ KL(π ‖ π_θ(·|o_t))` on the first control (an
//! [`ActionPrior`](plato_ilqg::ActionPrior)); `π_θ` is the learner on the
//! noisy observation. `λ = 0` is supervised learning exactly (same records
//! bit for bit); `λ → ∞` approaches DAgger 1-0. `β_i` schedules are per
//! [`BetaSchedule`]. A method outside this table implements
//! [`TrainingMethod::choose`] (who acts, who labels, given the solved
//! controllers) and, if it needs them, [`TrainingMethod::after_fit`].
//!
//! ## Algorithm 1 (reset-free)
//!
//! ```text
//! D ← ∅, π_θ untrained
//! for i in 0..N:                                   iteration = flight_time_s of flight
//!     for each control step of the one continuous flight:
//!         o_t ← task.observe(x_t), with noise
//!         solve the controllers the method needs from x_t (π*, π_λ)
//!         the method chooses who acts and who labels
//!         execute a sample of the chosen controller + control noise (clamped)
//!         D ← D ∪ {(o_t, μ_label, Σ_label⁻¹)}
//!         on a failure: count it, continue from task.respawn
//!     refit π_θ on D (warm start); evaluate it → IterationRecord i
//! ```
//!
//! See [`TaskTrainer`] for the details (random streams, labels, MPC-GPS).
//!
//! ## Example: a robot of your own
//!
//! A point on a line that must hold still at the origin, observing its
//! noisy state. Its dynamics needs two functions (a vector space with
//! unbounded controls takes the defaults), its cost one, its task six and
//! its evaluation one:
//!
//! ```
//! use nalgebra::{SMatrix, SVector, Vector1, Vector2};
//! use plato_algos::{AlgoError, EvaluationFlights, Failure, LoopConfig, Plato, Task,
//!     TaskRng, TaskTrainer};
//! use plato_dynamics::Dynamics;
//! use plato_ilqg::{Cost, StageExpansion};
//! use plato_policy::{GaussianMlp, MlpConfig, TrainConfig};
//! use rand::Rng;
//!
//! /// x = [position m, velocity m/s], u = force N on 1 kg, dt = 0.1 s.
//! #[derive(Debug, Clone, Copy)]
//! struct Slider;
//! impl Dynamics<2, 2, 1> for Slider {
//!     fn dt(&self) -> f64 { 0.1 }
//!     fn step_with_jacobians(&self, x: &Vector2<f64>, u: &Vector1<f64>,
//!         fx: &mut SMatrix<f64, 2, 2>, fu: &mut SMatrix<f64, 2, 1>) -> Vector2<f64> {
//!         *fx = SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0);
//!         *fu = SMatrix::<f64, 2, 1>::new(0.01, 0.1);
//!         *fx * x + *fu * u
//!     }
//! }
//!
//! /// l = x² + 0.1 v² + 0.01 u².
//! struct Hold;
//! impl Cost<2, 2, 1> for Hold {
//!     fn stage_expansion(&self, _k: usize, x: &Vector2<f64>, u: &Vector1<f64>,
//!         e: &mut StageExpansion<2, 1>) -> f64 {
//!         let w = Vector2::new(1.0, 0.1);
//!         e.lx = 2.0 * w.component_mul(x);
//!         e.lxx = SMatrix::from_diagonal(&(2.0 * w));
//!         e.lu = Vector1::new(0.02 * u[0]);
//!         e.luu = SMatrix::identity() * 0.02;
//!         e.lux = SMatrix::zeros();
//!         w.dot(&x.component_mul(x)) + 0.01 * u[0] * u[0]
//!     }
//! }
//!
//! #[derive(Clone)]
//! struct HoldTask;
//! impl Task<2, 2, 1> for HoldTask {
//!     type Dynamics = Slider;
//!     type StepCost<'a> = Hold;
//!     fn dynamics(&self) -> &Slider { &Slider }
//!     fn observation_dim(&self) -> usize { 2 }
//!     fn start(&mut self, rng: &mut TaskRng) -> Result<Vector2<f64>, AlgoError> {
//!         Ok(Vector2::new(rng.random_range(-1.0..1.0), 0.0))
//!     }
//!     fn cost(&self, _x: &Vector2<f64>) -> Hold { Hold }
//!     fn observe(&self, x: &Vector2<f64>, rng: &mut TaskRng, out: &mut [f64])
//!         -> Result<(), AlgoError> {
//!         out[0] = x[0] + 0.01 * rng.random_range(-1.0..1.0);
//!         out[1] = x[1];
//!         Ok(())
//!     }
//!     fn failure(&self, x: &Vector2<f64>) -> Option<Failure> {
//!         (x[0].is_nan() || x[0].abs() >= 3.0).then_some(Failure::LeftEnvelope)
//!     }
//! }
//! impl EvaluationFlights<2, 2, 1> for HoldTask {
//!     fn evaluation_flight(&self, _i: usize, k: usize) -> Result<(Self, u64), AlgoError> {
//!         Ok((self.clone(), k as u64))
//!     }
//! }
//!
//! let mut config = LoopConfig::<TrainConfig>::default();
//! config.iterations = 2;
//! config.flight_time_s = 3.0;
//! config.control_noise = 0.1;
//! config.fit.epochs = 3;
//! config.evaluation.flights = 2;
//! config.evaluation.max_flight_time_s = 2.0;
//! config.teacher.mpc.solver.temperature = 0.1;
//! let learner = GaussianMlp::<1>::new(2, MlpConfig::default())?;
//! let mut trainer = TaskTrainer::new(HoldTask, learner, Plato { lambda: 1.0 }, config, 7)?;
//! let records = trainer.run(&mut ())?;
//! assert_eq!(records.len(), 2);
//! assert_eq!(records[1].training_steps, 30);
//! assert!(records[1].mttf_s > 0.0 && records[1].mttf_s <= 2.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod config;
mod dart;
mod diagnostics;
mod error;
mod evaluation;
mod lambda;
mod learner;
mod method;
mod methods;
mod observer;
mod protocol;
mod record;
mod schedule;
mod seeds;
mod stats;
mod task;
mod teacher;
mod trainer;
mod training_method;

pub use config::{AdaptiveSolve, LoopConfig, TeacherConfig};
pub use dart::Dart;
pub use diagnostics::{DiagnosticsConfig, DiagnosticsReport};
pub use error::{AlgoError, Message, SourceError, check_f64, check_usize};
pub use evaluation::{
    EvalReport, EvaluationFlights, FlightOutcome, PolicyStep, evaluate_flights,
    evaluate_flights_with, fly_policy,
};
pub use lambda::{LambdaAdaptation, RiseSignal};
pub use learner::Learner;
pub use method::{Method, MethodUnit};
pub use methods::{Coaching, Dagger, MpcGps, Plato, PlatoEpisodic, Supervised};
pub use observer::{StepInfo, StepObserver};
pub use protocol::EvalProtocol;
pub use record::IterationRecord;
pub use schedule::BetaSchedule;
pub use seeds::{Stream, TaskRng, derive_seed, standard_normal};
pub use stats::{Interval, mean_interval, mean_std, student_t_cdf, student_t_quantile};
pub use task::{EpisodicTask, Failure, Task};
pub use trainer::TaskTrainer;
pub use training_method::{
    ActionSource, Actor, Choice, Controller, Controllers, MAX_LAMBDA, StepContext, Teacher,
    TrainingMethod, paper_choice,
};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
