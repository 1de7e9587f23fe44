//! A picture of one flight of a learned policy: evaluation flight `k` of
//! [`plato_quadrotor::evaluate_policy`] (same world, start, noise and failure
//! rules, flown by [`plato_quadrotor::trace_evaluation_flight`]), drawn from
//! above over the obstacles with plato-world's [`plato_world::svg::top_down`].

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use plato_dynamics::quadrotor;
use plato_policy::{GaussianMlp, Policy};
use plato_quadrotor::{TrainerConfig, evaluation_world, trace_evaluation_flight};
use plato_world::{Scene, svg};

use crate::config::Experiment;
use crate::error::ExperimentError;
use crate::layout::policy_path;
use crate::records::write_atomic;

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

fn algo(e: plato_algos::AlgoError) -> ExperimentError {
    ExperimentError::Trainer {
        context: "flight picture".into(),
        message: e.to_string(),
        source: Some(Box::new(e)),
    }
}

/// Flies evaluation flight `flight` of the policy at `iteration` (run seed
/// `seed`) exactly as the evaluation does; returns the trace and its world.
///
/// # Errors
/// [`ExperimentError::Trainer`] if the configuration is invalid or the
/// policy's observation length does not match.
pub fn fly(
    policy: &dyn Policy<4>,
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
    flight: usize,
) -> Result<(FlightTrace, Box<dyn Scene + Send + Sync>), ExperimentError> {
    let mut positions = Vec::new();
    let mut last = None;
    let (flight_time_s, distance_m) =
        trace_evaluation_flight(policy, config, seed, iteration, flight, &mut |x| {
            let p = quadrotor::position(x);
            if p.iter().all(|v| v.is_finite()) {
                positions.push(p);
            }
            last = Some(*x);
        })
        .map_err(algo)?;
    let scene = evaluation_world(config, seed, iteration, flight).map_err(algo)?;
    let cap = config.evaluation.max_flight_time_s;
    let dt = config.quadrotor.dt;
    let failed = flight_time_s + 0.5 * dt < cap
        || last.is_some_and(|x| x.iter().any(|v: &f64| !v.is_finite()));
    Ok((
        FlightTrace {
            positions,
            failed,
            flight_time_s,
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
/// `path`; returns the trace. It is evaluation flight 0 of the final
/// iteration, capped at the experiment's evaluation cap.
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
    let iteration = experiment.iterations().saturating_sub(1);
    let (trace, scene) = fly(&policy, &arm.trainer, seed, iteration, 0)?;
    write_atomic(path, &flight_svg(scene.as_ref(), &trace))?;
    Ok(trace)
}
