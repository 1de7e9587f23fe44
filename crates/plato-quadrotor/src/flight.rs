//! The vehicle in its world: building a world from a seed, the failure
//! test, safe cruise states for starts and crash resets, and user velocity
//! commands.

use nalgebra::{SVector, UnitQuaternion, Vector2, Vector3};
use plato_dynamics::quadrotor::{self, State};
use plato_world::{Scene, WorldConfig};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use plato_algos::{AlgoError, Failure};

use crate::config::{CommandConfig, TrainerConfig};

/// Motor speeds, rad/s.
pub(crate) type Control = SVector<f64, 4>;
/// A world that can be moved across threads.
pub(crate) type SendScene = Box<dyn Scene + Send + Sync>;

/// Builds the world of `config` with its seed replaced by `seed` and its
/// streamed window widened, if needed, to at least `sensor_range_m` behind
/// and ahead of the vehicle: then every reading of a sensor of that range
/// is complete in every direction the vehicle may face
/// ([`StreamingConfig::check_sensor_range`](plato_world::StreamingConfig::check_sensor_range)),
/// and a reading that still left the window would be an error, never a
/// silent miss.
pub(crate) fn build_world(
    world: &WorldConfig,
    seed: u64,
    sensor_range_m: f64,
) -> Result<SendScene, AlgoError> {
    let mut w = *world;
    let streaming = match &mut w {
        WorldConfig::Forest(c) => {
            c.seed = seed;
            &mut c.streaming
        }
        WorldConfig::Canyon(c) => {
            c.seed = seed;
            &mut c.streaming
        }
        WorldConfig::Switching(c) => {
            c.seed = seed;
            &mut c.streaming
        }
    };
    streaming.behind = streaming.behind.max(sensor_range_m);
    streaming.ahead = streaming.ahead.max(sensor_range_m);
    w.build()
        .map_err(|e| AlgoError::rejected("TrainerConfig::world", e, "a valid WorldConfig"))
}

/// How the vehicle at `x` has failed, if it has: a non-finite state or a
/// collision of the collision sphere with an obstacle or the ground is a
/// [`Failure::Crash`]; leaving the flight envelope is
/// [`Failure::LeftEnvelope`].
pub(crate) fn failure(scene: &dyn Scene, x: &State, config: &TrainerConfig) -> Option<Failure> {
    if x.iter().any(|v| !v.is_finite()) {
        return Some(Failure::Crash);
    }
    let p = quadrotor::position(x);
    if scene.collides(&p, config.cost.vehicle_radius_m) {
        return Some(Failure::Crash);
    }
    let track = scene.track_point(p.x);
    let outside =
        p.z > config.envelope.max_height_m || (p.y - track.y).abs() > config.envelope.max_lateral_m;
    outside.then_some(Failure::LeftEnvelope)
}

/// A level state at `p` flying at velocity `v` (m/s), no rotation rate.
fn cruise_state(p: &Vector3<f64>, v: &Vector3<f64>) -> State {
    quadrotor::state_from_parts(p, &UnitQuaternion::identity(), v, &Vector3::zeros())
}

/// A collision-free cruise state near `x` (m along the track) at the target
/// height, searching further along the track (1 m steps, 50 tries) if needed.
pub(crate) fn safe_state_near(
    scene: &dyn Scene,
    x: f64,
    config: &TrainerConfig,
    command: Option<&Vector2<f64>>,
) -> Result<State, AlgoError> {
    let h = config.cost.target_height_m;
    let clearance = config.reset.clearance_m.min(h * 0.999);
    for k in 0..50 {
        if let Some(p) = scene.free_position(x + k as f64, h, clearance) {
            let v = match command {
                Some(c) => Vector3::new(c.x, c.y, 0.0),
                None => config.cost.target_velocity(scene, &p),
            };
            return Ok(cruise_state(&p, &v));
        }
    }
    Err(AlgoError::component(
        "plato-quadrotor",
        NoFreePosition {
            x_m: x,
            height_m: h,
            clearance_m: clearance,
        },
    ))
}

/// The world could not provide a collision-free start or reset position
/// (the source of the [`AlgoError::Component`] a start or respawn returns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoFreePosition {
    /// Along-track coordinate that was searched from, in metres.
    pub x_m: f64,
    /// Requested height, in metres.
    pub height_m: f64,
    /// Requested clearance, in metres.
    pub clearance_m: f64,
}

impl std::fmt::Display for NoFreePosition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "no free position found near x = {} m (height {} m, clearance {} m)",
            self.x_m, self.height_m, self.clearance_m
        )
    }
}

impl std::error::Error for NoFreePosition {}

/// User velocity command state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CommandState {
    pub(crate) value: Vector2<f64>,
    held_s: f64,
}

impl CommandState {
    pub(crate) fn sample(c: &CommandConfig, rng: &mut ChaCha8Rng) -> Self {
        let f = if c.forward_max_m_s > c.forward_min_m_s {
            rng.random_range(c.forward_min_m_s..=c.forward_max_m_s)
        } else {
            c.forward_min_m_s
        };
        let s = if c.sideways_max_m_s > 0.0 {
            rng.random_range(-c.sideways_max_m_s..=c.sideways_max_m_s)
        } else {
            0.0
        };
        CommandState {
            value: Vector2::new(f, s),
            held_s: 0.0,
        }
    }

    /// Advances by `dt` at velocity `v`; resamples when reached or held too long.
    pub(crate) fn update(
        &mut self,
        c: &CommandConfig,
        v: &Vector3<f64>,
        dt: f64,
        rng: &mut ChaCha8Rng,
    ) {
        self.held_s += dt;
        let err = (Vector2::new(v.x, v.y) - self.value).norm();
        if err < c.reached_tolerance_m_s || self.held_s >= c.max_hold_s {
            *self = CommandState::sample(c, rng);
        }
    }
}
