//! Analytic Jacobians against fourth-order central finite differences.
//!
//! Tolerance: `|a − b| / max(|a|, |b|, 1e-6) < 1e-5` entrywise, i.e. a relative
//! error below 1e-5 for entries above 1e-6 and an absolute error below 1e-11
//! for smaller ones (finite-difference rounding is about 1e-12 here; see the
//! `check` module docs).

use crate::strategies::{ball3, flight_state, motors, pendulum_state, pendulum_torque};
use nalgebra::{SMatrix, Vector3, Vector4};
use plato_dynamics::check::{DEFAULT_ABS_FLOOR, DEFAULT_EPS, check_jacobians};
use plato_dynamics::quadrotor::{Control, State, state_at_rest};
use plato_dynamics::{Dynamics, Pendulum, PendulumParams, Quadrotor, QuadrotorParams};
use proptest::prelude::*;

const TOL: f64 = 1e-5;

fn quad_jacobians(
    quad: &Quadrotor,
    x: &State,
    u: &Control,
) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 4>, State) {
    let mut fx = SMatrix::zeros();
    let mut fu = SMatrix::zeros();
    let y = quad.step_with_jacobians(x, u, &mut fx, &mut fu);
    (fx, fu, y)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn quadrotor_jacobians_match_finite_differences(x in flight_state(), u in motors()) {
        let quad = Quadrotor::hummingbird();
        let r = check_jacobians(&quad, &x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR).unwrap();
        prop_assert!(r.max_error() < TOL, "{r:?}");
    }

    #[test]
    fn pendulum_jacobians_match_finite_differences(x in pendulum_state(), u in pendulum_torque()) {
        let pendulum = Pendulum::new(PendulumParams::default()).unwrap();
        let r = check_jacobians(&pendulum, &x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR).unwrap();
        prop_assert!(r.max_error() < TOL, "{r:?}");
    }

    #[test]
    fn step_with_jacobians_returns_the_step(x in flight_state(), u in motors()) {
        let quad = Quadrotor::hummingbird();
        let (_, _, y) = quad_jacobians(&quad, &x, &u);
        prop_assert_eq!(y, quad.step(&x, &u));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Other vehicles and control periods: the derivation must not depend on
    /// the Hummingbird's numbers (symmetric inertia, dt = 0.03 s).
    #[test]
    fn quadrotor_jacobians_match_for_other_parameters(
        x in flight_state(),
        u in motors(),
        mass in 0.3..1.5f64,
        jxy in (0.004..0.01f64, 0.004..0.01f64),
        dt in 0.002..0.1f64,
        drag in 0.0..5e-4f64,
        rolling in 0.0..1e-4f64,
    ) {
        let params = QuadrotorParams {
            mass,
            inertia: [jxy.0, jxy.1, 0.9 * (jxy.0 + jxy.1)],
            dt,
            rotor_drag_coefficient: drag,
            rolling_moment_coefficient: rolling,
            ..QuadrotorParams::default()
        };
        let quad = Quadrotor::new(params).unwrap();
        let r = check_jacobians(&quad, &x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR).unwrap();
        prop_assert!(r.max_error() < TOL, "{r:?}");
    }

    /// Motors at the box edges (0 and 838 rad/s): the checker switches to
    /// one-sided stencils and the analytic `d|ω_i|/dω_i = 1` at 0 must agree.
    #[test]
    fn quadrotor_jacobians_at_motor_bounds(
        x in flight_state(),
        pattern in proptest::collection::vec(0..3usize, 4),
        mid in motors(),
    ) {
        let quad = Quadrotor::hummingbird();
        let mut u = mid;
        for (i, &k) in pattern.iter().enumerate() {
            match k {
                0 => u[i] = 0.0,
                1 => u[i] = 838.0,
                _ => {}
            }
        }
        let r = check_jacobians(&quad, &x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR).unwrap();
        prop_assert!(r.max_error() < TOL, "{r:?}");
    }

    /// Jacobians at a state with a non-unit quaternion are those at the
    /// normalised state (the step normalises on entry).
    #[test]
    fn jacobians_ignore_quaternion_scale(x in flight_state(), u in motors(), scale in 0.2..5.0f64) {
        let quad = Quadrotor::hummingbird();
        let mut xs = x;
        for i in 3..7 {
            xs[i] *= scale;
        }
        let (fx, fu, y) = quad_jacobians(&quad, &x, &u);
        let (fxs, fus, ys) = quad_jacobians(&quad, &xs, &u);
        prop_assert!((fx - fxs).amax() < 1e-12);
        prop_assert!((fu - fus).amax() < 1e-12);
        prop_assert!((y - ys).amax() < 1e-12);
    }

    /// Upside-down and fast: spot the far corners of the envelope explicitly.
    #[test]
    fn jacobians_inverted_and_fast(v in ball3(8.0), w in ball3(6.0), u in motors()) {
        let quad = Quadrotor::hummingbird();
        let mut x = state_at_rest(&Vector3::new(1.0, -2.0, 3.0));
        x.fixed_rows_mut::<4>(3).copy_from(&Vector4::new(0.0, 1.0, 0.0, 0.0));
        x.fixed_rows_mut::<3>(7).copy_from(&v);
        x.fixed_rows_mut::<3>(10).copy_from(&w);
        let r = check_jacobians(&quad, &x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR).unwrap();
        prop_assert!(r.max_error() < TOL, "{r:?}");
    }
}

/// The position block of `fx`: positions do not feed back, so `∂p₊/∂p = I`
/// and nothing else depends on `p`.
#[test]
fn position_columns_are_trivial() {
    let quad = Quadrotor::hummingbird();
    let mut x = state_at_rest(&Vector3::new(3.0, -1.0, 2.0));
    x[8] = 2.0;
    x[11] = 1.0;
    let (fx, _, _) = quad_jacobians(&quad, &x, &Control::new(400.0, 450.0, 420.0, 430.0));
    assert_eq!(
        fx.fixed_view::<12, 3>(0, 0),
        SMatrix::<f64, 12, 3>::identity()
    );
}

/// At hover, level and still: `∂v_z₊/∂ω_i = 2 k_f ω_h dt / m` for each motor
/// (tilting is second order), and a common change of all four motor speeds
/// (no torque) leaves the horizontal velocity alone.
#[test]
fn hover_control_jacobian_matches_hand_value() {
    let quad = Quadrotor::hummingbird();
    let p = *quad.params();
    let x = state_at_rest(&Vector3::zeros());
    let (_, fu, _) = quad_jacobians(&quad, &x, &quad.hover_control());
    let expected = 2.0 * p.thrust_coefficient * p.hover_speed() * p.dt / p.mass;
    for i in 0..4 {
        assert!(
            (fu[(8, i)] - expected).abs() < 1e-12 * expected.abs().max(1.0),
            "{}",
            fu[(8, i)]
        );
    }
    let common = fu * Control::repeat(1.0);
    assert!(
        common[6].abs() < 1e-15 && common[7].abs() < 1e-15,
        "{common}"
    );
}
