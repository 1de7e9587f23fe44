//! Evaluation of learned policies: flights of the policy alone until the
//! first failure or the cap (MTTF), and single traced flights.

use nalgebra::Vector2;
use plato_dynamics::quadrotor::{self, State};
use plato_dynamics::{Dynamics, Quadrotor};
use plato_policy::Policy;
use plato_world::{Scene, SensorConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::config::{ObservationKind, TrainerConfig};
use crate::error::AlgoError;
use crate::flight::{CommandState, Control, build_world, failure, normal4, safe_state_near};
use crate::observation::Observer;
use crate::record::EvalReport;
use crate::seeds::{Stream, derive};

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
    config.validate()?;
    let config = &*config.for_iteration(iteration);
    let (world_seed, _) = eval_seeds(config, seed, iteration, flight);
    build_world(&config.world, world_seed)
}

/// Seeds of evaluation flight `k` at `iteration`.
fn eval_seeds(config: &TrainerConfig, seed: u64, iteration: usize, k: usize) -> (u64, u64) {
    let it = if config.evaluation.common_flights {
        0
    } else {
        iteration as u64 + 1
    };
    (
        derive(seed, Stream::EvalWorld, it, k as u64),
        derive(seed, Stream::EvalNoise, it, k as u64),
    )
}

/// The observation kind with the sensor's own noise switched off.
fn noiseless(kind: &ObservationKind) -> ObservationKind {
    match *kind {
        ObservationKind::Sensor(SensorConfig::Laser(mut c)) => {
            c.noise_sigma = 0.0;
            ObservationKind::Sensor(SensorConfig::Laser(c))
        }
        ObservationKind::Sensor(SensorConfig::Camera(mut c)) => {
            c.noise_sigma = 0.0;
            ObservationKind::Sensor(SensorConfig::Camera(c))
        }
        other => other,
    }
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
/// the wrong observation length; [`AlgoError::NoFreePosition`].
pub fn evaluate_policy<P: Policy<4> + Sync + ?Sized>(
    policy: &P,
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
) -> Result<EvalReport, AlgoError> {
    let config = &*config.for_iteration(iteration);
    let (quad, observer) = evaluation_setup(config)?;
    if policy.observation_dim() != observer.dim() {
        return Err(AlgoError::config(
            "policy.observation_dim()",
            policy.observation_dim(),
            format!("{} (the configured observation)", observer.dim()),
        ));
    }
    let cap_steps = ((config.evaluation.max_flight_time_s / quad.dt()).round() as usize).max(1);
    let results: Vec<Result<(f64, f64), AlgoError>> = (0..config.evaluation.flights)
        .into_par_iter()
        .map(|k| {
            let (world_seed, noise_seed) = eval_seeds(config, seed, iteration, k);
            fly_policy(
                policy,
                config,
                &quad,
                &observer,
                world_seed,
                noise_seed,
                cap_steps,
                &mut |_| {},
                &mut |_| {},
            )
        })
        .collect();
    let mut times = Vec::with_capacity(results.len());
    let mut dists = Vec::with_capacity(results.len());
    for r in results {
        let (t, d) = r?;
        times.push(t);
        dists.push(d);
    }
    Ok(EvalReport::from_flights(
        times,
        dists,
        cap_steps as f64 * quad.dt(),
    ))
}

/// The vehicle and the observer of an evaluation flight (validates `config`;
/// the sensor's own noise is off unless `config.evaluation.noise`).
fn evaluation_setup(config: &TrainerConfig) -> Result<(Quadrotor, Observer), AlgoError> {
    config.validate()?;
    let quad = Quadrotor::new(config.quadrotor)
        .map_err(|e| AlgoError::config("TrainerConfig::quadrotor", e, "valid parameters"))?;
    let command_dim = if config.commands.is_some() { 2 } else { 0 };
    let observer = if config.evaluation.noise {
        Observer::new(
            &config.observation,
            command_dim,
            config.noise.proprioceptive,
        )?
    } else {
        Observer::new(
            &noiseless(&config.observation),
            command_dim,
            plato_world::ProprioceptiveNoise::default(),
        )?
    };
    Ok((quad, observer))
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
    fly_numbered_flight(
        policy,
        config,
        seed,
        iteration,
        flight,
        on_state,
        &mut |_| {},
    )
}

/// What the policy saw and did at one step of a flight of its own.
pub(crate) struct PolicyStep<'a> {
    /// The world.
    pub(crate) scene: &'a dyn Scene,
    /// The true state before the step.
    pub(crate) state: &'a State,
    /// The policy's mean action (before noise and clamping).
    pub(crate) action_mean: &'a Control,
    /// The user velocity command, if any.
    pub(crate) command: Option<Vector2<f64>>,
    /// Step index from the flight's start.
    pub(crate) step: usize,
}

