//! Unit tests of the MPC's Jacobian cache: a warm start re-uses the shifted
//! plan's Jacobians only where they are exact, so forgetting them
//! ([`Mpc::forget_derivatives`]) changes nothing but the work done.

use nalgebra::{SVector, Vector3};
use plato_dynamics::quadrotor::state_at_rest;
use plato_dynamics::{Dynamics, Quadrotor, QuadrotorParams};

use super::{Mpc, MpcConfig, MpcStep};
use crate::cost::QuadraticCost;
use crate::problem::Problem;

/// The horizon of the quadrotor point-to-point problem (dt = 0.03 s).
const T: usize = 33;

/// Hover at `goal` from the integration tests' point-to-point problem.
fn point_to_point_cost(
    quad: &Quadrotor,
    goal: &Vector3<f64>,
) -> QuadraticCost<Quadrotor, 13, 12, 4> {
    let mut q = SVector::<f64, 12>::zeros();
    let mut qf = SVector::<f64, 12>::zeros();
    for i in 0..3 {
        q[i] = 1.0;
        q[3 + i] = 1.0;
        q[6 + i] = 0.1;
        q[9 + i] = 0.1;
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
        SVector::repeat(1e-5),
        qf,
    )
    .unwrap()
}

fn setup() -> (Quadrotor, QuadraticCost<Quadrotor, 13, 12, 4>) {
    let quad = Quadrotor::new(QuadrotorParams::default()).unwrap();
    let cost = point_to_point_cost(&quad, &Vector3::new(1.0, 0.0, 1.0));
    (quad, cost)
}

/// Steps `a` and a copy of it without cached derivatives from `x`: the
/// outputs and plans are identical; returns the steps (with, without).
fn step_both(
    a: &mut Mpc<13, 12, 4>,
    quad: &Quadrotor,
    cost: &QuadraticCost<Quadrotor, 13, 12, 4>,
    x: &SVector<f64, 13>,
) -> (MpcStep<12, 4>, MpcStep<12, 4>) {
    let mut b = a.clone();
    b.forget_derivatives();
    let sa = a.step(Problem::without_prior(quad, cost), x);
    let sb = b.step(Problem::without_prior(quad, cost), x);
    assert_eq!(sa.mean, sb.mean);
    assert_eq!(sa.covariance, sb.covariance);
    assert_eq!(sa.gain, sb.gain);
    assert_eq!(a.planned_states(), b.planned_states());
    assert_eq!(a.solution().gains, b.solution().gains);
    (sa, sb)
}

#[test]
fn jacobian_reuse_on_the_predicted_state_is_exact() {
    let (quad, cost) = setup();
    // Budget 3: the solve often converges early, leaving differentiated plans.
    let cfg = MpcConfig {
        iterations_per_step: 3,
        ..Default::default()
    };
    let mut a = Mpc::<13, 12, 4>::new(T, cfg).unwrap();
    let mut x = state_at_rest(&Vector3::zeros());
    let mut reused = 0;
    let (mut steps, mut disturbed) = (0, 0);
    for _ in 0..30 {
        let (sa, sb) = step_both(&mut a, &quad, &cost, &x);
        assert_eq!(sa.stats.cost, sb.stats.cost);
        assert!(sa.stats.jacobian_evaluations <= sb.stats.jacobian_evaluations);
        reused += sb.stats.jacobian_evaluations - sa.stats.jacobian_evaluations;
        // Every third step a disturbance: the measured state differs from
        // the prediction and nothing may be re-used (regression: knot 0 used
        // to re-use the stale prediction).
        let disturbance = if steps % 3 == 2 { 2.0 } else { 0.0 };
        x = quad.step(
            &x,
            &(sa.mean + SVector::<f64, 4>::new(disturbance, -disturbance, 0.0, 0.0)),
        );
        steps += 1;
        if disturbance > 0.0 {
            disturbed += 1;
        }
    }
    assert!(reused > 0 && disturbed > 0 && steps == 30);
}

/// A warm start from a disturbed state equals a warm start whose plan never
/// had derivatives, work included: nothing is re-used when the measured
/// state differs from the prediction.
#[test]
fn warm_start_from_a_disturbed_state_reuses_nothing_stale() {
    let (quad, cost) = setup();
    let cfg = MpcConfig {
        iterations_per_step: 1,
        ..Default::default()
    };
    let mut mpc = Mpc::<13, 12, 4>::new(T, cfg).unwrap();
    mpc.step(
        Problem::without_prior(&quad, &cost),
        &state_at_rest(&Vector3::zeros()),
    );
    let mut x1 = mpc.planned_states()[1];
    x1[0] += 0.05; // 5 cm off in x
    x1[8] -= 0.2; // 0.2 m/s off in y velocity
    let (a, b) = step_both(&mut mpc, &quad, &cost, &x1);
    assert_eq!(a.stats, b.stats);
    assert_eq!(mpc.planned_states()[0], x1);
}
