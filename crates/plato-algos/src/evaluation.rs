//! Evaluation of learned policies by their mean time to failure: the tasks
//! a policy is flown in ([`EvaluationFlights`]), one flight until the first
//! failure or the cap ([`fly_policy`]), and the MTTF over all flights
//! ([`evaluate_flights`], [`EvalReport`]).

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_policy::{GaussianAction, Policy, PolicyError};
use rand::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::AlgoError;
use crate::protocol::EvalProtocol;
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

/// One flight of a policy alone in progress: the task, the flight's random
/// stream, the state and the last observation. [`fly_policy`] flies one;
/// [`evaluate_flights_with`] flies all of an evaluation in lockstep, so
/// that the policy acts for all of them at once.
struct Flight<'t, T, const NX: usize> {
    task: &'t mut T,
    rng: TaskRng,
    x: SVector<f64, NX>,
    /// Progress at the start, m.
    x0: f64,
    /// Progress at the last observation, m.
    here: f64,
    obs: Vec<f64>,
}

impl<'t, T, const NX: usize> Flight<'t, T, NX> {
    /// Seeds the flight's stream with `noise_seed` and draws the start.
    ///
    /// # Errors
    /// The task's error from [`Task::start`].
    fn start<const NDX: usize, const NU: usize>(
        task: &'t mut T,
        noise_seed: u64,
    ) -> Result<Self, AlgoError>
    where
        T: Task<NX, NDX, NU>,
    {
        let mut rng = TaskRng::seed_from_u64(noise_seed);
        let x = task.start(&mut rng)?;
        let x0 = task.progress_m(&x);
        let obs = vec![0.0; task.observation_dim()];
        Ok(Self {
            task,
            rng,
            x,
            x0,
            here: x0,
            obs,
        })
    }

    /// Prepares the task at the current state and observes it (drawing the
    /// observation noise).
    ///
    /// # Errors
    /// The task's error from [`Task::observe`].
    fn observe<const NDX: usize, const NU: usize>(&mut self) -> Result<(), AlgoError>
    where
        T: Task<NX, NDX, NU>,
    {
        self.task.prepare(&self.x);
        self.task.observe(&self.x, &mut self.rng, &mut self.obs)?;
        self.here = self.task.progress_m(&self.x);
        Ok(())
    }

    /// Control step `step` with the policy's answer to the last
    /// observation: its mean plus `N(0, control_noise²)` (clamped), one
    /// step of the dynamics, the failure test and [`Task::after_step`].
    /// Returns how the flight ended if it did (the policy could not act,
    /// or the next state fails); `on_state` sees a failing next state.
    fn advance<const NDX: usize, const NU: usize>(
        &mut self,
        action: Result<&GaussianAction<NU>, ()>,
        step: usize,
        control_noise: f64,
        on_state: &mut dyn FnMut(&SVector<f64, NX>),
    ) -> Option<FlightOutcome>
    where
        T: Task<NX, NDX, NU>,
    {
        let dt = self.task.dynamics().dt();
        let Ok(action) = action else {
            return Some(FlightOutcome {
                time_s: step as f64 * dt,
                distance_m: self.here - self.x0,
                completed: false,
            });
        };
        let n = standard_normal::<NU>(&mut self.rng);
        let dynamics = self.task.dynamics();
        let u = dynamics.clamp_control(&(action.mean + n * control_noise));
        let next = dynamics.step(&self.x, &u);
        if self.task.failure(&next).is_some() {
            on_state(&next);
            let d = self.task.progress_m(&next);
            let d = if d.is_finite() {
                d - self.x0
            } else {
                self.here - self.x0
            };
            return Some(FlightOutcome {
                time_s: (step + 1) as f64 * dt,
                distance_m: d,
                completed: false,
            });
        }
        self.x = next;
        self.task.after_step(&self.x, &mut self.rng);
        None
    }

