//! The robot and its world, as the training methods see them: the
//! [`Task`] trait and its optional extension for episodic training,
//! [`EpisodicTask`].
//!
//! A task bundles what PLATO and its baselines need from a robot: its
//! [`Dynamics`], the task cost at the current state (an iLQG [`Cost`]), the
//! learner's observation and the failure test. Six functions are required;
//! the rest have defaults. How learned policies are evaluated is a trait of
//! its own, [`EvaluationFlights`](crate::EvaluationFlights).

use nalgebra::{DMatrix, SVector};
use plato_dynamics::Dynamics;
use plato_ilqg::Cost;

use crate::error::AlgoError;
use crate::seeds::TaskRng;

/// How a run of the robot failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// A crash: a collision, or a state that is no longer finite. Counted in
    /// [`IterationRecord::training_crashes`](crate::IterationRecord::training_crashes).
    Crash,
    /// The robot left its allowed region without hitting anything. Counted
    /// in [`IterationRecord::training_envelope_exits`](crate::IterationRecord::training_envelope_exits).
    LeftEnvelope,
}

/// A robot in its world, for training and evaluating learned policies.
///
/// `NX` is the state size, `NDX` its tangent size (state differences, e.g.
/// 12 for a 13-entry state with a quaternion) and `NU` the control size, as
/// in [`Dynamics`].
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
/// Required: [`dynamics`](Task::dynamics), [`observation_dim`](Task::observation_dim),
/// [`start`](Task::start), [`cost`](Task::cost), [`observe`](Task::observe)
/// and [`failure`](Task::failure).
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
    /// If the task cannot place the robot.
    fn start(&mut self, rng: &mut TaskRng) -> Result<SVector<f64, NX>, AlgoError>;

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
    /// are dropped). Default: a new [`start`](Task::start).
    ///
    /// # Errors
    /// If no safe state exists.
    fn respawn(
        &mut self,
        failed: &SVector<f64, NX>,
        rng: &mut TaskRng,
    ) -> Result<SVector<f64, NX>, AlgoError> {
        let _ = failed;
        self.start(rng)
    }

    /// Called before every step from `x` (e.g. to stream an endless world
    /// around the robot). Default: nothing.
    fn prepare(&mut self, x: &SVector<f64, NX>) {
        let _ = x;
    }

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

    /// Progress of the state `x` along the task (m, e.g. the distance along
    /// a track), for the evaluation's distances. Default 0.
    fn progress_m(&self, x: &SVector<f64, NX>) -> f64 {
        let _ = x;
        0.0
    }

    /// The task's episodic extension, if it supports episodic training
    /// (MPC-GPS): implement [`EpisodicTask`] and return `Some(self)`.
    /// Default: `None`.
    fn as_episodic(&mut self) -> Option<&mut dyn EpisodicTask<NX, NDX, NU>> {
        None
    }
}

/// What episodic training (MPC-GPS and PLATO on its conditions) needs
/// beyond a [`Task`]: fixed start conditions, and the part of the
/// observation that is a function of the state (to linearise the learner
/// along a recorded episode). A task offers it through
/// [`Task::as_episodic`].
pub trait EpisodicTask<const NX: usize, const NDX: usize, const NU: usize> {
    /// Sets up the fixed start condition `condition`: the next
    /// [`Task::start`] must begin the same episode every time.
    ///
    /// # Errors
    /// If the condition's world cannot be built.
    fn enter_condition(&mut self, condition: usize) -> Result<(), AlgoError>;

    /// Number of leading observation entries that are functions of the
    /// state alone (proprioception). Default 0 (MPC-GPS's prior then has no
    /// feedback gain).
    fn proprioceptive_dim(&self) -> usize {
        0
    }

    /// Writes `∂o/∂x` of the first [`proprioceptive_dim`](EpisodicTask::proprioceptive_dim)
    /// observation entries at `x` into `out`, a `proprioceptive_dim × NDX`
    /// matrix (tangent-space columns). Default: nothing.
    fn proprioceptive_jacobian(&self, x: &SVector<f64, NX>, out: &mut DMatrix<f64>) {
        let _ = (x, out);
    }
}
