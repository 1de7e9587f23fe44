//! The torque-limited pendulum.

use nalgebra::{Vector1, Vector2};
use plato_dynamics::{Dynamics, Pendulum, PendulumParams};

fn undamped(dt: f64) -> Pendulum {
    Pendulum::new(PendulumParams {
        damping: 0.0,
        dt,
        ..PendulumParams::default()
    })
    .unwrap()
}

fn energy(p: &PendulumParams, x: &Vector2<f64>) -> f64 {
    let ml2 = p.mass * p.length * p.length;
    0.5 * ml2 * x[1] * x[1] + p.mass * p.gravity * p.length * (1.0 - x[0].cos())
}

#[test]
fn hanging_and_upright_are_equilibria() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let zero = Vector1::zeros();
    assert_eq!(p.step(&Vector2::zeros(), &zero), Vector2::zeros());
    let up = Pendulum::upright();
    assert!((p.step(&up, &zero) - up).amax() < 1e-14);
}

#[test]
fn small_oscillation_period_is_two_pi_sqrt_l_over_g() {
    let pend = undamped(0.001);
    let prm = *pend.params();
    let theta0 = 0.01;
    let mut x = Vector2::new(theta0, 0.0);
    let mut crossings = Vec::new();
    for k in 0..5000 {
        let y = pend.step(&x, &Vector1::zeros());
        if x[0] > 0.0 && y[0] <= 0.0 {
            let frac = x[0] / (x[0] - y[0]);
            crossings.push((k as f64 + frac) * prm.dt);
        }
        x = y;
    }
    assert!(crossings.len() >= 2, "{crossings:?}");
    let period = crossings[1] - crossings[0];
    // Small-amplitude correction (1 + θ0²/16).
    let expected = 2.0
        * std::f64::consts::PI
        * (prm.length / prm.gravity).sqrt()
        * (1.0 + theta0 * theta0 / 16.0);
    assert!((period - expected).abs() < 1e-5, "{period} vs {expected}");
}

#[test]
fn undamped_large_swing_conserves_energy() {
    let pend = undamped(0.05);
    let prm = *pend.params();
    let mut x = Vector2::new(2.5, 0.0);
    let e0 = energy(&prm, &x);
    for _ in 0..1000 {
        x = pend.step(&x, &Vector1::zeros());
    }
    assert!(
        (energy(&prm, &x) - e0).abs() < 1e-3 * e0,
        "{} vs {e0}",
        energy(&prm, &x)
    );
}

#[test]
fn damping_dissipates_energy() {
    let pend = Pendulum::new(PendulumParams {
        damping: 0.3,
        ..PendulumParams::default()
    })
    .unwrap();
    let prm = *pend.params();
    let mut x = Vector2::new(2.0, 0.0);
    let e0 = energy(&prm, &x);
    for _ in 0..200 {
        x = pend.step(&x, &Vector1::zeros());
    }
    assert!(energy(&prm, &x) < 0.5 * e0);
}

#[test]
fn torque_accelerates_and_is_clamped() {
    let pend = Pendulum::new(PendulumParams::default()).unwrap();
    let max = pend.params().max_torque;
    let x0 = Vector2::zeros();
    let d = pend.state_derivative(&x0, &Vector1::new(1.5));
    assert_eq!(d, Vector2::new(0.0, 1.5));
    assert_eq!(
        pend.step(&x0, &Vector1::new(100.0)),
        pend.step(&x0, &Vector1::new(max))
    );
    assert_eq!(
        pend.step(&x0, &Vector1::new(-100.0)),
        pend.step(&x0, &Vector1::new(-max))
    );
    assert!(pend.step(&x0, &Vector1::new(1.0))[1] > 0.0);
    assert_eq!(pend.nominal_control(), Vector1::zeros());
}
