//! Flight replay (feature `replay`): an evaluation flight of a learned
//! policy re-flown exactly as [`evaluate_policy`](crate::evaluate_policy)
//! flies it and recorded as an [MCAP](https://mcap.dev) file with JSON
//! messages and JSON schemas, most of them Foxglove's well-known ones, so
//! that Foxglove (or any MCAP reader) shows the vehicle, the world and the
//! sensor over time.
//!
//! # Topics
//!
//! Log times are `step · dt` from the flight's start, in nanoseconds
//! (`dt` the control period, 0.03 s by default). Frames: `world` (z up,
//! metres, the track along +x) and `body` (x forward, y left, z up, at the
//! vehicle's centre).
//!
//! | topic | schema | when | content |
//! | --- | --- | --- | --- |
//! | [`TOPIC_TF`] `/tf` | `foxglove.FrameTransform` | every state | `world` → `body`: position (m), orientation (unit quaternion, body to world) |
//! | [`TOPIC_POSE`] `/pose` | `foxglove.PoseInFrame` | every state | the same pose in `world` |
//! | [`TOPIC_LASER`] `/laser` | `foxglove.LaserScan` | every step (laser) | ranges (m) in `body`, bearings (rad) counter-clockwise from +x |
//! | [`TOPIC_CAMERA`] `/camera` | `foxglove.RawImage` | every step (camera) | `mono8`, rows × cols, row 0 at the top |
//! | [`TOPIC_ACTION`] `/action` | `plato.RotorSpeeds` | every step | the learner's mean action, rotor speeds (rad/s) |
//! | [`TOPIC_EXPERT_ACTION`] `/expert_action` | `plato.RotorSpeeds` | every step | the MPC expert's action (rad/s) at the same state, and its distance to the learner's (rad/s) |
//! | [`TOPIC_OBSTACLES`] `/world/obstacles` | `foxglove.SceneUpdate` | once, at 0 | the trunks (cylinders) and walls (boxes rotated about z) along the flown stretch |
//! | [`TOPIC_TRACK`] `/world/track` | `foxglove.SceneUpdate` | once, at 0 | the track's centre line and the flown path (line strips) |
//! | [`TOPIC_OUTCOME`] `/flight` | `plato.FlightOutcome` | once, at the end | steps, flight time (s), distance (m), failed |
//!
//! "Every state" is the state before each control step and the final
//! state (a non-finite final state is left out), so `/tf` has one message
//! more than `/action`. The sensor reading is the noiseless one at the
//! true pose (the policy saw it with the evaluation's sensor noise, if
//! any); the learner's action is its mean before the evaluation's motor
//! noise. The expert is the run's MPC teacher without a KL term (PLATO's
//! `π*`), warm-started along the learner's flight, as in training.
//!
//! The file has a Metadata record `plato` (seed, iteration, flight, the
//! control period and the caller's entries) and a summary section
//! (schemas, channels, statistics with per-channel message counts).

mod foxglove;
mod mcap;

use std::collections::BTreeMap;

use nalgebra::Vector3;
use plato_algos::{AlgoError, PolicyStep, Task, fly_policy};
use plato_dynamics::quadrotor::{self, State};
use plato_ilqg::{Mpc, Problem};
use plato_policy::Policy;
use plato_world::{AnySensor, Sensor, SensorConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use crate::config::{ObservationKind, TrainerConfig};
use crate::quadrotor_task::{QuadrotorTask, noiseless};

/// Topic of the body frame's transforms (`foxglove.FrameTransform`).
pub const TOPIC_TF: &str = "/tf";
/// Topic of the vehicle's pose in the world (`foxglove.PoseInFrame`).
pub const TOPIC_POSE: &str = "/pose";
/// Topic of the laser scans, m (`foxglove.LaserScan`; laser runs only).
pub const TOPIC_LASER: &str = "/laser";
/// Topic of the camera frames (`foxglove.RawImage`, `mono8`; camera runs only).
pub const TOPIC_CAMERA: &str = "/camera";
/// Topic of the learner's actions, rad/s (`plato.RotorSpeeds`).
pub const TOPIC_ACTION: &str = "/action";
/// Topic of the MPC expert's actions, rad/s (`plato.RotorSpeeds`).
pub const TOPIC_EXPERT_ACTION: &str = "/expert_action";
/// Topic of the obstacles (`foxglove.SceneUpdate`).
pub const TOPIC_OBSTACLES: &str = "/world/obstacles";
/// Topic of the centre line and the flown path (`foxglove.SceneUpdate`).
pub const TOPIC_TRACK: &str = "/world/track";
/// Topic of the flight's outcome (`plato.FlightOutcome`).
pub const TOPIC_OUTCOME: &str = "/flight";

/// Obstacles are listed from this far (m) before the first position to
/// this far past the last one plus the sensor's range.
const OBSTACLE_MARGIN_M: f64 = 10.0;
/// Length (m) along x of one obstacle entity of `/world/obstacles`.
const OBSTACLE_CHUNK_M: f64 = 20.0;

/// A recorded flight: the MCAP file's bytes and what it holds.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Replay {
    /// The MCAP file.
    pub bytes: Vec<u8>,
    /// Control steps flown (messages on `/action`).
    pub steps: usize,
    /// Flight time until the failure or the cap, s.
    pub flight_time_s: f64,
    /// Distance flown along the track (+x), m.
    pub distance_m: f64,
    /// Whether the flight ended in a failure (else it reached the cap).
    pub failed: bool,
    /// Obstacles written to `/world/obstacles`.
    pub obstacles: usize,
    /// Messages per topic, in channel order.
    pub messages: Vec<(String, u64)>,
}

