//! Physical behaviour of the quadrotor model, with the sign conventions of
//! the `quadrotor` module docs: world z up, body FLU, plus layout (0 front,
//! 1 left, 2 back, 3 right), rotors 0 and 2 counter-clockwise from above.

use crate::strategies::{ball3, unit_quaternion};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use plato_dynamics::quadrotor::{
    Control, State, angular_velocity, orientation, position, state_at_rest, state_from_parts,
    velocity,
};
use plato_dynamics::{Dynamics, Quadrotor, QuadrotorParams};
use proptest::prelude::*;

fn quad() -> Quadrotor {
    Quadrotor::hummingbird()
}

fn omega_dot(q: &Quadrotor, x: &State, u: &Control) -> Vector3<f64> {
    q.state_derivative(x, u).fixed_rows::<3>(10).into_owned()
}

fn v_dot(q: &Quadrotor, x: &State, u: &Control) -> Vector3<f64> {
    q.state_derivative(x, u).fixed_rows::<3>(7).into_owned()
}

#[test]
fn hover_speed_is_441_7_rad_per_s() {
    let u = quad().hover_control();
    assert!((u[0] - 441.685).abs() < 1e-3, "{u}");
    assert_eq!(u, Control::repeat(u[0]));
}

#[test]
fn hover_keeps_a_level_vehicle_still() {
    let quad = quad();
    let hover = quad.hover_control();
    for (p, yaw) in [
        (Vector3::zeros(), 0.0),
        (Vector3::new(5.0, -3.0, 2.0), 1.0),
        (Vector3::new(-8.0, 9.0, 0.5), -2.5),
    ] {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let x0 = state_from_parts(&p, &q, &Vector3::zeros(), &Vector3::zeros());
        let mut x = x0;
        for _ in 0..1000 {
            let y = quad.step(&x, &hover);
            let drift = quad.difference(&x, &y).amax();
            assert!(drift < 1e-9, "drift {drift:e} per step at yaw {yaw}");
            x = y;
        }
        assert!(quad.difference(&x0, &x).amax() < 1e-6);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Motors off: no thrust, and rotor drag and rolling moments scale with
    /// |ω_i| = 0, so whatever the attitude and velocity the vehicle falls at
    /// g: v₊ = v − g dt e_z, p₊ = p + v dt − ½ g dt² e_z.
    #[test]
    fn motors_off_falls_at_g(q in unit_quaternion(), v in ball3(8.0)) {
        let quad = quad();
        let (g, dt) = (quad.params().gravity, quad.dt());
        let p = Vector3::new(1.0, 2.0, 30.0);
        let x = state_from_parts(&p, &q, &v, &Vector3::zeros());
        let y = quad.step(&x, &Control::zeros());
        let ez = Vector3::z();
        prop_assert!((velocity(&y) - (v - g * dt * ez)).amax() < 1e-12);
        prop_assert!((position(&y) - (p + v * dt - 0.5 * g * dt * dt * ez)).amax() < 1e-12);
        prop_assert!(orientation(&y).angle_to(&q) < 1e-12);
        prop_assert!(angular_velocity(&y).amax() < 1e-15);
    }

    /// Equal motor speeds, not rotating: thrust and yaw moments cancel
    /// pairwise, and so do rotor-drag and rolling moments, at any attitude
    /// and airspeed.
    #[test]
    fn equal_motor_speeds_give_no_torque(q in unit_quaternion(), v in ball3(8.0), s in 0.0..838.0f64) {
        let quad = quad();
        let x = state_from_parts(&Vector3::zeros(), &q, &v, &Vector3::zeros());
        let u = Control::repeat(s);
        let (_, m) = quad.body_wrench(&x, &u);
        prop_assert!(m.amax() < 1e-12, "{m}");
        prop_assert!(omega_dot(&quad, &x, &u).amax() < 1e-10);
    }

    /// Rotor drag is −c_d Σ|ω_i| times the body air velocity's in-plane
    /// part: it opposes the air velocity (never adds energy).
    #[test]
    fn rotor_drag_opposes_air_velocity(q in unit_quaternion(), v in ball3(8.0), s in 50.0..838.0f64) {
        let quad = quad();
        let p = *quad.params();
        let x = state_from_parts(&Vector3::zeros(), &q, &v, &Vector3::zeros());
        let u = Control::repeat(s);
        let (f, _) = quad.body_wrench(&x, &u);
        let thrust = 4.0 * p.thrust_coefficient * s * s;
        let drag = f - Vector3::new(0.0, 0.0, thrust);
        let vb = q.inverse() * v;
        let expected = -4.0 * p.rotor_drag_coefficient * s * Vector3::new(vb.x, vb.y, 0.0);
        prop_assert!((drag - expected).amax() < 1e-12);
        prop_assert!(drag.dot(&vb) <= 1e-15);
    }
}

#[test]
fn level_drag_values_and_axial_flow() {
    let quad = quad();
    let p = *quad.params();
    let hover = quad.hover_control();
    let h = hover[0];
    // Horizontal flight at hover thrust: horizontal deceleration only.
    let mut x = state_at_rest(&Vector3::zeros());
    x[7] = 3.0;
    x[8] = -2.0;
    let a = v_dot(&quad, &x, &hover);
    let k = 4.0 * p.rotor_drag_coefficient * h / p.mass;
    assert!(
        (a - Vector3::new(-k * 3.0, k * 2.0, 0.0)).amax() < 1e-12,
        "{a}"
    );
    // Climbing along the rotor axes: no rotor drag at all.
    let mut x = state_at_rest(&Vector3::zeros());
    x[9] = 4.0;
    assert!(v_dot(&quad, &x, &hover).amax() < 1e-12);
}

#[test]
fn differential_thrust_rolls_and_pitches_with_documented_signs() {
    let quad = quad();
    let p = *quad.params();
    let x = state_at_rest(&Vector3::zeros());
    let h = quad.hover_control()[0];
    let d = 20.0;
    let lever = p.arm_length * p.thrust_coefficient * 4.0 * h * d;

    // Left rotor (1) faster than right (3): positive roll rate.
    let roll = Control::new(h, h + d, h, h - d);
    let wd = omega_dot(&quad, &x, &roll);
    assert!(
        (wd.x - lever / p.inertia[0]).abs() < 1e-9 * wd.x.abs(),
        "{wd}"
    );
    assert!(wd.y.abs() < 1e-12);
    assert!(angular_velocity(&quad.step(&x, &roll)).x > 0.0);

    // Front rotor (0) faster than back (2): negative pitch rate (nose up).
    let pitch = Control::new(h + d, h, h - d, h);
    let wd = omega_dot(&quad, &x, &pitch);
    assert!(
        (wd.y + lever / p.inertia[1]).abs() < 1e-9 * wd.y.abs(),
        "{wd}"
    );
    assert!(wd.x.abs() < 1e-12);
    assert!(angular_velocity(&quad.step(&x, &pitch)).y < 0.0);
}

#[test]
fn clockwise_pair_faster_yaws_counter_clockwise() {
    let quad = quad();
    let p = *quad.params();
    let x = state_at_rest(&Vector3::zeros());
    let h = quad.hover_control()[0];
    let d = 30.0;
    let yaw = Control::new(h - d, h + d, h - d, h + d);
    let wd = omega_dot(&quad, &x, &yaw);
    let expected = p.moment_constant * p.thrust_coefficient * 8.0 * h * d / p.inertia[2];
    assert!((wd.z - expected).abs() < 1e-9 * expected, "{wd}");
    assert!(wd.x.abs() < 1e-12 && wd.y.abs() < 1e-12);
    let mut y = x;
    for _ in 0..10 {
        y = quad.step(&y, &yaw);
    }
    // Positive yaw: body x turns toward world +y.
    let body_x = orientation(&y) * Vector3::x();
    assert!(body_x.y > 0.0 && angular_velocity(&y).z > 0.0);
}

/// A positive roll tilts the thrust toward world −y: the vehicle slides right.
#[test]
fn positive_roll_moves_the_vehicle_right() {
    let quad = quad();
    let h = quad.hover_control()[0];
    let mut x = state_at_rest(&Vector3::zeros());
    for _ in 0..5 {
        x = quad.step(&x, &Control::new(h, h + 10.0, h, h - 10.0));
    }
    for _ in 0..20 {
        x = quad.step(&x, &quad.hover_control());
    }
    assert!(velocity(&x).y < 0.0, "{}", velocity(&x));
}

/// Rolling moment `−s_i μ |ω_i| P a_i`: with the counter-clockwise pair
/// faster and forward airspeed it rolls the vehicle negatively.
#[test]
fn rolling_moment_sign_and_value() {
    let quad = quad();
    let p = *quad.params();
    let mut x = state_at_rest(&Vector3::zeros());
    x[7] = 5.0;
    let (a, b) = (500.0, 400.0);
    let u = Control::new(a, b, a, b);
    let wd = omega_dot(&quad, &x, &u);
    let expected = -p.rolling_moment_coefficient * 2.0 * (a - b) * 5.0 / p.inertia[0];
    assert!((wd.x - expected).abs() < 1e-12, "{wd} vs {expected}");
    assert!(wd.y.abs() < 1e-12);
}

/// Rotor drag on the rotors' tangential motion damps yaw:
/// `J_zz ω_z' = −c_d Σ|ω_i| l² ω_z` at hover.
#[test]
fn rotor_drag_damps_yaw_rate() {
    let quad = quad();
    let p = *quad.params();
    let hover = quad.hover_control();
    let mut x = state_at_rest(&Vector3::zeros());
    x[12] = 2.0;
    let wd = omega_dot(&quad, &x, &hover);
    let expected =
        -p.rotor_drag_coefficient * 4.0 * hover[0] * p.arm_length.powi(2) * 2.0 / p.inertia[2];
    assert!((wd.z - expected).abs() < 1e-12, "{wd}");
    assert!(wd.x.abs() < 1e-12 && wd.y.abs() < 1e-12);
}

#[test]
fn quaternion_stays_unit_over_10000_steps() {
    let quad = quad();
    let mut x = state_from_parts(
        &Vector3::new(0.0, 0.0, 100.0),
        &UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0),
        &Vector3::new(1.0, 0.0, 0.0),
        &Vector3::new(2.0, -1.0, 4.0),
    );
    let u = Control::new(480.0, 420.0, 430.0, 445.0);
    let mut max_rate: f64 = 0.0;
    for _ in 0..10_000 {
        x = quad.step(&x, &u);
        let n = x.fixed_rows::<4>(3).norm();
        assert!((n - 1.0).abs() < 1e-14, "|q| = {n}");
        max_rate = max_rate.max(angular_velocity(&x).norm());
    }
    assert!(x.iter().all(|c| c.is_finite()));
    // The vehicle really tumbled, so the test exercised the attitude update.
    assert!(max_rate > 3.0, "{max_rate}");
}

