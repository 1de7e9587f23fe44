//! Observations: proprioception, a sensor reading and an optional command
//! in one vector ([`ObservationBuilder`]).

use nalgebra::{UnitQuaternion, Vector3};
use rand::RngCore;
use serde::{Deserialize, Serialize};

use crate::error::{WorldError, check_non_negative};
use crate::scene::{Geometry, RayHit, SignedDistance};
use crate::sensors::{Sensor, gaussian};

/// Kinematic state of the vehicle given to [`ObservationBuilder::build`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Position, world frame (m).
    pub position: Vector3<f64>,
    /// Orientation: rotates body vectors into the world frame.
    pub orientation: UnitQuaternion<f64>,
    /// Linear velocity, world frame (m/s).
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity, body frame (rad/s).
    pub angular_velocity: Vector3<f64>,
}

/// Standard deviations of Gaussian noise on the proprioceptive part of the
/// observation (defaults 0: the paper does not give levels).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ProprioceptiveNoise {
    /// On each quaternion component (unitless).
    pub orientation: f64,
    /// On each body-frame linear velocity component (m/s).
    pub linear_velocity: f64,
    /// On each body-frame angular velocity component (rad/s).
    pub angular_velocity: f64,
}

/// Number of proprioceptive values at the start of an observation.
pub const PROPRIOCEPTIVE_DIM: usize = 10;

/// Writes observations
/// `[qw, qx, qy, qz, v_body (3), w_body (3), sensor (dim), command (k)]`.
///
/// - Orientation quaternion in (w, x, y, z) order, sign chosen so that
///   `qw >= 0` (q and -q are the same rotation; the learner sees one).
/// - Linear velocity is given in the world frame and written rotated into
///   the body frame: `v_body = R^T v_world` (m/s).
/// - Angular velocity is given and written in the body frame (rad/s).
/// - Sensor values as documented by the sensor.
/// - Optional command (e.g. a commanded velocity), copied as given.
///
/// Dimensions: 40 for the default laser, 110 for the default camera, plus
/// the command dimension.
///
/// The sensor's readings are checked against the geometry's coverage (see
/// [`Sensor::sense`]): a reading whose rays would leave a streamed world's
/// window is an error, not an observation with obstacles missing, unless
/// [`ObservationBuilder::ignore_coverage`] was called.
#[derive(Debug, Clone)]
pub struct ObservationBuilder<S> {
    sensor: S,
    command_dim: usize,
    noise: ProprioceptiveNoise,
    ignore_coverage: bool,
}

impl<S: Sensor> ObservationBuilder<S> {
    /// Observations with `sensor` and no command.
    pub fn new(sensor: S) -> Self {
        Self {
            sensor,
            command_dim: 0,
            noise: ProprioceptiveNoise::default(),
            ignore_coverage: false,
        }
    }

    /// Reads the sensor without the coverage check: rays that leave the
    /// geometry's coverage ([`Geometry::coverage`], a streamed world's
    /// window) then silently miss the obstacles beyond it, exactly as
    /// before the check existed (the readings are otherwise bit-identical).
    /// Only for reproducing runs recorded that way; prefer a window that
    /// covers the sensor
    /// ([`StreamingConfig::check_sensor_range`](crate::StreamingConfig::check_sensor_range)).
    pub fn ignore_coverage(mut self) -> Self {
        self.ignore_coverage = true;
        self
    }

    /// Whether [`ObservationBuilder::ignore_coverage`] was called.
    pub fn ignores_coverage(&self) -> bool {
        self.ignore_coverage
    }

    /// Appends a command of `dim` values to every observation.
    pub fn with_command(mut self, dim: usize) -> Self {
        self.command_dim = dim;
        self
    }

