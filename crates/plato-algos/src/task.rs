//! The robot and its world, as the training methods see them: the
//! [`Task`] trait.
//!
//! A task bundles what PLATO and its baselines need from a robot: its
//! [`Dynamics`], the task cost at the current state (an iLQG [`Cost`]), the
//! learner's observation, the failure test and the respawn after a failure.
//! The quadrotor tasks of the paper are one implementation
//! ([`QuadrotorTask`](crate::QuadrotorTask)); `examples/custom_robot.rs`
//! is another, written as an outside project would.

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_ilqg::Cost;
use rand_chacha::ChaCha8Rng;

use crate::error::AlgoError;

/// The random stream a task draws from (ChaCha8, so runs reproduce from a
/// seed on every platform). The trainer passes the observation-noise
/// stream to [`Task::observe`] and the task's own stream to
/// [`Task::start`], [`Task::respawn`] and [`Task::after_step`].
pub type TaskRng = ChaCha8Rng;

/// How a flight (or any robot's run) failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// A crash: a collision, or a state that is no longer finite. Counted in
    /// [`IterationRecord::training_crashes`](crate::IterationRecord::training_crashes).
    Crash,
    /// The robot left its allowed region without hitting anything. Counted
    /// in [`IterationRecord::training_envelope_exits`](crate::IterationRecord::training_envelope_exits).
    LeftEnvelope,
}

/// How learned policies are evaluated: `flights` flights of the policy
/// alone (mean action plus `control_noise`), each capped at
/// `max_flight_time_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalProtocol {
    /// Flights per evaluation, `≥ 1`.
    pub flights: usize,
    /// Cap of each flight (s), `> 0`.
    pub max_flight_time_s: f64,
    /// Standard deviation of the noise added to each executed control entry
    /// (control units, e.g. rad/s), `≥ 0`.
    pub control_noise: f64,
}

/// A robot in its world, for training and evaluating learned policies.
///
/// `NX` is the state size, `NDX` its tangent size (state differences, e.g.
/// 12 for the quadrotor's 13-entry state with a quaternion) and `NU` the
/// control size, as in [`Dynamics`].
///
/// # The training flight
///
/// The trainer calls, at every control step from the state `x`:
///
/// 1. [`prepare`](Task::prepare)`(x)` (e.g. stream the world around `x`),
/// 2. [`cost`](Task::cost)`(x)` (the task cost the MPC teachers minimise),
///    [`observe`](Task::observe)`(x)` (the learner's input),
/// 3. steps [`dynamics`](Task::dynamics) with the executed control and
///    tests the new state with [`failure`](Task::failure); after a failure
///    it continues from [`respawn`](Task::respawn) (reset-free training),
/// 4. [`after_step`](Task::after_step) with the new state.
///
/// After each iteration the trainer measures the learner's mean time to
/// failure: [`evaluate_flights`](crate::evaluate_flights) flies it alone in
/// the tasks of [`evaluation_flight`](Task::evaluation_flight) as
/// [`evaluation_protocol`](Task::evaluation_protocol) says.
pub trait Task<const NX: usize, const NDX: usize, const NU: usize> {
    /// The robot's dynamics.
    type Dynamics: Dynamics<NX, NDX, NU>;
    /// The task cost at one step (it may borrow the task, e.g. its world).
    type StepCost<'a>: Cost<NX, NDX, NU>
    where
        Self: 'a;

    /// The dynamics (its `dt`, in s, is the control period).
    fn dynamics(&self) -> &Self::Dynamics;

    /// Length of the observation vector [`observe`](Task::observe) writes.
    fn observation_dim(&self) -> usize;

    /// Starts a new run (the reset-free flight, an episode, an evaluation
    /// flight) and returns its first state.
    ///
    /// # Errors
    /// If the task cannot place the robot (e.g. [`AlgoError::NoFreePosition`]).
    fn start(&mut self, rng: &mut TaskRng) -> Result<SVector<f64, NX>, AlgoError>;