/// What one control step left for the recording.
struct StepRecord {
    /// The learner's mean action, rad/s.
    action: [f64; 4],
    /// The expert's action, rad/s.
    expert: [f64; 4],
    /// The noiseless sensor reading (empty for the full-state observation).
    reading: Vec<f64>,
}

/// Everything flown, before it is written.
struct Recording {
    states: Vec<State>,
    steps: Vec<StepRecord>,
    flight_time_s: f64,
    distance_m: f64,
    failed: bool,
}

/// The sensor of `config`'s observation without its noise (`None` for the
/// full-state observation).
fn noiseless_sensor(
    config: &TrainerConfig,
) -> Result<Option<(SensorConfig, AnySensor)>, AlgoError> {
    match noiseless(&config.observation) {
        ObservationKind::Sensor(c) => {
            let sensor = c.build().map_err(|e| {
                AlgoError::rejected("TrainerConfig::observation", e, "a valid sensor")
            })?;
            Ok(Some((c, sensor)))
        }
        ObservationKind::FullState(_) => Ok(None),
    }
}

/// Flies evaluation flight `flight` of the policy at `iteration` of the run
/// `(config, seed)` (the same world, start and noise as
/// [`evaluate_policy`](crate::evaluate_policy) and
/// [`trace_evaluation_flight`](crate::trace_evaluation_flight)) and records
/// it with the expert's action at every step (see the [module
/// documentation](self) for the topics). `metadata` is added to the file's
/// `plato` Metadata record (e.g. the method's name).
///
/// # Errors
/// [`AlgoError::InvalidConfig`] for an invalid configuration or a policy
/// of the wrong observation length; the world's error if it has no start
/// position or a sensor reading fails.
pub fn record_evaluation_flight<P: Policy<4> + ?Sized>(
    policy: &P,
    config: &TrainerConfig,
    seed: u64,
    iteration: usize,
    flight: usize,
    metadata: &BTreeMap<String, String>,
) -> Result<Replay, AlgoError> {
    let (mut task, noise_seed) = QuadrotorTask::evaluation(config, seed, iteration, flight)?;
    if policy.observation_dim() != task.observation_dim() {
        return Err(AlgoError::config(
            "policy.observation_dim()",
            policy.observation_dim(),
            format!("{} (the configured observation)", task.observation_dim()),
        ));
    }
    let recording = fly_and_record(&mut task, policy, noise_seed)?;
    let mut meta = metadata.clone();
    for (k, v) in [
        ("seed", seed.to_string()),
        ("iteration", iteration.to_string()),
        ("flight", flight.to_string()),
        ("dt_s", task.active_config().quadrotor.dt.to_string()),
    ] {
        meta.insert(k.into(), v);
    }
    Ok(encode(&task, &recording, &meta))
}

