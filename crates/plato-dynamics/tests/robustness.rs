//! Bad input gives errors or saturated, finite results, never NaN.

use crate::strategies::{any_finite, flight_state, motors};
use nalgebra::{SMatrix, Vector3, Vector4};
use plato_dynamics::quadrotor::{
    ANGULAR_VELOCITY_LIMIT, Control, State, VELOCITY_LIMIT, orientation_wxyz, state_at_rest,
    try_state_from_parts,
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

    /// Any finite state (huge magnitudes, denormal quaternions; not the
    /// all-zero quaternion, which has no orientation) and any finite
    /// controls, at the longest allowed control period: the step and its
    /// Jacobians are finite.
    #[test]
    fn finite_input_never_gives_nan(x in finite_state(), u in finite_control(), long in any::<bool>()) {
        prop_assume!(orientation_wxyz(&x) != nalgebra::Vector4::zeros());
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

/// A zero quaternion (finite but without any orientation) is never read as
/// some orientation: the checked constructors reject it naming the
/// quaternion, and the unchecked step returns a non-finite state (a failure
/// for every caller that checks finiteness) instead of silently levelling
/// the vehicle.
#[test]
fn zero_quaternion_is_an_error_or_a_non_finite_step() {
    let quad = Quadrotor::hummingbird();
    let mut zero = state_at_rest(&Vector3::new(1.0, 2.0, 3.0));
    zero.fixed_rows_mut::<4>(3).fill(0.0);
    assert!(
        reason(quad.validate_state(&zero).unwrap_err())
            .contains("quaternion (state indices 3..7) is zero")
    );
    assert!(quad.try_step(&zero, &quad.hover_control()).is_err());
    let (p, v, w) = (
        Vector3::new(1.0, 2.0, 3.0),
        Vector3::new(0.5, 0.0, 0.0),
        Vector3::zeros(),
    );
    let err = try_state_from_parts(&p, &Vector4::zeros(), &v, &w).unwrap_err();
    assert!(reason(err).contains("quaternion"));
    assert!(try_state_from_parts(&p, &Vector4::new(1.0, 0.0, 0.0, f64::NAN), &v, &w).is_err());
    // A scaled quaternion is normalised, its sign kept.
    let x = try_state_from_parts(&p, &Vector4::new(0.0, 0.0, 0.0, -3.0), &v, &w).unwrap();
    assert_eq!(orientation_wxyz(&x), Vector4::new(0.0, 0.0, 0.0, -1.0));
    assert_eq!(x, quad.validate_state(&x).unwrap());

    let u = Control::new(500.0, 400.0, 450.0, 420.0);
    let y = quad.step(&zero, &u);
    assert!(orientation_wxyz(&y).iter().all(|c| c.is_nan()), "{y}");
    let mut fx = SMatrix::<f64, 12, 12>::zeros();
    let mut fu = SMatrix::<f64, 12, 4>::zeros();
    let yj = quad.step_with_jacobians(&zero, &u, &mut fx, &mut fu);
    assert!(yj.iter().any(|c| c.is_nan()));
    // A tiny but nonzero quaternion is still an orientation.
    let mut tiny = zero;
    tiny[3] = 1e-300;
    assert!(quad.step(&tiny, &u).iter().all(|c| c.is_finite()));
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