    /// Called before every step from `x` (e.g. to stream an endless world
    /// around the robot). Default: nothing.
    fn prepare(&mut self, x: &SVector<f64, NX>) {
        let _ = x;
    }

    /// The task cost of the MPC teachers for the step from `x`.
    fn cost(&self, x: &SVector<f64, NX>) -> Self::StepCost<'_>;

    /// Writes the learner's observation of `x` (with its noise, drawn from
    /// `rng`) into `out` (length [`observation_dim`](Task::observation_dim)).
    ///
    /// # Errors
    /// If the observation cannot be built (e.g. a sensor error).
    fn observe(
        &self,
        x: &SVector<f64, NX>,
        rng: &mut TaskRng,
        out: &mut [f64],
    ) -> Result<(), AlgoError>;

    /// How the state `x` has failed, if it has.
    fn failure(&self, x: &SVector<f64, NX>) -> Option<Failure>;

    /// The state to continue from after the failed state `failed`
    /// (reset-free training goes on from there; the teachers' warm starts
    /// are dropped).
    ///
    /// # Errors
    /// If no safe state exists.
    fn respawn(
        &mut self,
        failed: &SVector<f64, NX>,
        rng: &mut TaskRng,
    ) -> Result<SVector<f64, NX>, AlgoError>;

    /// Called after every step with the state the flight continues from
    /// (e.g. to update a user command). Default: nothing.
    fn after_step(&mut self, x: &SVector<f64, NX>, rng: &mut TaskRng) {
        let _ = (x, rng);
    }

    /// Called before training iteration `iteration`; returns whether the
    /// task changed (e.g. a new world), in which case the trainer starts a
    /// new flight with [`start`](Task::start). Default: never.
    ///
    /// # Errors
    /// If the new task cannot be built.
    fn enter_iteration(&mut self, iteration: usize) -> Result<bool, AlgoError> {
        let _ = iteration;
        Ok(false)
    }

    /// Sets up the fixed start condition `condition` of episodic training
    /// (MPC-GPS): the next [`start`](Task::start) must begin the same
    /// episode every time. Default: an error (the task has no conditions).
    ///
    /// # Errors
    /// If the task does not support episodic training.
    fn enter_condition(&mut self, condition: usize) -> Result<(), AlgoError> {
        Err(AlgoError::config(
            "Task::enter_condition",
            condition,
            "a task with fixed start conditions (this task has none)",
        ))
    }

    /// Progress of the state `x` along the task (m, e.g. the distance along
    /// a track), for the evaluation's distances. Default 0.
    fn progress_m(&self, x: &SVector<f64, NX>) -> f64 {
        let _ = x;
        0.0
    }

    /// Number of leading observation entries that are functions of the
    /// state alone (proprioception), for MPC-GPS's linearised learner.
    /// Default 0 (MPC-GPS's prior then has no feedback gain).
    fn proprioceptive_dim(&self) -> usize {
        0
    }

    /// Writes `∂o/∂x` of the first [`proprioceptive_dim`](Task::proprioceptive_dim)
    /// observation entries at `x` into `out`, row-major
    /// (`proprioceptive_dim × NDX`, tangent-space columns). Default: nothing.
    fn proprioceptive_jacobian(&self, x: &SVector<f64, NX>, out: &mut [f64]) {
        let _ = (x, out);
    }

    /// The task of evaluation flight `flight` after training iteration
    /// `iteration` (e.g. a fresh world section; observation noise as the
    /// evaluation protocol wants) and the seed of that flight's noise
    /// stream. [`evaluate_flights`](crate::evaluate_flights) flies these.
    ///
    /// # Errors
    /// If the flight's task cannot be built.
    fn evaluation_flight(&self, iteration: usize, flight: usize) -> Result<(Self, u64), AlgoError>
    where
        Self: Sized;

    /// How policies are evaluated in this task ([`evaluate_flights`](crate::evaluate_flights)
    /// flies `flights` flights of [`evaluation_flight`](Task::evaluation_flight)).
    fn evaluation_protocol(&self) -> EvalProtocol;
}