    /// Sets the proprioceptive noise; sigmas must be finite and >= 0.
    pub fn with_noise(mut self, noise: ProprioceptiveNoise) -> Result<Self, WorldError> {
        check_non_negative(
            "ProprioceptiveNoise::orientation",
            noise.orientation,
            "[0, inf)",
        )?;
        check_non_negative(
            "ProprioceptiveNoise::linear_velocity",
            noise.linear_velocity,
            "[0, inf) m/s",
        )?;
        check_non_negative(
            "ProprioceptiveNoise::angular_velocity",
            noise.angular_velocity,
            "[0, inf) rad/s",
        )?;
        self.noise = noise;
        Ok(self)
    }

    /// The sensor.
    pub fn sensor(&self) -> &S {
        &self.sensor
    }

    /// Command dimension.
    pub fn command_dim(&self) -> usize {
        self.command_dim
    }

    /// Total observation length: 10 + sensor dim + command dim.
    pub fn dim(&self) -> usize {
        PROPRIOCEPTIVE_DIM + self.sensor.dim() + self.command_dim
    }

    /// Writes one observation of `geometry` (any [`Geometry`]; a `&dyn
    /// Scene` coerces to it) into `out` (length [`Self::dim`]). `command`
    /// must have length [`Self::command_dim`]. Does not allocate.
    ///
    /// # Errors
    /// [`WorldError::LengthMismatch`] for a wrong `out` or `command` length
    /// (checked first, nothing written); the sensor's errors
    /// ([`Sensor::sense`]: [`WorldError::BeyondCoverage`] when its rays
    /// leave the geometry's coverage from this pose, unless
    /// [`ObservationBuilder::ignore_coverage`]).
    pub fn build(
        &self,
        geometry: &dyn Geometry,
        state: &Kinematics,
        command: &[f64],
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError> {
        if out.len() != self.dim() {
            return Err(WorldError::LengthMismatch {
                what: "observation",
                got: out.len(),
                expected: self.dim(),
            });
        }
        if command.len() != self.command_dim {
            return Err(WorldError::LengthMismatch {
                what: "command",
                got: command.len(),
                expected: self.command_dim,
            });
        }
        let q = state.orientation.quaternion();
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        let qv = [s * q.w, s * q.i, s * q.j, s * q.k];
        for i in 0..4 {
            out[i] = qv[i] + gaussian(rng, self.noise.orientation);
        }
        let vb = state
            .orientation
            .inverse_transform_vector(&state.linear_velocity);
        for i in 0..3 {
            out[4 + i] = vb[i] + gaussian(rng, self.noise.linear_velocity);
            out[7 + i] = state.angular_velocity[i] + gaussian(rng, self.noise.angular_velocity);
        }
        let n = self.sensor.dim();
        let unchecked = AllOfSpace(geometry);
        let geometry: &dyn Geometry = if self.ignore_coverage {
            &unchecked
        } else {
            geometry
        };
        self.sensor.sense(
            geometry,
            &state.position,
            &state.orientation,
            rng,
            &mut out[PROPRIOCEPTIVE_DIM..PROPRIOCEPTIVE_DIM + n],
        )?;
        out[PROPRIOCEPTIVE_DIM + n..].copy_from_slice(command);
        Ok(())
    }
}

/// A geometry claiming all of space as its coverage: the queries of the
/// wrapped geometry, unchanged, without its coverage limit
/// ([`ObservationBuilder::ignore_coverage`]).
struct AllOfSpace<'a>(&'a dyn Geometry);

impl Geometry for AllOfSpace<'_> {
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        self.0.signed_distance(centre, radius)
    }

    fn cast_ray(
        &self,
        origin: &Vector3<f64>,
        direction: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<RayHit> {
        self.0.cast_ray(origin, direction, max_distance)
    }

    fn cast_rays(
        &self,
        origin: &Vector3<f64>,
        directions: &[Vector3<f64>],
        max_distance: f64,
        out: &mut [Option<RayHit>],
    ) {
        self.0.cast_rays(origin, directions, max_distance, out)
    }

    fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        self.0.collides(centre, radius)
    }
}
