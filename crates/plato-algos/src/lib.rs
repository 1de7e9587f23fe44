//! # plato-algos
//!
//! PLATO (Kahn et al., ICRA 2017) and its baselines for the quadrotor
//! navigation tasks: the task cost, the teachers and supervisors, the
//! reset-free training loop and the MTTF evaluation. (Full documentation in
//! progress.)
#![warn(missing_docs)]

pub mod config;
pub mod cost;
pub mod error;
mod geometry;
pub mod method;
pub mod observation;
pub mod observer;
pub mod record;
pub mod schedule;
mod seeds;
pub mod trainer;

pub use config::{
    AdaptiveSolve, CommandConfig, EvalConfig, FlightEnvelope, LocalMapConfig, NoiseConfig,
    ObservationKind, ResetConfig, TeacherConfig, TrainerConfig,
};
pub use cost::{TaskCost, TaskCostConfig, VEHICLE_RADIUS};
pub use error::AlgoError;
pub use method::{ActionSource, Method};
pub use observation::Observer;
pub use observer::{StepInfo, StepObserver};
pub use record::{EvalReport, IterationRecord, mean_std};
pub use schedule::BetaSchedule;
pub use trainer::{Trainer, evaluate_policy, trace_evaluation_flight, train};