    /// The outcome of a flight that reached the cap of `cap_steps` steps.
    fn completed<const NDX: usize, const NU: usize>(&self, cap_steps: usize) -> FlightOutcome
    where
        T: Task<NX, NDX, NU>,
    {
        FlightOutcome {
            time_s: cap_steps as f64 * self.task.dynamics().dt(),
            distance_m: self.task.progress_m(&self.x) - self.x0,
            completed: true,
        }
    }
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
    let mut flight = Flight::start(task, noise_seed)?;
    for step in 0..cap_steps {
        on_state(&flight.x);
        flight.observe()?;
        let action = policy.act(&flight.obs);
        if let Ok(a) = &action {
            on_step(&PolicyStep {
                task: &*flight.task,
                state: &flight.x,
                action_mean: &a.mean,
                step,
            });
        }
        let action = action.as_ref().map_err(|_| ());
        if let Some(outcome) = flight.advance(action, step, control_noise, on_state) {
            return Ok(outcome);
        }
    }
    on_state(&flight.x);
    Ok(flight.completed(cap_steps))
}

/// Evaluates `policy` after training iteration `iteration` by `protocol`:
/// its flights (each as [`fly_policy`] flies it) in the tasks of
/// [`EvaluationFlights::evaluation_flight`], in lockstep groups that fly in
/// parallel ([`evaluate_flights_with`]; the result does not depend on the
/// thread count). The report's MTTF is the mean flight time.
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
/// policy's observation length is not checked here (a flight whose
/// observation has another length cannot act, so it fails at its first
/// step).
///
/// The flights are flown in lockstep, each exactly as [`fly_policy`] flies
/// it (its own task, state and random stream, drawn from in the same
/// order): at every control step the policy acts once for all flights of a
/// group still flying ([`Policy::act_batch`], e.g. one sweep over a
/// network's weights per layer instead of one per flight). The flights are
/// split into one contiguous group per rayon thread (one group of all
/// flights on one thread), and the groups fly in parallel; a task is built
/// and flown on one thread, so it need not be `Send`. The results do not
/// depend on the thread count.
///
/// # Errors
/// [`AlgoError::InvalidConfig`] for an invalid protocol; the errors of
/// `make` and of the flights (the first in flight order).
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
    let n = protocol.flights;
    let group = n.div_ceil(rayon::current_num_threads().max(1)).max(1);
    let groups: Vec<Vec<Result<FlightOutcome, AlgoError>>> = (0..n.div_ceil(group))
        .into_par_iter()
        .map(|g| {
            let flights = g * group..((g + 1) * group).min(n);
            fly_group(flights, &make, policy, cap_steps, protocol.control_noise)
        })
        .collect();
    let mut times = Vec::with_capacity(n);
    let mut dists = Vec::with_capacity(n);
    for o in groups.into_iter().flatten() {
        let o = o?;
        times.push(o.time_s);
        dists.push(o.distance_m);
    }
    Ok(EvalReport::from_flights(
        times,
        dists,
        cap_steps as f64 * dt,
    ))
}

/// Builds the tasks of `flights` with `make` and flies them in lockstep
/// ([`fly_lockstep`]); the outcome of each, in order.
fn fly_group<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    flights: std::ops::Range<usize>,
    make: &(impl Fn(usize) -> Result<(T, u64), AlgoError> + Sync),
    policy: &P,
    cap_steps: usize,
    control_noise: f64,
) -> Vec<Result<FlightOutcome, AlgoError>>
where
    T: Task<NX, NDX, NU>,
    P: Policy<NU> + ?Sized,
{
    let mut tasks = Vec::with_capacity(flights.len());
    let mut seeds = Vec::with_capacity(flights.len());
    for k in flights {
        match make(k) {
            Ok((task, seed)) => {
                tasks.push(Some(task));
                seeds.push(Ok(seed));
            }
            Err(e) => {
                tasks.push(None);
                seeds.push(Err(e));
            }
        }
    }
    let mut group: Vec<Lockstep<'_, T, NX>> = tasks
        .iter_mut()
        .zip(seeds)
        .map(|(task, seed)| Lockstep::start(task.as_mut(), seed, cap_steps))
        .collect();
    fly_lockstep(&mut group, policy, cap_steps, control_noise);
    group.into_iter().map(|f| f.outcome(cap_steps)).collect()
}

/// A flight of a lockstep evaluation: flying, or ended (an outcome or an
/// error), and its place in the step's batch of observations.
struct Lockstep<'t, T, const NX: usize> {
    flight: Option<Flight<'t, T, NX>>,
    end: Option<Result<FlightOutcome, AlgoError>>,
    /// Index of this flight's observation in the current batch, if it is in it.
    slot: Option<usize>,
}

