//! The force-limited cart-pole.

use crate::strategies::{cartpole_force, cartpole_state};
use nalgebra::{Vector1, Vector4};
use plato_dynamics::check::{DEFAULT_ABS_FLOOR, DEFAULT_EPS, check_jacobians};
use plato_dynamics::{CartPole, CartPoleParams, Dynamics, DynamicsError};
use proptest::prelude::*;

fn energy(p: &CartPoleParams, x: &Vector4<f64>) -> f64 {
    let (mc, mp, l, g) = (p.cart_mass, p.pole_mass, p.pole_length, p.gravity);
    let (s, c) = x[1].sin_cos();
    let (v, w) = (x[2], x[3]);
    let bob_vx = v + l * c * w;
    let bob_vy = l * s * w;
    0.5 * mc * v * v + 0.5 * mp * (bob_vx * bob_vx + bob_vy * bob_vy) - mp * g * l * c
}

fn momentum(p: &CartPoleParams, x: &Vector4<f64>) -> f64 {
    (p.cart_mass + p.pole_mass) * x[2] + p.pole_mass * p.pole_length * x[1].cos() * x[3]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn cartpole_jacobians_match_finite_differences(x in cartpole_state(), u in cartpole_force()) {
        let cp = CartPole::new(CartPoleParams::default()).unwrap();
        let r = check_jacobians(&cp, &x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR).unwrap();
        prop_assert!(r.max_error() < 1e-5, "{r:?}");
    }
}

/// Unforced and frictionless: energy and horizontal momentum are conserved
/// (to RK4 accuracy: both are nonlinear in the state, so RK4 does not keep
/// them exactly).
#[test]
fn free_swing_conserves_energy_and_momentum() {
    let cp = CartPole::new(CartPoleParams::default()).unwrap();
    let p = *cp.params();
    let mut x = Vector4::new(0.0, 2.0, 0.5, -1.0);
    let (e0, m0) = (energy(&p, &x), momentum(&p, &x));
    for _ in 0..500 {
        x = cp.step(&x, &Vector1::zeros());
    }
    assert!(
        (energy(&p, &x) - e0).abs() < 1e-5 * e0.abs().max(1.0),
        "{} vs {e0}",
        energy(&p, &x)
    );
    assert!(
        (momentum(&p, &x) - m0).abs() < 1e-5 * m0.abs(),
        "{} vs {m0}",
        momentum(&p, &x)
    );
    // The pole really swung.
    assert!((x[1] - 2.0).abs() > 0.5);
}

/// A constant force changes the horizontal momentum at that rate (to RK4
/// accuracy).
#[test]
fn force_changes_momentum_at_its_rate() {
    let cp = CartPole::new(CartPoleParams::default()).unwrap();
    let p = *cp.params();
    let x0 = Vector4::new(0.0, 0.7, 0.0, 1.0);
    let mut x = x0;
    for _ in 0..50 {
        x = cp.step(&x, &Vector1::new(3.0));
    }
    let expected = momentum(&p, &x0) + 3.0 * 50.0 * p.dt;
    assert!((momentum(&p, &x) - expected).abs() < 1e-6 * expected.abs());
}

#[test]
fn equilibria_and_clamping() {
    let cp = CartPole::new(CartPoleParams::default()).unwrap();
    let zero = Vector1::zeros();
    assert_eq!(cp.step(&Vector4::zeros(), &zero), Vector4::zeros());
    let up = CartPole::upright();
    assert!((cp.step(&up, &zero) - up).amax() < 1e-14);
    let x = Vector4::new(0.1, 0.2, 0.3, 0.4);
    assert_eq!(
        cp.step(&x, &Vector1::new(1e6)),
        cp.step(&x, &Vector1::new(10.0))
    );
    let d = cp.state_derivative(&Vector4::zeros(), &Vector1::new(2.0));
    // Hanging at rest, the whole force accelerates the cart alone.
    assert!((d[2] - 2.0 / cp.params().cart_mass).abs() < 1e-15);
}

#[test]
fn invalid_parameters_name_their_field() {
    let err = |edit: fn(&mut CartPoleParams)| {
        let mut p = CartPoleParams::default();
        edit(&mut p);
        match CartPole::new(p).unwrap_err() {
            DynamicsError::InvalidParameter { field, .. } => field,
            other => panic!("{other:?}"),
        }
    };
    assert_eq!(err(|p| p.cart_mass = 0.0), "cart_mass");
    assert_eq!(err(|p| p.pole_mass = f64::NAN), "pole_mass");
    assert_eq!(err(|p| p.pole_length = -0.5), "pole_length");
    assert_eq!(err(|p| p.gravity = -1.0), "gravity");
    assert_eq!(err(|p| p.max_force = 0.0), "max_force");
    assert_eq!(err(|p| p.dt = 0.0), "dt");
}
