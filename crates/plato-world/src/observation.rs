//! Observations: proprioception, a sensor reading and an optional command
//! in one vector ([`ObservationBuilder`]).

use rand::RngCore;

use crate::error::{WorldError, check_non_negative};
use crate::proprioception::{Kinematics, Proprioception, ProprioceptiveNoise};
use crate::scene::Geometry;
use crate::sensors::Sensor;

/// Writes observations
/// `[qw, qx, qy, qz, v_body (3), w_body (3), sensor (dim), command (k)]`.
///
/// - The first [`Proprioception::DIM`] values are the vehicle's
///   [`Proprioception`] (orientation, body linear and angular velocity),
///   with [`ProprioceptiveNoise`].
/// - Sensor values as documented by the sensor.
/// - Optional command (e.g. a commanded velocity), copied as given.
///
/// Dimensions: 40 for the default laser, 110 for the default camera, plus
/// the command dimension.
///
/// The sensor's readings are checked against the geometry's coverage (see
/// [`Sensor::sense`]): a reading whose rays would leave a streamed world's
/// window is an error, not an observation with obstacles missing.
#[derive(Debug, Clone)]
pub struct ObservationBuilder<S> {
    sensor: S,
    command_dim: usize,
    noise: ProprioceptiveNoise,
}

impl<S: Sensor> ObservationBuilder<S> {
    /// Observations with `sensor` and no command.
    pub fn new(sensor: S) -> Self {
        Self {
            sensor,
            command_dim: 0,
            noise: ProprioceptiveNoise::default(),
        }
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

    /// Total observation length: [`Proprioception::DIM`] (10) plus the
    /// sensor and command dimensions.
    pub fn dim(&self) -> usize {
        Proprioception::DIM + self.sensor.dim() + self.command_dim
    }

    /// Writes one observation of `geometry` (any [`Geometry`]; a `&dyn
    /// Scene` coerces to it) into `out` (length [`Self::dim`]). `command`
    /// must have length [`Self::command_dim`]. Does not allocate.
    ///
    /// # Errors
    /// [`WorldError::LengthMismatch`] for a wrong `out` or `command` length
    /// (checked first, nothing written); the sensor's errors
    /// ([`Sensor::sense`]: [`WorldError::BeyondCoverage`] when its rays
    /// leave the geometry's coverage from this pose).
    pub fn build(
        &self,
        geometry: &dyn Geometry,
        state: &Kinematics,
        command: &[f64],
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError> {
        let mismatch = WorldError::LengthMismatch {
            what: "observation",
            got: out.len(),
            expected: self.dim(),
        };
        if out.len() != self.dim() {
            return Err(mismatch);
        }
        if command.len() != self.command_dim {
            return Err(WorldError::LengthMismatch {
                what: "command",
                got: command.len(),
                expected: self.command_dim,
            });
        }
        let Some((proprioception, rest)) = out.split_first_chunk_mut() else {
            return Err(mismatch);
        };
        Proprioception::write_noisy(state, &self.noise, rng, proprioception);
        let (reading, command_out) = rest.split_at_mut(self.sensor.dim());
        self.sensor
            .sense(geometry, &state.position, &state.orientation, rng, reading)?;
        command_out.copy_from_slice(command);
        Ok(())
    }
}
