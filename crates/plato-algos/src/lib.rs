//! # plato-algos
//!
//! PLATO (Policy Learning using Adaptive Trajectory Optimization, Kahn,
//! Zhang, Levine & Abbeel, ICRA 2017) and its baselines for any robot,
//! trained on one continuous, reset-free flight and evaluated by the mean
//! time to failure (MTTF) of the learned policy; the paper's quadrotor
//! navigation tasks are one user of it.
//!
//! Scope: the generic layer — a robot in its world ([`Task`]), a learned
//! policy ([`Learner`], implemented by plato-policy's `GaussianMlp`), the
//! methods as units of the paper's Table I ([`TrainingMethod`],
//! [`methods`]), and the training loop of Algorithm 1 and MPC-GPS's episodic
//! loop for all of them ([`TaskTrainer`], [`LoopConfig`]) with the MTTF
//! evaluation ([`evaluate_flights`]); and the quadrotor — its task
//! ([`QuadrotorTask`]), task cost with its second-order expansion
//! ([`TaskCost`]), the [`Trainer`] built from one [`TrainerConfig`] (serde,
//! validated), [`Method`] and [`BetaSchedule`], [`evaluate_policy`], and the
//! results ([`IterationRecord`]). Not in scope: the dynamics
//! (`plato-dynamics`), the iLQG/MPC solver (`plato-ilqg`), the worlds and
//! sensors (`plato-world`), the network (`plato-policy`), experiment files,
//! plots and command-line tools (`plato-experiments`).
//!
//! ## Methods
//!
//! | method | executed at step t | label appended to D |
//! |---|---|---|
//! | [`Method::Supervised`] | `u ~ π*` | `π*` |
//! | [`Method::Dagger`] | `u ~ π*` with prob. `β_i`, else `u ~ π_θ` (per step) | `π*` |
//! | [`Method::DaggerCoaching`] | `u ~ π*` with prob. `β_i`, else `u ~ π_θ` (per step) | `π_λ` |
//! | [`Method::Plato`] | `u ~ π_λ` | `π*` |
//! | [`Method::MpcGps`] | `u ~ π_λ^GPS` (episodes, deterministic resets) | `π_λ^GPS` |
//!
//! `π*` is max-entropy iLQG MPC on the task cost from the true state;
//! `π_λ` adds `λ KL(π ‖ π_θ(·|o_t))` on the first control (an
//! [`ActionPrior`](plato_ilqg::ActionPrior)); `π_θ` is the Gaussian MLP on
//! the noisy observation. `λ = 0` is supervised learning exactly (same
//! records bit for bit); `λ → ∞` approaches DAgger 1-0. `β_i` schedules are
//! per [`BetaSchedule`].
//!
//! ## Algorithm 1 (reset-free)
//!
//! ```text
//! D ← ∅, π_θ untrained
//! for i in 0..N:                                   iteration = flight_time_s of flight
//!     for each control step (dt = 0.03 s) of the one continuous flight:
//!         o_t ← sensor + proprioception of x_t, with noise
//!         solve the controllers the method needs from x_t (π*, π_λ)
//!         execute a sample of the method's controller + motor noise (clamped)
//!         D ← D ∪ {(o_t, μ_label, Σ_label⁻¹)}
//!         on a crash: count it, restart 5 m further on, level, at cruise speed
//!     refit π_θ on D (warm start); evaluate it → IterationRecord i
//! ```
//!
//! See [`Trainer`] for the details (random streams, reset rule, MPC-GPS).
//!
//! ## Choices the paper leaves open (defaults)
//!
//! * **Cost** ([`TaskCostConfig`]): the paper's weights, orientation as
//!   the rotation-vector error `|Log(q*⁻¹ q)|²`, a smoothed hinge of width
//!   0.1 m with a Gauss–Newton curvature, `d_safe` = 0.5 m of clearance
//!   around the 0.23 m collision sphere, target height 1.2 m, 2 m/s along +x
//!   in the forest (6 m/s along the track in the canyon) — and an obstacle
//!   weight of 5e4 instead of the paper's 1e3 (with 1e3 the MPC ploughs
//!   through trunks; see [`TaskCostConfig::obstacle_weight`]).
//! * **Teacher** ([`TeacherConfig`]): 12 knots (0.36 s), one warm-started
//!   iLQG iteration per step, temperature `α = 5`. Executed actions are
//!   samples of the controller (Algorithm 1); `λ` acts relative to `α`
//!   (λ = 10 is a good value in the forest).
//! * **Noise** ([`NoiseConfig`]): 5 rad/s on each motor; 0.01 on the
//!   quaternion, 0.05 m/s, 0.05 rad/s on the velocities; 0.05 m on the laser
//!   ranges (0.01 on camera intensities).
//! * **Iterations**: record `i` evaluates the policy trained on the data of
//!   iterations `0..=i` (so record 0 is the policy after one round of
//!   supervised data); evaluate the untrained net with [`evaluate_policy`]
//!   before training if wanted. Before its first fit the learner is treated
//!   as uninformative, so every method's iteration 0 is supervised.
//! * **Failures**: collision of the sphere with a trunk, wall or the ground,
//!   leaving the flight envelope (above 4 m, more than 12 m off the track),
//!   or a non-finite state. In training a failure is counted and the vehicle
//!   restarts at a free point 5 m further along the track, level, at the
//!   target velocity; the MPC warm starts are dropped.
//! * **Evaluation** ([`EvalConfig`]): 20 flights of the policy alone from
//!   fresh starts in fresh world sections, executing its **mean** action
//!   (plus motor noise), capped at 60 s; the same flights at every
//!   iteration (common random numbers).
//!
//! ## Example
//!
//! A (very) short PLATO run: one iteration of 1 s of flight, one 1 s
//! evaluation flight.
//!
//! ```
//! use plato_algos::{EvalConfig, Method, Trainer, TrainerConfig};
//!
//! let mut config = TrainerConfig {
//!     iterations: 2,
//!     flight_time_s: 1.0,
//!     evaluation: EvalConfig { flights: 1, max_flight_time_s: 1.0, ..EvalConfig::default() },
//!     ..TrainerConfig::forest_laser()
//! };
//! config.training.epochs = 2;
//! let mut trainer = Trainer::new(config, Method::Plato { lambda: 10.0 }, 42)?;
//! let record = trainer.run_iteration(&mut ())?;
//! assert_eq!(record.iteration, 0);
//! assert_eq!(record.training_steps, 33); // 1 s at dt = 0.03 s
//! assert_eq!(record.dataset_size, 33);
//! assert!(record.mttf_s > 0.0 && record.mttf_s <= 1.0);
//! // Stepwise use: one more control step of the continuous flight.
//! let crashed = trainer.step(&mut ())?;
//! assert!(!crashed || trainer.state().is_some());
//! # Ok::<(), plato_algos::AlgoError>(())
//! ```
//!
//! ## Another robot
//!
//! Implement [`Task`] for it (dynamics, cost, observation, failure,
//! respawn, evaluation flights) and every method trains it. A point on a
//! line that must hold still at the origin, observing its noisy state:
//!
//! ```
//! use nalgebra::{SMatrix, SVector, Vector1, Vector2};
//! use plato_algos::{methods::Plato, AlgoError, EvalProtocol, Failure, LoopConfig, Task,
//!     TaskRng, TaskTrainer};
//! use plato_dynamics::Dynamics;
//! use plato_ilqg::QuadraticCost;
//! use plato_policy::{GaussianMlp, MlpConfig, TrainConfig};
//! use rand::Rng;
//!
//! /// x = [position m, velocity m/s], u = force N on 1 kg, dt = 0.1 s.
//! #[derive(Debug, Clone, Copy)]
//! struct Slider;
//! impl Dynamics<2, 2, 1> for Slider {
//!     fn dt(&self) -> f64 { 0.1 }
//!     fn step(&self, x: &Vector2<f64>, u: &Vector1<f64>) -> Vector2<f64> {
//!         let v = x[1] + 0.1 * self.clamp_control(u)[0];
//!         Vector2::new(x[0] + 0.1 * v, v)
//!     }
//!     fn step_with_jacobians(&self, x: &Vector2<f64>, u: &Vector1<f64>,
//!         fx: &mut SMatrix<f64, 2, 2>, fu: &mut SMatrix<f64, 2, 1>) -> Vector2<f64> {
//!         *fx = SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0);
//!         *fu = SMatrix::<f64, 2, 1>::new(0.01, 0.1);
//!         self.step(x, u)
//!     }
//!     fn integrate(&self, x: &Vector2<f64>, dx: &Vector2<f64>) -> Vector2<f64> { x + dx }
//!     fn difference(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> Vector2<f64> { b - a }
//!     fn control_lower(&self) -> Vector1<f64> { Vector1::new(-5.0) }
//!     fn control_upper(&self) -> Vector1<f64> { Vector1::new(5.0) }
//!     fn nominal_control(&self) -> Vector1<f64> { Vector1::zeros() }
//! }
//!
//! struct Hold { cost: QuadraticCost<Slider, 2, 2, 1> }
//! impl Task<2, 2, 1> for Hold {
//!     type Dynamics = Slider;
//!     type StepCost<'a> = &'a QuadraticCost<Slider, 2, 2, 1>;
//!     fn dynamics(&self) -> &Slider { &Slider }
//!     fn observation_dim(&self) -> usize { 2 }
//!     fn start(&mut self, rng: &mut TaskRng) -> Result<Vector2<f64>, AlgoError> {
//!         Ok(Vector2::new(rng.random_range(-1.0..1.0), 0.0))
//!     }
//!     fn cost(&self, _x: &Vector2<f64>) -> &QuadraticCost<Slider, 2, 2, 1> { &self.cost }
//!     fn observe(&self, x: &Vector2<f64>, rng: &mut TaskRng, out: &mut [f64])
//!         -> Result<(), AlgoError> {
//!         out[0] = x[0] + 0.01 * rng.random_range(-1.0..1.0);
//!         out[1] = x[1];
//!         Ok(())
//!     }
//!     fn failure(&self, x: &Vector2<f64>) -> Option<Failure> {
//!         (!(x[0].abs() < 3.0)).then_some(Failure::LeftEnvelope)
//!     }
//!     fn respawn(&mut self, _last: &Vector2<f64>, rng: &mut TaskRng)
//!         -> Result<Vector2<f64>, AlgoError> { self.start(rng) }
//!     fn evaluation_flight(&self, _i: usize, k: usize) -> Result<(Self, u64), AlgoError> {
//!         Ok((Hold { cost: self.cost.clone() }, k as u64))
//!     }
//!     fn evaluation_protocol(&self) -> EvalProtocol {
//!         EvalProtocol { flights: 2, max_flight_time_s: 2.0, control_noise: 0.0 }
//!     }
//! }
//!
//! let cost = QuadraticCost::new(Slider, Vector2::zeros(), Vector1::zeros(),
//!     SMatrix::identity(), SMatrix::identity() * 0.01, SMatrix::identity())?;
//! let mut config = LoopConfig {
//!     iterations: 2, flight_time_s: 3.0, teacher: Default::default(), sample_actions: true,
//!     control_noise: 0.1, fit: TrainConfig { epochs: 3, ..TrainConfig::default() },
//!     diagnostics: Default::default(),
//! };
//! config.teacher.mpc.solver.temperature = 0.1;
//! let learner = GaussianMlp::<1>::new(2, MlpConfig::default())?;
//! let task = Hold { cost };
//! let mut trainer = TaskTrainer::with_task(task, learner, Plato { lambda: 1.0 }, config, 7)?;
//! let records = trainer.run(&mut ())?;
//! assert_eq!(records.len(), 2);
//! assert_eq!(records[1].training_steps, 30);
//! assert!(records[1].mttf_s > 0.0 && records[1].mttf_s <= 2.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod config;
pub mod cost;
pub mod diagnostics;
pub mod error;
pub mod evaluation;
mod flight;
mod geometry;
pub mod lambda;
pub mod learner;
pub mod method;
pub mod methods;
pub mod observation;
pub mod observer;
pub mod policy_flight;
pub mod quadrotor_task;
pub mod record;
pub mod schedule;
mod seeds;
pub mod task;
pub mod task_trainer;
mod teacher;
pub mod trainer;

