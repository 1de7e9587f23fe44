//! Evaluation of learned quadrotor policies from a configuration: flights
//! of the policy alone until the first failure or the cap (MTTF), and single
//! traced flights, through plato-algos' [`evaluate_flights_with`] and
//! [`fly_policy`] on [`QuadrotorTask`].

use plato_algos::{AlgoError, EvalReport, evaluate_flights_with, fly_policy};
use plato_dynamics::quadrotor::State;
use plato_policy::Policy;
use plato_world::Scene;

use crate::config::TrainerConfig;
use crate::quadrotor_task::QuadrotorTask;

/// The world of evaluation flight `flight` of the policy at `iteration`
/// (the scene [`trace_evaluation_flight`] flies through, built from the same
/// derived seed), e.g. to draw that flight.
///
/// # Errors
/// [`AlgoError`] if `config` is invalid.
pub fn evaluation_world(
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
    flight: usize,
) -> Result<Box<dyn Scene + Send + Sync>, AlgoError> {
    let (task, _) = QuadrotorTask::evaluation(config, seed, iteration, flight)?;
    Ok(task.into_scene())
}

/// Evaluates a policy: `config.evaluation.flights` flights of the policy
/// alone, each in a fresh world section and from a fresh start, executing
/// the policy's **mean** action (plus control noise if
/// `evaluation.noise`), until the first failure (collision, ground, leaving
/// the envelope, non-finite state) or the cap. Flights run in parallel
/// (rayon); results do not depend on the thread count.
///
/// World and noise seeds of flight `k` are derived from `(seed, k)` (or
/// `(seed, iteration, k)` if `evaluation.common_flights` is false).
///
/// # Errors
/// [`AlgoError::InvalidConfig`] for an invalid configuration or a policy of
/// the wrong observation length; the world's error if it has no start
/// position.
pub fn evaluate_policy<P: Policy<4> + Sync + ?Sized>(
    policy: &P,
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
) -> Result<EvalReport, AlgoError> {
    config.validate()?;
    let expected = QuadrotorTask::observation_dim_of(config)?;
    if policy.observation_dim() != expected {
        return Err(AlgoError::config(
            "policy.observation_dim()",
            policy.observation_dim(),
            format!("{expected} (the configured observation)"),
        ));
    }
    let protocol = config.evaluation_protocol();
    evaluate_flights_with(policy, &protocol, config.quadrotor.dt, |k| {
        QuadrotorTask::evaluation_of_valid(config, seed, iteration, k)
    })
}

/// Flies evaluation flight `flight` of [`evaluate_policy`] (same world,
/// start and noise) and calls `on_state` with the state before every step
/// and with the final state. Returns (flight time in s, distance along +x in m).
/// Useful for pictures and debugging of single flights.
///
/// # Errors
/// As [`evaluate_policy`].
pub fn trace_evaluation_flight<P: Policy<4> + ?Sized>(
    policy: &P,
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
    flight: usize,
    on_state: &mut dyn FnMut(&State),
) -> Result<(f64, f64), AlgoError> {
    let (mut task, noise_seed) = QuadrotorTask::evaluation(config, seed, iteration, flight)?;
    let protocol = config.evaluation_protocol();
    let cap = protocol.cap_steps(config.quadrotor.dt);
    let outcome = fly_policy(
        &mut task,
        policy,
        noise_seed,
        cap,
        protocol.control_noise,
        on_state,
        &mut |_| {},
    )?;
    Ok((outcome.time_s, outcome.distance_m))
}
