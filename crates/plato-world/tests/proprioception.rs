//! The proprioceptive part of an observation: the builder writes exactly
//! `Proprioception::values`, and `Proprioception::jacobian` matches central
//! finite differences in the body rotation vector, the world velocity and
//! the body angular velocity.

use nalgebra::{UnitQuaternion, Vector3};
use plato_world::{
    Kinematics, Laser, LaserConfig, ObservationBuilder, ObstacleIndex, Proprioception,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::strategies::unit_vector;

/// `state` moved by `h` along tangent direction `k` (see
/// `Proprioception`): `q ⊗ exp(dθ)`, `v + dv`, `ω + dω`.
fn perturbed(state: &Kinematics, k: usize, h: f64) -> Kinematics {
    let mut d = [0.0; Proprioception::TANGENT_DIM];
    d[k] = h;
    let r = Proprioception::D_ROTATION;
    let v = Proprioception::D_LINEAR_VELOCITY;
    let w = Proprioception::D_ANGULAR_VELOCITY;
    let vec = |i: usize| Vector3::new(d[i], d[i + 1], d[i + 2]);
    Kinematics {
        position: state.position,
        orientation: state.orientation * UnitQuaternion::from_scaled_axis(vec(r)),
        linear_velocity: state.linear_velocity + vec(v),
        angular_velocity: state.angular_velocity + vec(w),
    }
}

fn kinematics() -> impl Strategy<Value = Kinematics> {
    (
        unit_vector(),
        // Away from qw = 0, where the sign convention flips q.
        0.0f64..2.5,
        prop::array::uniform3(-5.0f64..5.0),
        prop::array::uniform3(-3.0f64..3.0),
    )
        .prop_map(|(axis, angle, v, w)| Kinematics {
            position: Vector3::new(1.0, 2.0, 1.5),
            orientation: UnitQuaternion::from_scaled_axis(axis * angle),
            linear_velocity: Vector3::from(v),
            angular_velocity: Vector3::from(w),
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_jacobian_matches_finite_differences(state in kinematics()) {
        let j = Proprioception::jacobian(&state);
        let h = 1e-6;
        for k in 0..Proprioception::TANGENT_DIM {
            let plus = Proprioception::values(&perturbed(&state, k, h));
            let minus = Proprioception::values(&perturbed(&state, k, -h));
            for r in 0..Proprioception::DIM {
                let fd = (plus[r] - minus[r]) / (2.0 * h);
                prop_assert!(
                    (fd - j[(r, k)]).abs() < 1e-6,
                    "d value[{}] / d tangent[{}]: {} vs {}", r, k, j[(r, k)], fd
                );
            }
        }
    }

    #[test]
    fn the_builder_writes_the_proprioceptive_values_first(state in kinematics()) {
        let obs = ObservationBuilder::new(Laser::new(LaserConfig::default()).unwrap());
        let empty = ObstacleIndex::default();
        let mut out = vec![0.0; obs.dim()];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        obs.build(&empty, &state, &[], &mut rng, &mut out).unwrap();
        let values = Proprioception::values(&state);
        prop_assert_eq!(&out[..Proprioception::DIM], values.as_slice());
    }
}

/// The layout: unit quaternion with `qw >= 0`, then `R^T v` and `ω`.
#[test]
fn the_layout_is_orientation_then_body_velocities() {
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let flipped = UnitQuaternion::new_unchecked(-q.into_inner());
    let state = Kinematics {
        position: Vector3::zeros(),
        orientation: flipped,
        linear_velocity: Vector3::new(0.0, 2.0, 0.0),
        angular_velocity: Vector3::new(0.1, 0.2, 0.3),
    };
    let v = Proprioception::values(&state);
    let o = Proprioception::ORIENTATION;
    assert!(v[o] > 0.0);
    assert!((v[o] - q.w).abs() < 1e-15 && (v[o + 3] - q.k).abs() < 1e-15);
    // Yawed 90° left, flying along world +y is flying forward.
    let l = Proprioception::LINEAR_VELOCITY;
    assert!((v[l] - 2.0).abs() < 1e-12 && v[l + 1].abs() < 1e-12 && v[l + 2].abs() < 1e-12);
    let a = Proprioception::ANGULAR_VELOCITY;
    assert_eq!(&v[a..a + 3], &[0.1, 0.2, 0.3]);
    assert_eq!(Proprioception::DIM, 10);
    assert_eq!(Proprioception::TANGENT_DIM, 9);
}
