//! A picture of one flight of a learned policy: the policy flies alone (mean
//! action plus the configured control and observation noise) from a free
//! start at the target height until it fails or reaches the cap, and the
//! path is drawn from above over the obstacles with plato-world's
//! [`plato_world::svg::top_down`].
//!
//! The flight uses the evaluation's failure rules (collision sphere against
//! obstacles and ground, the flight envelope, non-finite state) but its own
//! world and noise seeds (derived from the given seed), since `plato-algos`
//! keeps its evaluation flight private; it illustrates a policy and does not
//! enter any statistic. With velocity commands, the command is held
//! constant at the middle of the forward range, sideways 0.

use std::path::{Path, PathBuf};

use nalgebra::{SVector, UnitQuaternion, Vector3};
use plato_algos::{Observer, TrainerConfig};
use plato_dynamics::Dynamics;
use plato_dynamics::quadrotor::{self, Quadrotor};
use plato_policy::{GaussianMlp, Policy};
use plato_world::{Scene, WorldConfig, svg};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::{Experiment, fnv1a64};
use crate::error::ExperimentError;
use crate::records::write_atomic;
use crate::runner::policy_path;

/// The path of one flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightTrace {
    /// Vehicle positions (m, world frame), one per control step, from the start.
    pub positions: Vec<Vector3<f64>>,
    /// Whether the flight ended in a failure (else it reached the cap).
    pub failed: bool,
    /// Flight time (s).
    pub flight_time_s: f64,
    /// Distance flown along +x (m).
    pub distance_m: f64,
}

fn algo(e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Trainer {
        context: "flight picture".into(),
        message: e.to_string(),
    }
}

/// Whether state `x` has failed (the evaluation's rules).
fn failed(scene: &dyn Scene, x: &SVector<f64, 13>, config: &TrainerConfig) -> bool {
    if x.iter().any(|v| !v.is_finite()) {
        return true;
    }
    let p = quadrotor::position(x);
    if p.z > config.envelope.max_height_m {
        return true;
    }
    if (p.y - scene.track_point(p.x).y).abs() > config.envelope.max_lateral_m {
        return true;
    }
    scene.collides(&p, config.cost.vehicle_radius_m)
}

/// Flies `policy` alone in the world of `config` (seeded with `world_seed`)
/// for at most `max_time_s` seconds; returns the trace and the world.
///
/// # Errors
/// [`ExperimentError::Trainer`] if the configuration is invalid, the
/// policy's observation length does not match, or no free start exists.
pub fn fly(
    policy: &dyn Policy<4>,
    config: &TrainerConfig,
    world_seed: u64,
    noise_seed: u64,
    max_time_s: f64,
) -> Result<(FlightTrace, Box<dyn Scene + Send + Sync>), ExperimentError> {
    config.validate().map_err(algo)?;
    let quad = Quadrotor::new(config.quadrotor).map_err(algo)?;
    let command: Vec<f64> = match &config.commands {
        Some(c) => vec![0.5 * (c.forward_min_m_s + c.forward_max_m_s), 0.0],
        None => Vec::new(),
    };
    let observer = Observer::new(
        &config.observation,
        command.len(),
        config.noise.proprioceptive,
    )
    .map_err(algo)?;
    if policy.observation_dim() != observer.dim() {
        return Err(algo(format!(
            "policy reads {} values, the configuration observes {}",
            policy.observation_dim(),
            observer.dim()
        )));
    }
    let mut world = config.world;
    match &mut world {
        WorldConfig::Forest(c) => c.seed = world_seed,
        WorldConfig::Canyon(c) => c.seed = world_seed,
        WorldConfig::Switching(c) => c.seed = world_seed,
    }
    let mut scene = world.build().map_err(algo)?;
    let h = config.cost.target_height_m;
    let clearance = config.reset.clearance_m.min(h * 0.999);
    let start = (0..50)
        .find_map(|k| scene.free_position(k as f64, h, clearance))
        .ok_or_else(|| algo("no free start position within 50 m of x = 0"))?;
    let v0 = if command.len() == 2 {
        Vector3::new(command[0], command[1], 0.0)
    } else {
        config.cost.target_velocity(scene.as_ref(), &start)
    };
    let mut x =
        quadrotor::state_from_parts(&start, &UnitQuaternion::identity(), &v0, &Vector3::zeros());
    let mut rng = ChaCha8Rng::seed_from_u64(noise_seed);
    let dt = quad.dt();
    let cap = ((max_time_s.max(dt) / dt).round() as usize).clamp(1, 10_000_000);
    let mut obs = vec![0.0; observer.dim()];
    let mut positions = vec![start];
    let sigma = config.noise.control_rad_s;
    let mut steps = 0;
    let mut has_failed = false;
    for _ in 0..cap {
        let p = quadrotor::position(&x);
        scene.advance(&p);
        observer
            .build(scene.as_ref(), &x, &command, &mut rng, &mut obs)
            .map_err(algo)?;
        let Ok(action) = policy.act(&obs) else {
            has_failed = true;
            break;
        };
        let noise = SVector::<f64, 4>::from_fn(|_, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            z * sigma
        });
        let u = quad.clamp_control(&(action.mean + noise));
        let next = quad.step(&x, &u);
        steps += 1;
        if failed(scene.as_ref(), &next, config) {
            let q = quadrotor::position(&next);
            if q.iter().all(|v| v.is_finite()) {
                positions.push(q);
            }
            has_failed = true;
            break;
        }
        x = next;
        positions.push(quadrotor::position(&x));
    }
    let distance_m = positions.last().map_or(0.0, |p| p.x - start.x);
    Ok((
        FlightTrace {
            positions,
            failed: has_failed,
            flight_time_s: steps as f64 * dt,
            distance_m,
        },
        scene,
    ))
}

