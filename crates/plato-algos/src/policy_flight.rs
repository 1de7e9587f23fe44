//! Flights of a policy alone in any [`Task`]: one flight until the first
//! failure or a cap ([`fly_policy`]), and the mean time to failure over
//! the task's evaluation flights ([`evaluate_flights`]).

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_policy::Policy;
use rand::SeedableRng;
use rayon::prelude::*;

use crate::error::AlgoError;
use crate::record::EvalReport;
use crate::task::{Task, TaskRng};
use crate::teacher::standard_normal;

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
        let u = match policy.act(&obs) {
            Ok(a) => a.mean,
            Err(_) => {
                return Ok(FlightOutcome {
                    time_s: step as f64 * dt,
                    distance_m: here - x0,
                    completed: false,
                });
            }
        };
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

/// Control steps of a flight capped at `max_flight_time_s` (rounded, at
/// least 1).
pub(crate) fn cap_steps(max_flight_time_s: f64, dt: f64) -> usize {
    ((max_flight_time_s / dt).round() as usize).max(1)
}

/// Evaluates `policy` after training iteration `iteration` by the task's
/// [`EvalProtocol`](crate::EvalProtocol): its `flights` flights
/// ([`fly_policy`]) in the tasks of [`Task::evaluation_flight`], in
/// parallel (rayon; the result does not depend on the thread count). The
/// report's MTTF is the mean flight time.
///
/// # Errors
/// [`AlgoError::InvalidConfig`] for a policy of the wrong observation
/// length, `flights = 0` or a cap that is not positive; the task's errors.
pub fn evaluate_flights<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    task: &T,
    policy: &P,
    iteration: usize,
) -> Result<EvalReport, AlgoError>
where
    T: Task<NX, NDX, NU> + Sync,
    P: Policy<NU> + Sync + ?Sized,
{
    if policy.observation_dim() != task.observation_dim() {
        return Err(AlgoError::config(
            "policy.observation_dim()",
            policy.observation_dim(),
            format!("{} (the task's observation)", task.observation_dim()),
        ));
    }
    evaluate_made(
        policy,
        task.evaluation_protocol(),
        task.dynamics().dt(),
        |k| task.evaluation_flight(iteration, k),
    )
}

/// [`evaluate_flights`] with the flights' tasks made by `make(k)` (task,
/// noise seed) and the control period `dt` (s), for callers that have no
/// task to ask (e.g. an evaluation from a configuration alone).
pub(crate) fn evaluate_made<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    policy: &P,
    protocol: crate::EvalProtocol,
    dt: f64,
    make: impl Fn(usize) -> Result<(T, u64), AlgoError> + Sync,
) -> Result<EvalReport, AlgoError>
where
    T: Task<NX, NDX, NU>,
    P: Policy<NU> + Sync + ?Sized,
{
    let crate::EvalProtocol {
        flights,
        max_flight_time_s,
        control_noise,
    } = protocol;
    if flights == 0 {
        return Err(AlgoError::config("flights", flights, "at least 1"));
    }
    if !(max_flight_time_s.is_finite() && max_flight_time_s > 0.0) {
        return Err(AlgoError::config(
            "max_flight_time_s",
            max_flight_time_s,
            "a duration > 0 s",
        ));
    }
    let cap_steps = cap_steps(max_flight_time_s, dt);
    let results: Vec<Result<FlightOutcome, AlgoError>> = (0..flights)
        .into_par_iter()
        .map(|k| {
            let (mut flight_task, noise_seed) = make(k)?;
            fly_policy(
                &mut flight_task,
                policy,
                noise_seed,
                cap_steps,
                control_noise,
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
