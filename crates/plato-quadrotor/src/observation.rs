//! The learner's observation: sensor-based (the paper) or full state with
//! an oracle local distance map.

use nalgebra::{SMatrix, SVector, Vector3};
use plato_dynamics::quadrotor::{self, index};
use plato_world::{
    AnySensor, Kinematics, ObservationBuilder, Proprioception, ProprioceptiveNoise, Scene, gaussian,
};
use rand::RngCore;

use crate::config::{LocalMapConfig, ObservationKind};
use plato_algos::AlgoError;

/// Number of values of the full-state part (before the map):
/// height, lateral offset, quaternion (4), world velocity (3), body angular velocity (3).
pub const FULL_STATE_DIM: usize = 12;

/// Builds observation vectors for one [`ObservationKind`].
#[derive(Debug, Clone)]
pub struct QuadrotorObservation {
    kind: Kind,
    command_dim: usize,
    noise: ProprioceptiveNoise,
}

#[derive(Debug, Clone)]
enum Kind {
    Sensor(ObservationBuilder<AnySensor>),
    FullState(LocalMapConfig),
}

impl QuadrotorObservation {
    /// An observer for `kind` with `command_dim` command values appended and
    /// the given proprioceptive noise (the sensor's own noise is part of its
    /// configuration).
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] for an invalid sensor, map or noise.
    pub fn new(
        kind: &ObservationKind,
        command_dim: usize,
        noise: ProprioceptiveNoise,
    ) -> Result<Self, AlgoError> {
        let kind = match kind {
            ObservationKind::Sensor(s) => {
                let sensor = s.build().map_err(|e| {
                    AlgoError::rejected("ObservationKind::Sensor", e, "a valid SensorConfig")
                })?;
                Kind::Sensor(
                    ObservationBuilder::new(sensor)
                        .with_command(command_dim)
                        .with_noise(noise)
                        .map_err(|e| {
                            AlgoError::rejected("NoiseConfig::proprioceptive", e, "sigmas >= 0")
                        })?,
                )
            }
            ObservationKind::FullState(m) => {
                m.validate()?;
                Kind::FullState(*m)
            }
        };
        Ok(Self {
            kind,
            command_dim,
            noise,
        })
    }

    /// Observation length.
    pub fn dim(&self) -> usize {
        match &self.kind {
            Kind::Sensor(b) => b.dim(),
            Kind::FullState(m) => FULL_STATE_DIM + m.cells * m.cells + self.command_dim,
        }
    }

    /// Number of leading values that are a known function of the state
    /// (orientation, velocities; and for the full state also height and
    /// lateral offset) — the part [`QuadrotorObservation::state_jacobian`] differentiates.
    pub fn proprioceptive_dim(&self) -> usize {
        match &self.kind {
            Kind::Sensor(_) => Proprioception::DIM,
            Kind::FullState(_) => FULL_STATE_DIM,
        }
    }

    /// Writes the observation of state `x` in `scene` into `out` (length
    /// [`dim`](Self::dim)), with noise from `rng`. Does not allocate.
    ///
    /// # Errors
    /// [`AlgoError::Component`] on a length mismatch.
    pub fn build(
        &self,
        scene: &dyn Scene,
        x: &SVector<f64, 13>,
        command: &[f64],
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), AlgoError> {
        let k = kinematics(x);
        match &self.kind {
            Kind::Sensor(b) => b
                .build(scene, &k, command, rng, out)
                .map_err(|e| AlgoError::component("plato-world", e)),
            Kind::FullState(m) => {
                if out.len() != self.dim() || command.len() != self.command_dim {
                    return Err(AlgoError::component_message(
                        "observation",
                        format!(
                            "length mismatch: out {} (expected {}), command {} (expected {})",
                            out.len(),
                            self.dim(),
                            command.len(),
                            self.command_dim
                        ),
                    ));
                }
                let n = &self.noise;
                let p = k.position;
                let track = scene.track_point(p.x);
                out[0] = p.z;
                out[1] = p.y - track.y;
                let q = &Proprioception::values(&k)[Proprioception::ORIENTATION..][..4];
                for (i, c) in q.iter().enumerate() {
                    out[2 + i] = c + gaussian(rng, n.orientation);
                }
                for i in 0..3 {
                    out[6 + i] = k.linear_velocity[i] + gaussian(rng, n.linear_velocity);
                    out[9 + i] = k.angular_velocity[i] + gaussian(rng, n.angular_velocity);
                }
                let cells = m.cells * m.cells;
                local_map(
                    scene,
                    &p,
                    &k.orientation,
                    m,
                    &mut out[FULL_STATE_DIM..FULL_STATE_DIM + cells],
                );
                out[FULL_STATE_DIM + cells..].copy_from_slice(command);
                Ok(())
            }
        }
    }

    /// Jacobian `∂o/∂dx` of the state-determined leading part of the
    /// observation (its first [`proprioceptive_dim`](Self::proprioceptive_dim)
    /// rows; the remaining rows are zero) at `x`, for the tangent
    /// `[dp, dθ (body), dv, dω]`, without noise. Sensor values (ranges,
    /// pixels, map) are not differentiated. Used to linearise the learner
    /// for MPC-GPS. The orientation and velocity blocks are plato-world's
    /// [`Proprioception::jacobian`], its columns mapped to the quadrotor's
    /// tangent indices.
    pub fn state_jacobian(&self, x: &SVector<f64, 13>) -> SMatrix<f64, 12, 12> {
        // Rows laid out as the observation's leading part; unused rows zero.
        let mut j = SMatrix::<f64, 12, 12>::zeros();
        let pj = Proprioception::jacobian(&kinematics(x));
        let columns = [
            (Proprioception::D_ROTATION, index::TANGENT_ROTATION),
            (Proprioception::D_LINEAR_VELOCITY, index::TANGENT_VELOCITY),
            (
                Proprioception::D_ANGULAR_VELOCITY,
                index::TANGENT_ANGULAR_VELOCITY,
            ),
        ];
        match &self.kind {
            Kind::Sensor(_) => {
                for (from, to) in columns {
                    j.fixed_view_mut::<{ Proprioception::DIM }, 3>(0, to)
                        .copy_from(&pj.fixed_view::<{ Proprioception::DIM }, 3>(0, from));
                }
            }
            Kind::FullState(_) => {
                let tr = index::TANGENT_ROTATION;
                j[(0, 2)] = 1.0;
                j[(1, 1)] = 1.0;
                j.fixed_view_mut::<4, 3>(2, tr).copy_from(
                    &pj.fixed_view::<4, 3>(Proprioception::ORIENTATION, Proprioception::D_ROTATION),
                );
                j.fixed_view_mut::<3, 3>(6, index::TANGENT_VELOCITY)
                    .copy_from(&nalgebra::Matrix3::identity());
                j.fixed_view_mut::<3, 3>(9, index::TANGENT_ANGULAR_VELOCITY)
                    .copy_from(&nalgebra::Matrix3::identity());
            }
        }
        j
    }
}

