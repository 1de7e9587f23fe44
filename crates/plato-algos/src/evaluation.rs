//! Evaluation of learned policies by their mean time to failure: the tasks
//! a policy is flown in ([`EvaluationFlights`]), one flight until the first
//! failure or the cap ([`fly_policy`]), and the MTTF over all flights
//! ([`evaluate_flights`], [`EvalReport`]).

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_policy::Policy;
use rand::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::EvalProtocol;
use crate::error::AlgoError;
use crate::seeds::{TaskRng, standard_normal};
use crate::stats::mean_std;
use crate::task::Task;

/// Where learned policies are evaluated: the task of each evaluation flight
/// (e.g. a fresh section of the world) and the seed of its noise stream.
/// A task that is flown in copies of itself returns `(self.clone(), k)` for
/// flight `k` (see the crate-level example).
pub trait EvaluationFlights<const NX: usize, const NDX: usize, const NU: usize>:
    Task<NX, NDX, NU> + Sized
{
    /// The task of evaluation flight `flight` after training iteration
    /// `iteration` and the seed of that flight's noise stream (the start,
    /// the observation noise and the control noise are drawn from it).
    ///
    /// # Errors
    /// If the flight's task cannot be built.
    fn evaluation_flight(&self, iteration: usize, flight: usize) -> Result<(Self, u64), AlgoError>;
}

/// Outcome of evaluating one policy: flights of the learned policy alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct EvalReport {
    /// Flight time of each evaluation flight until its first failure, capped
    /// at the maximum flight time, in seconds.
    pub flight_times_s: Vec<f64>,
    /// Progress of each flight ([`Task::progress_m`]), in metres.
    pub distances_m: Vec<f64>,
    /// Number of flights that reached the cap without failing.
    pub completed: usize,
    /// Mean time to failure (mean of `flight_times_s`), in seconds.
    pub mttf_s: f64,
    /// Sample standard deviation of `flight_times_s` (0 for one flight), in seconds.
    pub mttf_std_s: f64,
    /// Mean of `distances_m`, in metres.
    pub mean_distance_m: f64,
}

impl EvalReport {
    /// Summarises per-flight results of flights capped at `cap_s` seconds.
    pub fn from_flights(flight_times_s: Vec<f64>, distances_m: Vec<f64>, cap_s: f64) -> Self {
        let (mttf_s, mttf_std_s) = mean_std(&flight_times_s);
        let (mean_distance_m, _) = mean_std(&distances_m);
        let completed = flight_times_s
            .iter()
            .filter(|&&t| t >= cap_s - 1e-9)
            .count();
        EvalReport {
            flight_times_s,
            distances_m,
            completed,
            mttf_s,
            mttf_std_s,
            mean_distance_m,
        }
    }
}

/// How a flight of a policy ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightOutcome {
    /// Flight time until the first failure or the cap (s).
    pub time_s: f64,
    /// Progress from the start ([`Task::progress_m`] of the last finite
    /// state minus that of the first), m.
    pub distance_m: f64,
    /// Whether the flight reached the cap without failing.
    pub completed: bool,
}

/// What the policy saw and did at one step of a flight of its own.
#[derive(Debug)]
pub struct PolicyStep<'a, T, const NX: usize, const NU: usize> {
    /// The task at this step (e.g. for its [`cost`](Task::cost)).
    pub task: &'a T,
    /// The true state before the step.
    pub state: &'a SVector<f64, NX>,
    /// The policy's mean action (before noise and clamping).
    pub action_mean: &'a SVector<f64, NU>,
    /// Step index from the flight's start.
    pub step: usize,
}

