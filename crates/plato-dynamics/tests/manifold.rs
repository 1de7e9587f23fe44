//! `integrate` / `difference` (the retraction and its inverse).

use crate::strategies::{flight_state, pendulum_state, quad_tangent};
use nalgebra::{UnitQuaternion, Vector3};
use plato_dynamics::quadrotor::{Tangent, orientation, state_at_rest};
use plato_dynamics::{Dynamics, Pendulum, PendulumParams, Quadrotor};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn difference_inverts_integrate(x in flight_state(), dx in quad_tangent()) {
        let quad = Quadrotor::hummingbird();
        let back = quad.difference(&x, &quad.integrate(&x, &dx));
        prop_assert!((back - dx).amax() < 1e-9, "{dx} -> {back}");
    }

    #[test]
    fn integrate_inverts_difference(x0 in flight_state(), x1 in flight_state()) {
        let quad = Quadrotor::hummingbird();
        let y = quad.integrate(&x0, &quad.difference(&x0, &x1));
        // Same position and velocities; same rotation (q and -q are equal).
        for i in (0..3).chain(7..13) {
            prop_assert!((y[i] - x1[i]).abs() < 1e-9);
        }
        prop_assert!(orientation(&y).angle_to(&orientation(&x1)) < 1e-9);
    }

    #[test]
    fn difference_is_blind_to_quaternion_sign(x0 in flight_state(), x1 in flight_state()) {
        let quad = Quadrotor::hummingbird();
        let mut x1n = x1;
        for i in 3..7 {
            x1n[i] = -x1n[i];
        }
        prop_assert!((quad.difference(&x0, &x1) - quad.difference(&x0, &x1n)).amax() < 1e-12);
        prop_assert!(quad.difference(&x1, &x1).amax() < 1e-12);
    }

    #[test]
    fn integrate_keeps_quaternion_unit(x in flight_state(), dx in quad_tangent()) {
        let quad = Quadrotor::hummingbird();
        let y = quad.integrate(&x, &dx);
        prop_assert!((y.fixed_rows::<4>(3).norm() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn pendulum_round_trip(x0 in pendulum_state(), x1 in pendulum_state()) {
        let p = Pendulum::new(PendulumParams::default()).unwrap();
        let d = p.difference(&x0, &x1);
        prop_assert_eq!(p.integrate(&x0, &d), x0 + (x1 - x0));
        prop_assert!((p.difference(&x0, &p.integrate(&x0, &d)) - d).amax() < 1e-12);
    }
}

/// The rotation block is a body-frame rotation vector: rotating by `dθ` about
/// body z from a yawed attitude adds to the yaw, and about body x from a
/// 90° yaw is a rotation about world y.
#[test]
fn rotation_tangent_is_body_frame() {
    let quad = Quadrotor::hummingbird();
    let yaw90 = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let mut x = state_at_rest(&Vector3::zeros());
    x.fixed_rows_mut::<4>(3)
        .copy_from(&nalgebra::Vector4::new(yaw90.w, yaw90.i, yaw90.j, yaw90.k));
    let mut dx = Tangent::zeros();
    dx[3] = 0.1; // about body x
    let y = quad.integrate(&x, &dx);
    let expected = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.1) * yaw90;
    assert!(orientation(&y).angle_to(&expected) < 1e-12);
    // And difference recovers a body-frame vector.
    let d = quad.difference(&x, &y);
    assert!((d - dx).amax() < 1e-12);
}

proptest! {
    /// `state_from_parts` and the accessors agree, and the stored quaternion
    /// order is (w, x, y, z).
    #[test]
    fn state_parts_round_trip(p in crate::strategies::cube3(10.0), q in crate::strategies::unit_quaternion(),
                              v in crate::strategies::ball3(8.0), w in crate::strategies::ball3(6.0)) {
        use plato_dynamics::quadrotor::{angular_velocity, position, state_from_parts, velocity};
        let x = state_from_parts(&p, &q, &v, &w);
        prop_assert_eq!(position(&x), p);
        prop_assert_eq!(velocity(&x), v);
        prop_assert_eq!(angular_velocity(&x), w);
        prop_assert!(orientation(&x).angle_to(&q) < 1e-12);
        prop_assert_eq!((x[3], x[4], x[5], x[6]), (q.w, q.i, q.j, q.k));
    }
}

#[test]
fn orientation_of_a_zero_quaternion_is_the_identity() {
    let mut x = state_at_rest(&Vector3::zeros());
    x.fixed_rows_mut::<4>(3).fill(0.0);
    assert_eq!(orientation(&x), UnitQuaternion::identity());
}