/// The kinematics plato-world reads from the quadrotor state `x`.
fn kinematics(x: &SVector<f64, 13>) -> Kinematics {
    Kinematics {
        position: quadrotor::position(x),
        orientation: quadrotor::orientation(x),
        linear_velocity: quadrotor::velocity(x),
        angular_velocity: quadrotor::angular_velocity(x),
    }
}

/// Writes the oracle local distance map (see [`LocalMapConfig`]).
fn local_map(
    scene: &dyn Scene,
    p: &Vector3<f64>,
    orientation: &nalgebra::UnitQuaternion<f64>,
    m: &LocalMapConfig,
    out: &mut [f64],
) {
    let fwd = orientation * Vector3::x();
    let yaw = fwd.y.atan2(fwd.x);
    let (sy, cy) = yaw.sin_cos();
    let half = (m.cells / 2) as f64;
    // An obstacle whose bounding box is farther than the clip distance from
    // a cell cannot change that cell's (clipped) value.
    let reach = m.clip_m;
    let obstacles = scene.obstacles();
    for r in 0..m.cells {
        for c in 0..m.cells {
            let along = (r as f64 - half) * m.spacing_m;
            let left = (half - c as f64) * m.spacing_m;
            let point = Vector3::new(
                p.x + cy * along - sy * left,
                p.y + sy * along + cy * left,
                p.z,
            );
            let mut d = m.clip_m;
            for o in obstacles {
                let (lo, hi) = o.aabb();
                if point.x < lo[0] - reach
                    || point.x > hi[0] + reach
                    || point.y < lo[1] - reach
                    || point.y > hi[1] + reach
                {
                    continue;
                }
                let (sd, _) = o.signed_distance(&point);
                if sd < d {
                    d = sd;
                }
            }
            out[r * m.cells + c] = if d.is_finite() {
                d.clamp(-m.clip_m, m.clip_m)
            } else {
                m.clip_m
            };
        }
    }
}
