//! The proprioceptive part of an observation, defined once: its layout
//! (orientation 4, body linear velocity 3, body angular velocity 3), its
//! values and its Jacobian.

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};
use rand::RngCore;
use serde::{Deserialize, Serialize};

use crate::sensors::gaussian;

/// Kinematic state of the vehicle given to
/// [`ObservationBuilder::build`](crate::ObservationBuilder::build).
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

/// The proprioceptive values at the start of every sensor observation:
/// `[qw, qx, qy, qz, v_body (3), w_body (3)]`, and their Jacobian.
///
/// - Orientation quaternion in (w, x, y, z) order, sign chosen so that
///   `qw >= 0` (q and -q are the same rotation; the learner sees one).
/// - Linear velocity given in the world frame, written rotated into the
///   body frame: `v_body = R^T v_world` (m/s).
/// - Angular velocity given and written in the body frame (rad/s).
///
/// The Jacobian ([`Proprioception::jacobian`]) is taken with respect to
/// the tangent `[dθ, dv, dω]` (9 columns): `dθ` the body rotation vector
/// (the orientation becomes `q ⊗ exp(dθ)`, rad), `dv` the world linear
/// velocity (m/s) and `dω` the body angular velocity (rad/s). A vehicle
/// with another state layout maps these columns into its own tangent.
#[derive(Debug, Clone, Copy)]
pub struct Proprioception;

impl Proprioception {
    /// Number of proprioceptive values (rows).
    pub const DIM: usize = 10;
    /// First row of the orientation quaternion `(qw, qx, qy, qz)`.
    pub const ORIENTATION: usize = 0;
    /// First row of the body-frame linear velocity (3 values, m/s).
    pub const LINEAR_VELOCITY: usize = 4;
    /// First row of the body-frame angular velocity (3 values, rad/s).
    pub const ANGULAR_VELOCITY: usize = 7;
    /// Number of tangent directions (columns of the Jacobian).
    pub const TANGENT_DIM: usize = 9;
    /// First column of the body rotation vector `dθ` (rad).
    pub const D_ROTATION: usize = 0;
    /// First column of the world linear velocity `dv` (m/s).
    pub const D_LINEAR_VELOCITY: usize = 3;
    /// First column of the body angular velocity `dω` (rad/s).
    pub const D_ANGULAR_VELOCITY: usize = 6;

    /// The noise-free proprioceptive values of `state`.
    pub fn values(state: &Kinematics) -> [f64; Self::DIM] {
        let q = state.orientation.quaternion();
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        let vb = state
            .orientation
            .inverse_transform_vector(&state.linear_velocity);
        let w = state.angular_velocity;
        [
            s * q.w,
            s * q.i,
            s * q.j,
            s * q.k,
            vb.x,
            vb.y,
            vb.z,
            w.x,
            w.y,
            w.z,
        ]
    }

    /// `∂ values / ∂ [dθ, dv, dω]` at `state` (see the type's docs for
    /// the tangent); the position does not enter.
    pub fn jacobian(state: &Kinematics) -> SMatrix<f64, { Self::DIM }, { Self::TANGENT_DIM }> {
        let mut j = SMatrix::<f64, { Self::DIM }, { Self::TANGENT_DIM }>::zeros();
        let q = state.orientation;
        let qq = q.quaternion();
        let s = if qq.w < 0.0 { -1.0 } else { 1.0 };
        let (w, a, b, c) = (s * qq.w, s * qq.i, s * qq.j, s * qq.k);
        // d(q ⊗ exp(dθ))/d dθ = ½ [−v ; w I + [v]×] for q = (w, v).
        let dq = SMatrix::<f64, 4, 3>::new(
            -a, -b, -c, //
            w, -c, b, //
            c, w, -a, //
            -b, a, w,
        ) * 0.5;
        j.fixed_view_mut::<4, 3>(Self::ORIENTATION, Self::D_ROTATION)
            .copy_from(&dq);
        let rt = q.inverse().to_rotation_matrix().into_inner();
        let vb = rt * state.linear_velocity;
        // v_b(θ ⊕ dθ) = exp(−dθ) v_b ⇒ ∂v_b/∂dθ = [v_b]×.
        j.fixed_view_mut::<3, 3>(Self::LINEAR_VELOCITY, Self::D_ROTATION)
            .copy_from(&skew(&vb));
        j.fixed_view_mut::<3, 3>(Self::LINEAR_VELOCITY, Self::D_LINEAR_VELOCITY)
            .copy_from(&rt);
        j.fixed_view_mut::<3, 3>(Self::ANGULAR_VELOCITY, Self::D_ANGULAR_VELOCITY)
            .copy_from(&Matrix3::identity());
        j
    }

    /// Writes the values of `state` with `noise` into `out` (draws in row
    /// order for the orientation, then alternating linear / angular
    /// velocity per axis; none for a zero sigma).
    pub(crate) fn write_noisy(
        state: &Kinematics,
        noise: &ProprioceptiveNoise,
        rng: &mut dyn RngCore,
        out: &mut [f64; Self::DIM],
    ) {
        let v = Self::values(state);
        for i in 0..4 {
            out[Self::ORIENTATION + i] =
                v[Self::ORIENTATION + i] + gaussian(rng, noise.orientation);
        }
        for i in 0..3 {
            let (l, a) = (Self::LINEAR_VELOCITY + i, Self::ANGULAR_VELOCITY + i);
            out[l] = v[l] + gaussian(rng, noise.linear_velocity);
            out[a] = v[a] + gaussian(rng, noise.angular_velocity);
        }
    }
}

/// The cross-product matrix `[v]×` (`[v]× u = v × u`).
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(
        0.0, -v.z, v.y, //
        v.z, 0.0, -v.x, //
        -v.y, v.x, 0.0,
    )
}