/// The top-down SVG of `trace` in `scene`: obstacles along the flown
/// stretch (5 m before the start to 10 m past the end, at most 400 m), the
/// path, and a cross where it failed.
pub fn flight_svg(scene: &dyn Scene, trace: &FlightTrace) -> String {
    let xs = trace.positions.iter().map(|p| p.x);
    let lo = xs.clone().fold(f64::INFINITY, f64::min);
    let hi = xs.fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo - 5.0, (hi + 10.0).min(lo + 400.0))
    } else {
        (0.0, 20.0)
    };
    let shown: Vec<Vector3<f64>> = trace
        .positions
        .iter()
        .copied()
        .filter(|p| p.x <= hi)
        .collect();
    let crashes: Vec<Vector3<f64>> = if trace.failed {
        trace.positions.last().copied().into_iter().collect()
    } else {
        Vec::new()
    };
    svg::top_down(scene, (lo, hi), &shown, &crashes)
}

/// Flies the saved final policy of `label` and `seed` (from
/// `<out>/policies/`, written by the runner) and writes its picture to
/// `path`; returns the trace. The flight is capped at the experiment's
/// evaluation cap.
///
/// # Errors
/// [`ExperimentError::Invalid`] if there is no such method;
/// [`ExperimentError::Io`] if the policy file is missing or unreadable; as
/// [`fly`].
pub fn write_flight_picture(
    experiment: &Experiment,
    label: &str,
    seed: u64,
    path: &Path,
) -> Result<FlightTrace, ExperimentError> {
    let arm = experiment.arm(label).ok_or_else(|| {
        let labels: Vec<&str> = experiment.arms.iter().map(|a| a.label.as_str()).collect();
        ExperimentError::invalid("method", label, format!("one of {}", labels.join(", ")))
    })?;
    let file: PathBuf = policy_path(&experiment.output, label, seed);
    let policy = GaussianMlp::<4>::load(&file).map_err(|e| ExperimentError::io(&file, e))?;
    let tag = fnv1a64(format!("flight-picture/{label}/{seed}").as_bytes());
    let (trace, scene) = fly(
        &policy,
        &arm.trainer,
        tag,
        tag ^ 0x5EED,
        experiment.config.evaluation.max_flight_time_s,
    )?;
    write_atomic(path, &flight_svg(scene.as_ref(), &trace))?;
    Ok(trace)
}
