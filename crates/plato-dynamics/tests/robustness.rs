//! Bad input gives errors or saturated, finite results, never NaN.

use crate::strategies::{any_finite, flight_state, motors};
use nalgebra::{SMatrix, Vector3};
use plato_dynamics::quadrotor::{
    ANGULAR_VELOCITY_LIMIT, Control, State, VELOCITY_LIMIT, orientation_wxyz, state_at_rest,
};
use plato_dynamics::{Dynamics, DynamicsError, Quadrotor, QuadrotorParams};
use proptest::prelude::*;

fn finite_state() -> impl Strategy<Value = State> {
    proptest::collection::vec(any_finite(), 13).prop_map(|v| State::from_column_slice(&v))
}

fn finite_control() -> impl Strategy<Value = Control> {
    proptest::collection::vec(any_finite(), 4).prop_map(|v| Control::from_column_slice(&v))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Any finite state (huge magnitudes, zero or denormal quaternions) and
    /// any finite controls, at the longest allowed control period: the step
    /// and its Jacobians are finite.
    #[test]
    fn finite_input_never_gives_nan(x in finite_state(), u in finite_control(), long in any::<bool>()) {
        let dt = if long { 1.0 } else { 0.03 };
        let quad = Quadrotor::new(QuadrotorParams { dt, ..QuadrotorParams::default() }).unwrap();
        let y = quad.step(&x, &u);
        prop_assert!(y.iter().all(|c| c.is_finite()), "{x} {u} -> {y}");
        let mut fx = SMatrix::<f64, 12, 12>::zeros();
        let mut fu = SMatrix::<f64, 12, 4>::zeros();
        let yj = quad.step_with_jacobians(&x, &u, &mut fx, &mut fu);
        prop_assert!(yj.iter().all(|c| c.is_finite()));
        prop_assert!(fx.iter().chain(fu.iter()).all(|c| c.is_finite()), "{fx} {fu}");
        prop_assert!((orientation_wxyz(&y).norm() - 1.0).abs() < 1e-12);
    }

    /// Controls outside the box are clamped: same result as the clamped ones.
    #[test]
    fn controls_are_clamped(x in flight_state(), u in motors(), over in 1.0..1e6f64) {
        let quad = Quadrotor::hummingbird();
        let mut wild = u;
        wild[0] = -over;
        wild[2] = 838.0 + over;
        let mut clamped = u;
        clamped[0] = 0.0;
        clamped[2] = 838.0;
        prop_assert_eq!(quad.step(&x, &wild), quad.step(&x, &clamped));
    }

    /// validate_state accepts flight states unchanged (up to normalisation
    /// rounding) and normalises a scaled quaternion, keeping its sign.
    #[test]
    fn validate_state_normalises(x in flight_state(), scale in prop_oneof![1e-200..1e-100f64, 0.1..10.0f64, -10.0..-0.1f64, 1e100..1e200f64]) {
        let quad = Quadrotor::hummingbird();
        prop_assert!((quad.validate_state(&x).unwrap() - x).amax() < 1e-15);
        let mut xs = x;
        for i in 3..7 {
            xs[i] *= scale;
        }
        let v = quad.validate_state(&xs).unwrap();
        for i in (0..3).chain(7..13) {
            prop_assert_eq!(v[i], x[i]);
        }
        let expected = orientation_wxyz(&x) * scale.signum();
        prop_assert!((orientation_wxyz(&v) - expected).amax() < 1e-14);
    }
}

fn reason(e: DynamicsError) -> &'static str {
    match e {
        DynamicsError::InvalidState { reason } => reason,
        other => panic!("expected InvalidState, got {other:?}"),
    }
}

#[test]
fn invalid_states_are_rejected() {
    let quad = Quadrotor::hummingbird();
    let ok = state_at_rest(&Vector3::zeros());
    for (i, bad) in [
        (0, f64::NAN),
        (4, f64::INFINITY),
        (8, f64::NEG_INFINITY),
        (12, f64::NAN),
    ] {
        let mut x = ok;
        x[i] = bad;
        assert!(reason(quad.validate_state(&x).unwrap_err()).contains("not finite"));
        assert!(quad.try_step(&x, &quad.hover_control()).is_err());
    }
    let mut x = ok;
    x.fixed_rows_mut::<4>(3).fill(0.0);
    assert!(reason(quad.validate_state(&x).unwrap_err()).contains("quaternion"));
    let mut x = ok;
    x[7] = 2.0 * VELOCITY_LIMIT;
    assert!(reason(quad.validate_state(&x).unwrap_err()).contains("VELOCITY_LIMIT"));
    let mut x = ok;
    x[11] = -2.0 * ANGULAR_VELOCITY_LIMIT;
    assert!(reason(quad.validate_state(&x).unwrap_err()).contains("ANGULAR_VELOCITY_LIMIT"));
}

#[test]
fn try_step_rejects_non_finite_controls_and_matches_step() {
    let quad = Quadrotor::hummingbird();
    let x = state_at_rest(&Vector3::zeros());
    let mut u = quad.hover_control();
    assert_eq!(quad.try_step(&x, &u).unwrap(), quad.step(&x, &u));
    u[2] = f64::NAN;
    match quad.try_step(&x, &u) {
        Err(DynamicsError::InvalidParameter { field, .. }) => assert_eq!(field, "control"),
        other => panic!("{other:?}"),
    }
}

/// The unchecked step maps a NaN motor speed to the lower bound (motor off).
#[test]
fn nan_control_means_motor_off_in_step() {
    let quad = Quadrotor::hummingbird();
    let x = state_at_rest(&Vector3::zeros());
    let mut u = quad.hover_control();
    u[1] = f64::NAN;
    let mut off = u;
    off[1] = 0.0;
    let y = quad.step(&x, &u);
    assert!(y.iter().all(|c| c.is_finite()));
    assert_eq!(y, quad.step(&x, &off));
}

/// A zero quaternion (finite but meaningless) is read as the identity.
#[test]
fn zero_quaternion_steps_as_identity() {
    let quad = Quadrotor::hummingbird();
    let level = state_at_rest(&Vector3::zeros());
    let mut zero = level;
    zero.fixed_rows_mut::<4>(3).fill(0.0);
    let u = Control::new(500.0, 400.0, 450.0, 420.0);
    assert_eq!(quad.step(&zero, &u), quad.step(&level, &u));
}

/// The corners of the saturation envelope at the longest control period.
#[test]
fn extreme_corners_stay_finite() {
    let quad = Quadrotor::new(QuadrotorParams {
        dt: 1.0,
        ..QuadrotorParams::default()
    })
    .unwrap();
    for sign in [1.0, -1.0] {
        for mixed in [false, true] {
            let mut x = State::repeat(sign * 1e300);
            if mixed {
                for i in (1..13).step_by(2) {
                    x[i] = -x[i];
                }
            }
            let u = Control::repeat(1e300);
            let mut fx = SMatrix::<f64, 12, 12>::zeros();
            let mut fu = SMatrix::<f64, 12, 4>::zeros();
            let y = quad.step_with_jacobians(&x, &u, &mut fx, &mut fu);
            assert!(
                y.iter()
                    .chain(fx.iter())
                    .chain(fu.iter())
                    .all(|c| c.is_finite()),
                "{y}"
            );
        }
    }
}
