//! The quadrotor point-to-point problem of the benchmarks (13 states, 12
//! tangent, 4 motor speeds, T = 33, dt = 0.03 s).

use nalgebra::{SVector, UnitQuaternion, Vector3};
use plato_dynamics::quadrotor::{position, state_at_rest, state_from_parts};
use plato_dynamics::{Dynamics, Quadrotor, QuadrotorParams};
use plato_ilqg::{Ilqg, IlqgConfig, Mpc, MpcConfig, Problem, QuadraticCost};
use proptest::prelude::*;

use crate::strategies::vector;

pub const T: usize = 33;

pub type QuadCost = QuadraticCost<Quadrotor, 13, 12, 4>;

/// Hover at `goal`: small running weights, large terminal weights.
pub fn point_to_point_cost(quad: &Quadrotor, goal: &Vector3<f64>) -> QuadCost {
    let mut q = SVector::<f64, 12>::zeros();
    let mut qf = SVector::<f64, 12>::zeros();
    for i in 0..3 {
        q[i] = 1.0; // position, 1/m²
        q[3 + i] = 1.0; // rotation, 1/rad²
        q[6 + i] = 0.1; // velocity, s²/m²
        q[9 + i] = 0.1; // angular velocity, s²/rad²
        qf[i] = 1e3;
        qf[3 + i] = 1e2;
        qf[6 + i] = 1e2;
        qf[9 + i] = 10.0;
    }
    QuadraticCost::diagonal(
        quad.clone(),
        state_at_rest(goal),
        quad.hover_control(),
        q,
        SVector::repeat(1e-5), // (rad/s)⁻²
        qf,
    )
    .unwrap()
}

pub fn quad() -> Quadrotor {
    Quadrotor::new(QuadrotorParams::default()).unwrap()
}

#[test]
fn point_to_point_reaches_the_goal_inside_the_limits() {
    let quad = quad();
    assert!((quad.dt() - 0.03).abs() < 1e-15);
    let goal = Vector3::new(1.0, 0.0, 1.0);
    let cost = point_to_point_cost(&quad, &goal);
    let mut solver = Ilqg::<13, 12, 4>::new(T, IlqgConfig::default()).unwrap();
    let x0 = state_at_rest(&Vector3::zeros());
    let hover = vec![quad.hover_control(); T];
    let sol = solver
        .solve(Problem::without_prior(&quad, &cost), &x0, Some(&hover))
        .unwrap();
    let end = position(sol.states.last().unwrap());
    println!("stats {:?}, end {:?}", sol.stats, end);
    assert!((end - goal).norm() < 0.05, "ends at {end}");
    assert!(sol.stats.converged, "{:?}", sol.stats);
    assert!(sol.stats.cost < sol.stats.initial_cost);
    for u in &sol.controls {
        assert!(u.iter().all(|w| (0.0..=838.0).contains(w)), "{u}");
    }
    // The plan is reproduced by stepping the model with its controls.
    let mut x = x0;
    for (t, u) in sol.controls.iter().enumerate() {
        x = quad.step(&x, u);
        assert!((x - sol.states[t + 1]).amax() < 1e-12);
    }
}

fn random_state(
    p: Vector3<f64>,
    axis: Vector3<f64>,
    angle: f64,
    v: Vector3<f64>,
    w: Vector3<f64>,
) -> SVector<f64, 13> {
    let axis = if axis.norm() < 1e-3 {
        Vector3::x()
    } else {
        axis.normalize()
    };
    state_from_parts(&p, &UnitQuaternion::from_scaled_axis(axis * angle), &v, &w)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random initial states, tilted up to upside down with random
    /// velocities: MPC steps always return finite controls inside the box.
    #[test]
    fn mpc_never_returns_non_finite_controls(
        p in vector::<3>(3.0),
        axis in vector::<3>(1.0),
        angle in -3.1f64..3.1,
        v in vector::<3>(5.0),
        w in vector::<3>(10.0),
    ) {
        let quad = quad();
        let cost = point_to_point_cost(&quad, &Vector3::new(1.0, 0.0, 1.0));
        let cfg = MpcConfig { first_step_iterations: 20, iterations_per_step: 2, ..Default::default() };
        let mut mpc = Mpc::<13, 12, 4>::new(T, cfg).unwrap();
        let mut x = random_state(p, axis, angle, v, w);
        for _ in 0..5 {
            let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
            prop_assert!(step.mean.iter().all(|u| u.is_finite() && (0.0..=838.0).contains(u)), "{}", step.mean);
            prop_assert!(step.covariance.iter().all(|c| c.is_finite()));
            prop_assert!(step.gain.iter().all(|c| c.is_finite()));
            x = quad.step(&x, &step.mean);
        }
    }
}