/// Flies the evaluation flight of `task` and keeps every state and step.
fn fly_and_record<P: Policy<4> + ?Sized>(
    task: &mut QuadrotorTask,
    policy: &P,
    noise_seed: u64,
) -> Result<Recording, AlgoError> {
    let active = task.active_config().clone();
    let protocol = active.evaluation_protocol();
    let cap = protocol.cap_steps(active.quadrotor.dt);
    let sensor = noiseless_sensor(&active)?;
    let mut expert = Mpc::<13, 12, 4>::new(active.teacher.horizon, active.teacher.mpc)
        .map_err(|e| AlgoError::rejected("TrainerConfig::teacher", e, "a valid MPC"))?;
    let mut rng = ChaCha8Rng::seed_from_u64(0); // never drawn from: no sensor noise
    let mut states = Vec::new();
    let mut steps = Vec::new();
    let mut error = None;
    let outcome = fly_policy(
        task,
        policy,
        noise_seed,
        cap,
        protocol.control_noise,
        &mut |x| states.push(*x),
        &mut |s: &PolicyStep<'_, QuadrotorTask, 13, 4>| {
            let cost = s.task.cost(s.state);
            let u = expert
                .step(Problem::without_prior(s.task.dynamics(), &cost), s.state)
                .mean;
            let mut reading = Vec::new();
            if let Some((_, sensor)) = &sensor {
                reading.resize(sensor.dim(), 0.0);
                let (p, q) = (
                    quadrotor::position(s.state),
                    quadrotor::orientation(s.state),
                );
                let read = sensor.sense(s.task.scene(), &p, &q, &mut rng, &mut reading);
                if let Err(e) = read {
                    error.get_or_insert(AlgoError::rejected("sensor reading", e, "a full reading"));
                }
            }
            steps.push(StepRecord {
                action: (*s.action_mean).into(),
                expert: u.into(),
                reading,
            });
        },
    )?;
    if let Some(e) = error {
        return Err(e);
    }
    Ok(Recording {
        states,
        steps,
        flight_time_s: outcome.time_s,
        distance_m: outcome.distance_m,
        failed: !outcome.completed,
    })
}

/// The channel ids of a replay's topics.
struct Channels {
    tf: u16,
    pose: u16,
    sensor: Option<u16>,
    action: u16,
    expert: u16,
    obstacles: u16,
    track: u16,
    outcome: u16,
}

/// Writes the JSON Schema `schema` (named by its title); returns its id.
fn schema(w: &mut mcap::McapWriter, schema: &Value) -> u16 {
    let name = schema["title"].as_str().unwrap_or("unknown");
    let data = serde_json::to_vec(schema).unwrap_or_default();
    w.add_schema(name, "jsonschema", &data)
}

/// Writes the schemas and the JSON channels of a replay (a sensor channel
/// for `sensor`, if any).
fn channels(w: &mut mcap::McapWriter, sensor: Option<&SensorConfig>) -> Channels {
    let scene = schema(w, &foxglove::scene_update_schema());
    let transform = schema(w, &foxglove::frame_transform_schema());
    let pose = schema(w, &foxglove::pose_in_frame_schema());
    let sensor = sensor.map(|s| match s {
        SensorConfig::Laser(_) => (TOPIC_LASER, schema(w, &foxglove::laser_scan_schema())),
        SensorConfig::Camera(_) => (TOPIC_CAMERA, schema(w, &foxglove::raw_image_schema())),
    });
    let rotor = schema(w, &foxglove::rotor_speeds_schema());
    let outcome = schema(w, &foxglove::flight_outcome_schema());
    Channels {
        obstacles: w.add_channel(scene, TOPIC_OBSTACLES, "json"),
        track: w.add_channel(scene, TOPIC_TRACK, "json"),
        tf: w.add_channel(transform, TOPIC_TF, "json"),
        pose: w.add_channel(pose, TOPIC_POSE, "json"),
        sensor: sensor.map(|(topic, id)| w.add_channel(id, topic, "json")),
        action: w.add_channel(rotor, TOPIC_ACTION, "json"),
        expert: w.add_channel(rotor, TOPIC_EXPERT_ACTION, "json"),
        outcome: w.add_channel(outcome, TOPIC_OUTCOME, "json"),
    }
}

fn put(w: &mut mcap::McapWriter, channel: u16, ns: u64, value: &Value) {
    w.add_message(channel, ns, &serde_json::to_vec(value).unwrap_or_default());
}

/// The finite positions of `states` (m, world frame).
fn finite_positions(states: &[State]) -> Vec<Vector3<f64>> {
    states
        .iter()
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .map(quadrotor::position)
        .collect()
}