/// Flies `policy` alone in `task` for at most `cap_steps` control steps,
/// executing its **mean** action plus `N(0, control_noise²)` on every
/// entry (clamped), until the first [`Task::failure`]. One random stream
/// seeded with `noise_seed` serves the start, the observation noise, the
/// control noise and [`Task::after_step`], in that order at every step.
/// `on_state` sees the state before every step and the final state;
/// `on_step` sees every step. A policy that cannot act (an error from
/// [`Policy::act`]) has failed at that step.
///
/// # Errors
/// The task's errors from [`Task::start`] and [`Task::observe`].
#[allow(clippy::too_many_arguments)]
pub fn fly_policy<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    task: &mut T,
    policy: &P,
    noise_seed: u64,
    cap_steps: usize,
    control_noise: f64,
    on_state: &mut dyn FnMut(&SVector<f64, NX>),
    on_step: &mut dyn FnMut(&PolicyStep<'_, T, NX, NU>),
) -> Result<FlightOutcome, AlgoError>
where
    T: Task<NX, NDX, NU>,
    P: Policy<NU> + ?Sized,
{
    let mut rng = TaskRng::seed_from_u64(noise_seed);
    let mut x = task.start(&mut rng)?;
    let dt = task.dynamics().dt();
    let x0 = task.progress_m(&x);
    let mut obs = vec![0.0; task.observation_dim()];
    for step in 0..cap_steps {
        on_state(&x);
        task.prepare(&x);
        task.observe(&x, &mut rng, &mut obs)?;
        let here = task.progress_m(&x);
        let Ok(action) = policy.act(&obs) else {
            return Ok(FlightOutcome {
                time_s: step as f64 * dt,
                distance_m: here - x0,
                completed: false,
            });
        };
        let u = action.mean;
        on_step(&PolicyStep {
            task,
            state: &x,
            action_mean: &u,
            step,
        });
        let n = standard_normal::<NU>(&mut rng);
        let dynamics = task.dynamics();
        let u = dynamics.clamp_control(&(u + n * control_noise));
        let next = dynamics.step(&x, &u);
        if task.failure(&next).is_some() {
            on_state(&next);
            let d = task.progress_m(&next);
            let d = if d.is_finite() { d - x0 } else { here - x0 };
            return Ok(FlightOutcome {
                time_s: (step + 1) as f64 * dt,
                distance_m: d,
                completed: false,
            });
        }
        x = next;
        task.after_step(&x, &mut rng);
    }
    on_state(&x);
    Ok(FlightOutcome {
        time_s: cap_steps as f64 * dt,
        distance_m: task.progress_m(&x) - x0,
        completed: true,
    })
}

/// Evaluates `policy` after training iteration `iteration` by `protocol`:
/// its flights ([`fly_policy`]) in the tasks of
/// [`EvaluationFlights::evaluation_flight`], in parallel (rayon; the result
/// does not depend on the thread count). The report's MTTF is the mean
/// flight time.
///
/// # Errors
/// [`AlgoError::InvalidConfig`] for a policy of the wrong observation
/// length or an invalid protocol; the task's errors.
pub fn evaluate_flights<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    task: &T,
    policy: &P,
    iteration: usize,
    protocol: &EvalProtocol,
) -> Result<EvalReport, AlgoError>
where
    T: EvaluationFlights<NX, NDX, NU> + Sync,
    P: Policy<NU> + Sync + ?Sized,
{
    if policy.observation_dim() != task.observation_dim() {
        return Err(AlgoError::config(
            "policy.observation_dim()",
            policy.observation_dim(),
            format!("{} (the task's observation)", task.observation_dim()),
        ));
    }
    evaluate_flights_with(policy, protocol, task.dynamics().dt(), |k| {
        task.evaluation_flight(iteration, k)
    })
}

/// [`evaluate_flights`] with the flights' tasks made by `make(k)` (task,
/// noise seed) and the control period `dt` (s), for callers that have no
/// task to ask (e.g. an evaluation from a configuration alone). The
/// policy's observation length is not checked here.
///
/// # Errors
/// [`AlgoError::InvalidConfig`] for an invalid protocol; the errors of
/// `make` and of the flights.
pub fn evaluate_flights_with<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    policy: &P,
    protocol: &EvalProtocol,
    dt: f64,
    make: impl Fn(usize) -> Result<(T, u64), AlgoError> + Sync,
) -> Result<EvalReport, AlgoError>
where
    T: Task<NX, NDX, NU>,
    P: Policy<NU> + Sync + ?Sized,
{
    protocol.validate()?;
    let cap_steps = protocol.cap_steps(dt);
    let results: Vec<Result<FlightOutcome, AlgoError>> = (0..protocol.flights)
        .into_par_iter()
        .map(|k| {
            let (mut flight_task, noise_seed) = make(k)?;
            fly_policy(
                &mut flight_task,
                policy,
                noise_seed,
                cap_steps,
                protocol.control_noise,
                &mut |_| {},
                &mut |_| {},
            )
        })
        .collect();
    let mut times = Vec::with_capacity(results.len());
    let mut dists = Vec::with_capacity(results.len());
    for r in results {
        let o = r?;
        times.push(o.time_s);
        dists.push(o.distance_m);
    }
    Ok(EvalReport::from_flights(
        times,
        dists,
        cap_steps as f64 * dt,
    ))
}