pub use config::{
    AdaptiveSolve, CommandConfig, DEFAULT_FIT_STEP_BUDGET, EvalConfig, FlightEnvelope,
    LocalMapConfig, NoiseConfig, ObservationKind, ResetConfig, TeacherConfig, TrainerConfig,
    WorldSwitch,
};
pub use cost::{TaskCost, TaskCostConfig, VEHICLE_RADIUS};
pub use diagnostics::{DiagnosticsConfig, DiagnosticsReport};
pub use error::AlgoError;
pub use evaluation::{evaluate_policy, evaluation_world, trace_evaluation_flight};
pub use lambda::{LambdaAdaptation, RiseSignal};
pub use learner::Learner;
pub use method::{ActionSource, Method};
pub use methods::{Actor, Teacher, TrainingMethod};
pub use observation::QuadrotorObservation;
pub use observer::{StepInfo, StepObserver};
pub use policy_flight::{FlightOutcome, PolicyStep, evaluate_flights, fly_policy};
pub use quadrotor_task::QuadrotorTask;
pub use record::{EvalReport, IterationRecord, mean_std};
pub use schedule::BetaSchedule;
pub use task::{EvalProtocol, Failure, Task, TaskRng};
pub use task_trainer::{LoopConfig, TaskTrainer};
pub use trainer::{Trainer, train};