/// Writes the world (obstacles along the flown stretch, the centre line and
/// the path) at time 0; returns the number of obstacles.
fn write_world(
    w: &mut mcap::McapWriter,
    ch: &Channels,
    task: &QuadrotorTask,
    path: Vec<Vector3<f64>>,
    sensor_range_m: f64,
) -> usize {
    let lo = path.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let hi = path.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (
            lo - OBSTACLE_MARGIN_M,
            hi + sensor_range_m + OBSTACLE_MARGIN_M,
        )
    } else {
        (0.0, OBSTACLE_MARGIN_M)
    };
    let scene = task.scene();
    let obstacles = scene.obstacles_in(lo, hi);
    put(
        w,
        ch.obstacles,
        0,
        &foxglove::obstacle_scene(0, &obstacles, OBSTACLE_CHUNK_M),
    );
    let n = ((hi - lo).ceil().max(1.0) as usize).min(100_000);
    let centre: Vec<Vector3<f64>> = (0..=n)
        .map(|i| {
            let x = lo + (hi - lo) * i as f64 / n as f64;
            Vector3::new(x, scene.track_point(x).y, 0.02)
        })
        .collect();
    let lines = [
        ("track/centre_line", centre, [0.1, 0.7, 0.2, 1.0]),
        ("track/flown_path", path, [0.1, 0.3, 0.9, 1.0]),
    ];
    put(w, ch.track, 0, &foxglove::line_scene(0, &lines));
    obstacles.len()
}

/// Writes the sensor reading of one step at `ns`.
fn write_reading(
    w: &mut mcap::McapWriter,
    channel: u16,
    ns: u64,
    sensor: &SensorConfig,
    reading: &[f64],
) {
    let value = match sensor {
        SensorConfig::Laser(c) => {
            let half = if c.beams > 1 {
                0.5 * c.field_of_view
            } else {
                0.0
            };
            foxglove::laser_scan(ns, -half, half, reading)
        }
        SensorConfig::Camera(c) => foxglove::mono8_image(ns, c.rows, c.cols, reading),
    };
    put(w, channel, ns, &value);
}

/// The MCAP file of `recording` flown in `task`.
fn encode(task: &QuadrotorTask, rec: &Recording, metadata: &BTreeMap<String, String>) -> Replay {
    let library = concat!("plato-quadrotor ", env!("CARGO_PKG_VERSION"));
    let mut w = mcap::McapWriter::new("", library);
    let dt = task.active_config().quadrotor.dt;
    let sensor = noiseless_sensor(task.active_config()).ok().flatten();
    let ch = channels(&mut w, sensor.as_ref().map(|(c, _)| c));
    w.add_metadata("plato", metadata);
    let range = sensor.as_ref().map_or(0.0, |(_, s)| s.max_range());
    let obstacles = write_world(&mut w, &ch, task, finite_positions(&rec.states), range);
    let dt_ns = (dt * 1e9).round() as u64;
    for (k, x) in rec.states.iter().enumerate() {
        let ns = k as u64 * dt_ns;
        if x.iter().all(|v| v.is_finite()) {
            let (p, q) = (quadrotor::position(x), quadrotor::orientation(x));
            put(&mut w, ch.tf, ns, &foxglove::frame_transform(ns, &p, &q));
            put(&mut w, ch.pose, ns, &foxglove::pose_in_frame(ns, &p, &q));
        }
        let Some(step) = rec.steps.get(k) else {
            continue;
        };
        if let (Some(c), Some((s, _))) = (ch.sensor, &sensor) {
            write_reading(&mut w, c, ns, s, &step.reading);
        }
        let t = k as f64 * dt;
        let gap = step
            .action
            .iter()
            .zip(&step.expert)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        put(
            &mut w,
            ch.action,
            ns,
            &foxglove::rotor_speeds(ns, k, t, &step.action, 0.0),
        );
        put(
            &mut w,
            ch.expert,
            ns,
            &foxglove::rotor_speeds(ns, k, t, &step.expert, gap),
        );
    }
    let end = rec.states.len().saturating_sub(1) as u64 * dt_ns;
    let outcome = foxglove::flight_outcome(
        end,
        rec.steps.len(),
        rec.flight_time_s,
        rec.distance_m,
        rec.failed,
    );
    put(&mut w, ch.outcome, end, &outcome);
    let messages = w.message_counts();
    Replay {
        bytes: w.finish(),
        steps: rec.steps.len(),
        flight_time_s: rec.flight_time_s,
        distance_m: rec.distance_m,
        failed: rec.failed,
        obstacles,
        messages,
    }
}