fn fly(dt: f64, steps: usize, x0: &State, u: &Control) -> State {
    let quad = Quadrotor::new(QuadrotorParams {
        dt,
        ..QuadrotorParams::default()
    })
    .unwrap();
    (0..steps).fold(*x0, |x, _| quad.step(&x, u))
}

/// Halving dt divides the RK4 global error by about 2⁴ = 16.
#[test]
fn rk4_converges_at_fourth_order() {
    let quad = quad();
    let x0 = state_from_parts(
        &Vector3::zeros(),
        &UnitQuaternion::from_euler_angles(0.4, 0.2, -0.5),
        &Vector3::new(4.0, -2.0, 1.0),
        &Vector3::new(3.0, -4.0, 5.0),
    );
    let u = Control::new(520.0, 380.0, 460.0, 430.0);
    let reference = fly(0.0006, 1000, &x0, &u);
    let e1 = quad.difference(&reference, &fly(0.03, 20, &x0, &u)).norm();
    let e2 = quad.difference(&reference, &fly(0.015, 40, &x0, &u)).norm();
    let ratio = e1 / e2;
    assert!(e1 > 1e-9, "the test must see truncation error: {e1:e}");
    assert!(
        (12.0..20.0).contains(&ratio),
        "ratio {ratio}: e1 {e1:e}, e2 {e2:e}"
    );
}

