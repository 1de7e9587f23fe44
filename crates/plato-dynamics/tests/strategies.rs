//! Proptest strategies shared by the test modules.

use nalgebra::{Quaternion, UnitQuaternion, Vector1, Vector2, Vector3, Vector4};
use plato_dynamics::quadrotor::{Control, State, state_from_parts};
use proptest::prelude::*;

/// A vector with each component in `[-a, a]`.
pub fn cube3(a: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-a..=a, -a..=a, -a..=a).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A vector of norm at most `r` (direction from a cube, magnitude uniform).
pub fn ball3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (cube3(1.0), 0.0..=r).prop_map(|(d, m)| {
        let n = d.norm();
        if n < 1e-6 {
            Vector3::zeros()
        } else {
            d * (m / n)
        }
    })
}

/// Any unit quaternion (upside-down and both signs included).
pub fn unit_quaternion() -> impl Strategy<Value = UnitQuaternion<f64>> {
    (-1.0..=1.0f64, -1.0..=1.0f64, -1.0..=1.0f64, -1.0..=1.0f64)
        .prop_map(|(w, x, y, z)| Vector4::new(w, x, y, z))
        .prop_filter("quaternion too short to normalise", |q| q.norm() > 0.1)
        .prop_map(|q| UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])))
}

/// A quadrotor state in the flight envelope: |p_i| <= 10 m, any attitude,
/// |v| <= 8 m/s, |ω| <= 6 rad/s.
pub fn flight_state() -> impl Strategy<Value = State> {
    (cube3(10.0), unit_quaternion(), ball3(8.0), ball3(6.0))
        .prop_map(|(p, q, v, w)| state_from_parts(&p, &q, &v, &w))
}

/// Motor speeds in [50, 838] rad/s.
pub fn motors() -> impl Strategy<Value = Control> {
    (
        50.0..=838.0f64,
        50.0..=838.0f64,
        50.0..=838.0f64,
        50.0..=838.0f64,
    )
        .prop_map(|(a, b, c, d)| Control::new(a, b, c, d))
}

/// A quadrotor tangent vector with |dθ| < 3 rad and other blocks in [-5, 5].
pub fn quad_tangent() -> impl Strategy<Value = nalgebra::SVector<f64, 12>> {
    (cube3(5.0), ball3(3.0), cube3(5.0), cube3(5.0)).prop_map(|(a, b, c, d)| {
        let mut t = nalgebra::SVector::<f64, 12>::zeros();
        t.fixed_rows_mut::<3>(0).copy_from(&a);
        t.fixed_rows_mut::<3>(3).copy_from(&b);
        t.fixed_rows_mut::<3>(6).copy_from(&c);
        t.fixed_rows_mut::<3>(9).copy_from(&d);
        t
    })
}

/// A pendulum state: any angle in [-2π, 2π], rate within ±10 rad/s.
pub fn pendulum_state() -> impl Strategy<Value = Vector2<f64>> {
    (
        -2.0 * std::f64::consts::PI..=2.0 * std::f64::consts::PI,
        -10.0..=10.0f64,
    )
        .prop_map(|(a, b)| Vector2::new(a, b))
}

/// A pendulum torque inside the default box (±3 N m).
pub fn pendulum_torque() -> impl Strategy<Value = Vector1<f64>> {
    (-3.0..=3.0f64).prop_map(Vector1::new)
}

/// Any finite f64, including huge magnitudes.
pub fn any_finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..=1e3f64,
        proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
    ]
}

/// A cart-pole state: cart within ±5 m, any pole angle in [-2π, 2π], rates
/// within ±5 m/s and ±10 rad/s.
pub fn cartpole_state() -> impl Strategy<Value = nalgebra::Vector4<f64>> {
    (
        -5.0..=5.0f64,
        -2.0 * std::f64::consts::PI..=2.0 * std::f64::consts::PI,
        -5.0..=5.0f64,
        -10.0..=10.0f64,
    )
        .prop_map(|(a, b, c, d)| nalgebra::Vector4::new(a, b, c, d))
}

/// A cart-pole force inside the default box (±10 N).
pub fn cartpole_force() -> impl Strategy<Value = Vector1<f64>> {
    (-10.0..=10.0f64).prop_map(Vector1::new)
}