/// Flies evaluation flight `flight` of `iteration` (the worlds and starts of
/// [`evaluate_policy`]), calling `on_state` with the state before every step
/// and the final state, and `on_step` at every step. Returns (flight time in
/// s, distance along +x in m).
pub(crate) fn fly_numbered_flight<P: Policy<4> + ?Sized>(
    policy: &P,
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
    flight: usize,
    on_state: &mut dyn FnMut(&State),
    on_step: &mut dyn FnMut(&PolicyStep<'_>),
) -> Result<(f64, f64), AlgoError> {
    let config = &*config.for_iteration(iteration);
    let (quad, observer) = evaluation_setup(config)?;
    let cap_steps = ((config.evaluation.max_flight_time_s / quad.dt()).round() as usize).max(1);
    let (world_seed, noise_seed) = eval_seeds(config, seed, iteration, flight);
    fly_policy(
        policy, config, &quad, &observer, world_seed, noise_seed, cap_steps, on_state, on_step,
    )
}

/// One evaluation flight; returns (flight time s, distance along +x m).
#[allow(clippy::too_many_arguments)]
fn fly_policy<P: Policy<4> + ?Sized>(
    policy: &P,
    config: &TrainerConfig,
    quad: &Quadrotor,
    observer: &Observer,
    world_seed: u64,
    noise_seed: u64,
    cap_steps: usize,
    on_state: &mut dyn FnMut(&State),
    on_step: &mut dyn FnMut(&PolicyStep<'_>),
) -> Result<(f64, f64), AlgoError> {
    let mut scene = build_world(&config.world, world_seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(noise_seed);
    let mut command = config.commands.map(|c| CommandState::sample(&c, &mut rng));
    let mut x = safe_state_near(
        scene.as_ref(),
        0.0,
        config,
        command.as_ref().map(|c| &c.value),
    )?;
    let x0 = quadrotor::position(&x).x;
    let mut obs = vec![0.0; observer.dim()];
    let sigma = if config.evaluation.noise {
        config.noise.control_rad_s
    } else {
        0.0
    };
    for step in 0..cap_steps {
        on_state(&x);
        let p = quadrotor::position(&x);
        scene.advance(&p);
        let cmd_values = command.map(|c| [c.value.x, c.value.y]);
        let cmd: &[f64] = match &cmd_values {
            Some(c) => c,
            None => &[],
        };
        observer.build(scene.as_ref(), &x, cmd, &mut rng, &mut obs)?;
        let u = match policy.act(&obs) {
            Ok(a) => a.mean,
            // A policy that cannot act has failed.
            Err(_) => return Ok((step as f64 * quad.dt(), p.x - x0)),
        };
        on_step(&PolicyStep {
            scene: scene.as_ref(),
            state: &x,
            action_mean: &u,
            command: command.map(|c| c.value),
            step,
        });
        let n = normal4(&mut rng);
        let u = quad.clamp_control(&(u + n * sigma));
        let next = quad.step(&x, &u);
        if failure(scene.as_ref(), &next, config).is_some() {
            on_state(&next);
            let d = quadrotor::position(&next).x;
            let d = if d.is_finite() { d - x0 } else { p.x - x0 };
            return Ok(((step + 1) as f64 * quad.dt(), d));
        }
        x = next;
        if let (Some(c), Some(cc)) = (command.as_mut(), config.commands.as_ref()) {
            c.update(cc, &quadrotor::velocity(&x), quad.dt(), &mut rng);
        }
    }
    on_state(&x);
    Ok((cap_steps as f64 * quad.dt(), quadrotor::position(&x).x - x0))
}
