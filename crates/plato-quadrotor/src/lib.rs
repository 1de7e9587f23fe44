//! # plato-quadrotor
//!
//! The quadrotor navigation tasks of the PLATO paper (Kahn, Zhang, Levine &
//! Abbeel, ICRA 2017) as one implementation of plato-algos' generic
//! [`Task`](plato_algos::Task): the 13-state rotor-drag quadrotor of
//! plato-dynamics flying at a target speed through plato-world's endless
//! forests, winding canyons and canyon-to-forest switching tracks, seen
//! through a 30-beam laser, a 5 × 20 camera or the full state with an
//! oracle distance map, optionally following user velocity commands.
//!
//! Scope: the task ([`QuadrotorTask`]), its cost with a second-order
//! expansion ([`TaskCost`]), observations ([`QuadrotorObservation`]), one
//! serde configuration of a run ([`TrainerConfig`], validated), the trainer
//! ([`Trainer`]: plato-algos' `TaskTrainer` on this task with the Gaussian
//! MLP learner), and evaluation from a configuration ([`evaluate_policy`],
//! [`trace_evaluation_flight`]). The methods, the training loop and the
//! records are plato-algos'; experiment files and plots plato-experiments'.
//!
//! Optional feature `replay`: the module `replay` records an evaluation
//! flight (pose, obstacles, laser or camera, the learner's and the MPC
//! expert's rotor speeds) as an MCAP file for Foxglove.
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
//! * **Teacher** ([`quadrotor_teacher`]): 12 knots (0.36 s), one
//!   warm-started iLQG iteration per step, temperature `α = 5`. Executed
//!   actions are samples of the controller (Algorithm 1); `λ` acts relative
//!   to `α` (λ = 10 is a good value in the forest).
//! * **Noise** ([`NoiseConfig`]): 5 rad/s on each motor; 0.01 on the
//!   quaternion, 0.05 m/s, 0.05 rad/s on the velocities; 0.05 m on the laser
//!   ranges (0.01 on camera intensities).
//! * **Iterations**: record `i` evaluates the policy trained on the data of
//!   iterations `0..=i` (so record 0 is the policy after one round of
//!   supervised data). Before its first fit the learner is treated as
//!   uninformative, so every method's iteration 0 is supervised.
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
//! use plato_algos::Method;
//! use plato_quadrotor::{EvalConfig, Trainer, TrainerConfig};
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
//! let failed = trainer.step(&mut ())?;
//! assert!(!failed || trainer.state().is_some());
//! # Ok::<(), plato_algos::AlgoError>(())
//! ```
#![warn(missing_docs)]

mod config;
mod cost;
mod evaluation;
mod flight;
mod geometry;
mod observation;
mod quadrotor_task;
#[cfg(feature = "replay")]
pub mod replay;
mod trainer;

pub use config::{
    CommandConfig, DEFAULT_FIT_STEP_BUDGET, EvalConfig, FlightEnvelope, FullStateLayout,
    LocalMapConfig, MapFrame, NoiseConfig, ObservationKind, ResetConfig, TrainerConfig,
    WorldSwitch, quadrotor_teacher,
};
pub use cost::{CeilingConfig, TaskCost, TaskCostConfig, VEHICLE_RADIUS};
pub use evaluation::{evaluate_policy, evaluation_world, trace_evaluation_flight};
pub use flight::NoFreePosition;
pub use observation::{FULL_STATE_DIM, QuadrotorObservation};
pub use quadrotor_task::QuadrotorTask;
pub use trainer::{QuadrotorTaskTrainer, Trainer, train};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
