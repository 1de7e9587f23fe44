//! Parameter validation and serialisation.

use plato_dynamics::{DynamicsError, Pendulum, PendulumParams, Quadrotor, QuadrotorParams};

fn field_of(e: DynamicsError) -> &'static str {
    match e {
        DynamicsError::InvalidParameter { field, .. } => field,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

fn quad_error(edit: impl FnOnce(&mut QuadrotorParams)) -> &'static str {
    let mut p = QuadrotorParams::default();
    edit(&mut p);
    field_of(Quadrotor::new(p).expect_err("parameters should be rejected"))
}

#[test]
fn defaults_are_valid_and_are_the_hummingbird() {
    let p = QuadrotorParams::default();
    p.validate().unwrap();
    assert_eq!(Quadrotor::new(p).unwrap(), Quadrotor::hummingbird());
    assert_eq!(
        (p.mass, p.arm_length, p.inertia),
        (0.68, 0.17, [0.007, 0.007, 0.012])
    );
    assert_eq!(
        (p.thrust_coefficient, p.moment_constant),
        (8.54858e-6, 0.016)
    );
    assert_eq!(
        (p.rotor_drag_coefficient, p.rolling_moment_coefficient),
        (8.06428e-5, 1e-6)
    );
    assert_eq!(
        (p.motor_speed_min, p.motor_speed_max, p.dt),
        (0.0, 838.0, 0.03)
    );
    PendulumParams::default().validate().unwrap();
}

#[test]
fn invalid_quadrotor_parameters_name_their_field() {
    assert_eq!(quad_error(|p| p.mass = 0.0), "mass");
    assert_eq!(quad_error(|p| p.mass = -1.0), "mass");
    assert_eq!(quad_error(|p| p.mass = f64::NAN), "mass");
    assert_eq!(quad_error(|p| p.arm_length = f64::INFINITY), "arm_length");
    assert_eq!(quad_error(|p| p.inertia[1] = 0.0), "inertia[1]");
    assert_eq!(quad_error(|p| p.inertia[2] = 0.02), "inertia[2]"); // triangle inequality
    assert_eq!(
        quad_error(|p| p.thrust_coefficient = 0.0),
        "thrust_coefficient"
    );
    assert_eq!(quad_error(|p| p.moment_constant = -0.1), "moment_constant");
    assert_eq!(
        quad_error(|p| p.rotor_drag_coefficient = f64::NAN),
        "rotor_drag_coefficient"
    );
    assert_eq!(
        quad_error(|p| p.rolling_moment_coefficient = -1e-6),
        "rolling_moment_coefficient"
    );
    assert_eq!(quad_error(|p| p.gravity = -9.81), "gravity");
    assert_eq!(quad_error(|p| p.motor_speed_min = -1.0), "motor_speed_min");
    assert_eq!(quad_error(|p| p.motor_speed_min = 500.0), "motor_speed_min"); // above hover
    assert_eq!(quad_error(|p| p.motor_speed_max = 400.0), "motor_speed_max"); // below hover
    assert_eq!(
        quad_error(|p| p.motor_speed_max = f64::NAN),
        "motor_speed_max"
    );
    assert_eq!(quad_error(|p| p.dt = 0.0), "dt");
    assert_eq!(quad_error(|p| p.dt = 1.5), "dt");
    assert_eq!(quad_error(|p| p.dt = f64::NAN), "dt");
}

#[test]
fn error_message_states_the_allowed_range() {
    let p = QuadrotorParams {
        dt: -0.1,
        ..QuadrotorParams::default()
    };
    let msg = Quadrotor::new(p).unwrap_err().to_string();
    assert!(
        msg.contains("dt") && msg.contains("-0.1") && msg.contains("(0, 1]"),
        "{msg}"
    );
}

#[test]
fn invalid_pendulum_parameters_name_their_field() {
    let err = |edit: fn(&mut PendulumParams)| {
        let mut p = PendulumParams::default();
        edit(&mut p);
        field_of(Pendulum::new(p).unwrap_err())
    };
    assert_eq!(err(|p| p.mass = 0.0), "mass");
    assert_eq!(err(|p| p.length = f64::NAN), "length");
    assert_eq!(err(|p| p.gravity = -1.0), "gravity");
    assert_eq!(err(|p| p.damping = -0.1), "damping");
    assert_eq!(err(|p| p.max_torque = 0.0), "max_torque");
    assert_eq!(err(|p| p.dt = 2.0), "dt");
}

#[test]
fn params_round_trip_through_json_and_accept_partial_configs() {
    let p = QuadrotorParams {
        mass: 0.9,
        dt: 0.01,
        ..QuadrotorParams::default()
    };
    let json = serde_json::to_string(&p).unwrap();
    assert_eq!(serde_json::from_str::<QuadrotorParams>(&json).unwrap(), p);
    let partial: QuadrotorParams = serde_json::from_str(r#"{"mass": 1.2}"#).unwrap();
    assert_eq!(
        partial,
        QuadrotorParams {
            mass: 1.2,
            ..QuadrotorParams::default()
        }
    );
    assert!(serde_json::from_str::<QuadrotorParams>(r#"{"mas": 1.2}"#).is_err());
    let pp: PendulumParams = serde_json::from_str(r#"{"max_torque": 5.0}"#).unwrap();
    assert_eq!(pp.max_torque, 5.0);
}