impl<'t, T, const NX: usize> Lockstep<'t, T, NX> {
    /// Starts the flight (and observes it for step 0, if there is a step).
    fn start<const NDX: usize, const NU: usize>(
        task: Option<&'t mut T>,
        seed: Result<u64, AlgoError>,
        cap_steps: usize,
    ) -> Self
    where
        T: Task<NX, NDX, NU>,
    {
        let started = match (task, seed) {
            (Some(task), Ok(seed)) => Flight::start(task, seed),
            (_, Err(e)) => Err(e),
            (None, Ok(_)) => Err(AlgoError::config("flight task", "missing", "a task")),
        };
        let mut this = Self {
            flight: None,
            end: None,
            slot: None,
        };
        match started {
            Ok(flight) => {
                this.flight = Some(flight);
                if cap_steps > 0 {
                    this.observe();
                }
            }
            Err(e) => this.end = Some(Err(e)),
        }
        this
    }

    /// The flight, while it is flying.
    fn flying(&mut self) -> Option<&mut Flight<'t, T, NX>> {
        if self.end.is_some() {
            None
        } else {
            self.flight.as_mut()
        }
    }

    fn observe<const NDX: usize, const NU: usize>(&mut self)
    where
        T: Task<NX, NDX, NU>,
    {
        if let Some(f) = self.flying()
            && let Err(e) = f.observe()
        {
            self.end = Some(Err(e));
        }
    }

    /// Step `step` with the batch's `actions` (`None`: the batch was
    /// refused), then the observation for the next step if there is one.
    fn step<const NDX: usize, const NU: usize>(
        &mut self,
        actions: Option<&[Result<GaussianAction<NU>, PolicyError>]>,
        step: usize,
        cap_steps: usize,
        control_noise: f64,
    ) where
        T: Task<NX, NDX, NU>,
    {
        let action = match (self.slot, actions) {
            (Some(i), Some(a)) => a[i].as_ref().map_err(|_| ()),
            _ => Err(()),
        };
        let Some(f) = self.flying() else { return };
        if let Some(outcome) = f.advance(action, step, control_noise, &mut |_| {}) {
            self.end = Some(Ok(outcome));
        } else if step + 1 < cap_steps {
            self.observe();
        }
    }

    /// How the flight ended, or its completion at the cap.
    fn outcome<const NDX: usize, const NU: usize>(
        self,
        cap_steps: usize,
    ) -> Result<FlightOutcome, AlgoError>
    where
        T: Task<NX, NDX, NU>,
    {
        match (self.end, self.flight) {
            (Some(end), _) => end,
            (None, Some(f)) => Ok(f.completed(cap_steps)),
            (None, None) => Err(AlgoError::config("flight", "never started", "a flight")),
        }
    }
}

/// Flies `flights` in lockstep to the cap: per control step, one
/// [`Policy::act_batch`] over the observations of the flights still flying
/// (copied into one buffer, allocated once), then every flight's step and
/// next observation.
fn fly_lockstep<T, P, const NX: usize, const NDX: usize, const NU: usize>(
    flights: &mut [Lockstep<'_, T, NX>],
    policy: &P,
    cap_steps: usize,
    control_noise: f64,
) where
    T: Task<NX, NDX, NU>,
    P: Policy<NU> + ?Sized,
{
    let d = policy.observation_dim();
    let mut batch = Vec::with_capacity(flights.len() * d);
    let mut actions: Vec<Result<GaussianAction<NU>, PolicyError>> =
        Vec::with_capacity(flights.len());
    for step in 0..cap_steps {
        batch.clear();
        let mut m = 0;
        for f in flights.iter_mut() {
            f.slot = None;
            let Some(flight) = f.flying() else { continue };
            if flight.obs.len() == d {
                batch.extend_from_slice(&flight.obs);
                f.slot = Some(m);
                m += 1;
            }
        }
        if flights.iter().all(|f| f.end.is_some()) {
            break;
        }
        actions.truncate(m);
        actions.resize_with(m, || Err(PolicyError::EmptyDataset));
        let acted = policy.act_batch(&batch, &mut actions).is_ok();
        let actions = acted.then_some(&actions[..]);
        for f in flights.iter_mut() {
            f.step(actions, step, cap_steps, control_noise);
        }
    }
}