/// Motors off, tumbling: only the gyroscopic term acts, so the world-frame
/// angular momentum R J ω and the rotational energy ½ ωᵀ J ω are conserved
/// (to RK4 accuracy at dt = 0.03 s).
#[test]
fn free_rotation_conserves_angular_momentum_and_energy() {
    let quad = Quadrotor::new(QuadrotorParams {
        inertia: [0.007, 0.009, 0.012],
        ..QuadrotorParams::default()
    })
    .unwrap();
    let j = Matrix3::from_diagonal(&Vector3::from(quad.params().inertia));
    let mut x = state_from_parts(
        &Vector3::zeros(),
        &UnitQuaternion::from_euler_angles(0.1, 0.7, -0.3),
        &Vector3::zeros(),
        &Vector3::new(3.0, -2.0, 5.0),
    );
    let momentum = |x: &State| orientation(x) * (j * angular_velocity(x));
    let energy = |x: &State| 0.5 * angular_velocity(x).dot(&(j * angular_velocity(x)));
    let (l0, e0) = (momentum(&x), energy(&x));
    for _ in 0..100 {
        x = quad.step(&x, &Control::zeros());
    }
    assert!(
        (momentum(&x) - l0).norm() < 1e-5 * l0.norm(),
        "{} vs {}",
        momentum(&x),
        l0
    );
    assert!((energy(&x) - e0).abs() < 1e-5 * e0);
    // And the rates really changed (a non-trivial precession was integrated).
    assert!((angular_velocity(&x) - Vector3::new(3.0, -2.0, 5.0)).norm() > 0.1);
}
