//! The learner's observation: sensor-based (the paper) or full state with
//! an oracle local distance map.

use nalgebra::{SMatrix, SVector, Vector3};
use plato_dynamics::quadrotor::{self, index};
use plato_world::{
    AnySensor, Kinematics, ObservationBuilder, Proprioception, ProprioceptiveNoise, Scene, gaussian,
};
use rand::RngCore;

use crate::config::{FullStateLayout, LocalMapConfig, MapFrame, ObservationKind};
use plato_algos::AlgoError;

/// Number of values of the default full-state part (before the map):
/// height, lateral offset, quaternion (4), world velocity (3), body angular
/// velocity (3); see [`FullStateLayout::dim`] for the others.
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
            Kind::FullState(m) => m.state.dim() + m.cells * m.cells + self.command_dim,
        }
    }

    /// Number of leading values that are a known function of the state
    /// (orientation, velocities; and for the full state also height and
    /// lateral offset) — the part [`QuadrotorObservation::state_jacobian`] differentiates.
    pub fn proprioceptive_dim(&self) -> usize {
        match &self.kind {
            Kind::Sensor(_) => Proprioception::DIM,
            Kind::FullState(m) => m.state.dim(),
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
                let p = k.position;
                let lead = self.full_state(scene, &k, m.state, rng, out);
                let cells = m.cells * m.cells;
                local_map(scene, &p, &k.orientation, m, &mut out[lead..lead + cells]);
                out[lead + cells..].copy_from_slice(command);
                Ok(())
            }
        }
    }

    /// Writes the state part of the full-state observation (with noise
    /// on the orientation and velocities) and returns its length.
    fn full_state(
        &self,
        scene: &dyn Scene,
        k: &Kinematics,
        layout: FullStateLayout,
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> usize {
        let n = &self.noise;
        let p = k.position;
        let at = match layout {
            FullStateLayout::TrackRelative => {
                out[0] = p.z;
                out[1] = p.y - scene.track_point(p.x).y;
                2
            }
            FullStateLayout::Raw => {
                out[..3].copy_from_slice(p.as_slice());
                3
            }
        };
        let q = &Proprioception::values(k)[Proprioception::ORIENTATION..][..4];
        for (i, c) in q.iter().enumerate() {
            out[at + i] = c + gaussian(rng, n.orientation);
        }
        for i in 0..3 {
            out[at + 4 + i] = k.linear_velocity[i] + gaussian(rng, n.linear_velocity);
            out[at + 7 + i] = k.angular_velocity[i] + gaussian(rng, n.angular_velocity);
        }
        at + 10
    }

    /// Jacobian `∂o/∂dx` of the state-determined leading part of the
    /// observation (its first [`proprioceptive_dim`](Self::proprioceptive_dim)
    /// rows; the remaining rows are zero) at `x`, for the tangent
    /// `[dp, dθ (body), dv, dω]`, without noise. Sensor values (ranges,
    /// pixels, map) are not differentiated. Used to linearise the learner
    /// for MPC-GPS. The orientation and velocity blocks are plato-world's
    /// [`Proprioception::jacobian`], its columns mapped to the quadrotor's
    /// tangent indices.
    pub fn state_jacobian(&self, x: &SVector<f64, 13>) -> SMatrix<f64, 13, 12> {
        // Rows laid out as the observation's leading part; unused rows zero.
        let mut j = SMatrix::<f64, 13, 12>::zeros();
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
            Kind::FullState(m) => {
                // Height and lateral offset, or the position: the leading rows.
                let at = match m.state {
                    FullStateLayout::TrackRelative => {
                        j[(0, index::TANGENT_POSITION + 2)] = 1.0;
                        j[(1, index::TANGENT_POSITION + 1)] = 1.0;
                        2
                    }
                    FullStateLayout::Raw => {
                        j.fixed_view_mut::<3, 3>(0, index::TANGENT_POSITION)
                            .copy_from(&nalgebra::Matrix3::identity());
                        3
                    }
                };
                j.fixed_view_mut::<4, 3>(at, index::TANGENT_ROTATION)
                    .copy_from(&pj.fixed_view::<4, 3>(
                        Proprioception::ORIENTATION,
                        Proprioception::D_ROTATION,
                    ));
                j.fixed_view_mut::<3, 3>(at + 4, index::TANGENT_VELOCITY)
                    .copy_from(&nalgebra::Matrix3::identity());
                j.fixed_view_mut::<3, 3>(at + 7, index::TANGENT_ANGULAR_VELOCITY)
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
    let yaw = match m.frame {
        MapFrame::Heading => fwd.y.atan2(fwd.x),
        MapFrame::World => 0.0,
    };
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
