//! Pendulum swing-up, and the predicted improvement of the backward pass
//! against the actual one for small steps.

use nalgebra::{SVector, Vector2, Vector3};
use plato_dynamics::quadrotor::state_at_rest;
use plato_dynamics::{Dynamics, Pendulum, PendulumParams};
use plato_ilqg::{
    Ilqg, IlqgConfig, LineSearchConfig, Problem, QuadraticCost, RegularisationConfig,
};

use crate::quadrotor::{T, point_to_point_cost, quad};

fn swing_up_cost(p: &Pendulum) -> QuadraticCost<Pendulum, 2, 2, 1> {
    QuadraticCost::diagonal(
        p.clone(),
        Pendulum::upright(),
        SVector::zeros(),
        Vector2::new(0.1, 0.01),
        SVector::<f64, 1>::new(0.01),
        Vector2::new(100.0, 10.0),
    )
    .unwrap()
}

#[test]
fn pendulum_swings_up_within_the_torque_limit() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let cost = swing_up_cost(&p);
    let mut solver = Ilqg::<2, 2, 1>::new(100, IlqgConfig::default()).unwrap();
    let sol = solver
        .solve(Problem::without_prior(&p, &cost), &Vector2::zeros(), None)
        .unwrap();
    let end = sol.states.last().unwrap();
    assert!(
        (end[0] - std::f64::consts::PI).abs() < 0.05,
        "final angle {}",
        end[0]
    );
    assert!(end[1].abs() < 0.1);
    assert!(sol.stats.converged, "{:?}", sol.stats);
    assert!(sol.controls.iter().all(|u| u[0].abs() <= 3.0));
    // The torque limit (3 N m < m g l) binds: the plan saturates somewhere.
    assert!(sol.controls.iter().any(|u| u[0].abs() == 3.0));
}

/// Runs one iteration with the single line-search step `alpha` and returns
/// actual / predicted improvement.
fn improvement_ratio<D, C, const NX: usize, const NDX: usize, const NU: usize>(
    dynamics: &D,
    cost: &C,
    x0: &SVector<f64, NX>,
    horizon: usize,
    alpha: f64,
) -> f64
where
    D: Dynamics<NX, NDX, NU>,
    C: plato_ilqg::Cost<NX, NDX, NU>,
{
    let cfg = IlqgConfig {
        max_iterations: 1,
        regularisation: RegularisationConfig {
            initial: 0.0,
            ..Default::default()
        },
        line_search: LineSearchConfig {
            initial_step: alpha,
            min_step: alpha,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut solver = Ilqg::<NX, NDX, NU>::new(horizon, cfg).unwrap();
    let sol = solver
        .solve(Problem::without_prior(dynamics, cost), x0, None)
        .unwrap();
    assert_eq!(sol.stats.clamped, 0);
    assert_eq!(sol.stats.step, alpha);
    sol.stats.actual_improvement / sol.stats.expected_improvement
}

#[test]
fn predicted_improvement_matches_actual_for_small_steps() {
    // Torque limit far away: the box QP is inactive, so the backward pass's
    // first-order prediction is exact and the ratio tends to 1 like O(α).
    let p = Pendulum::new(PendulumParams {
        max_torque: 1e3,
        ..Default::default()
    })
    .unwrap();
    let cost = swing_up_cost(&p);
    let x0 = Vector2::new(0.3, 0.0);
    let mut last = f64::INFINITY;
    for alpha in [1e-1, 1e-2, 1e-3, 1e-4] {
        let r = improvement_ratio::<_, _, 2, 2, 1>(&p, &cost, &x0, 60, alpha);
        let err = (r - 1.0).abs();
        assert!(err < last || err < 1e-6, "alpha {alpha}: ratio {r}");
        last = err;
    }
    assert!(last < 1e-3, "{last}");

    // The quadrotor on its manifold, near hover.
    let quad = quad();
    let cost = point_to_point_cost(&quad, &Vector3::new(0.2, 0.1, 0.1));
    let x0 = state_at_rest(&Vector3::zeros());
    let mut last = f64::INFINITY;
    for alpha in [1e-1, 1e-2, 1e-3, 1e-4] {
        let r = improvement_ratio::<_, _, 13, 12, 4>(&quad, &cost, &x0, T, alpha);
        let err = (r - 1.0).abs();
        assert!(err < last || err < 1e-6, "alpha {alpha}: ratio {r}");
        last = err;
    }
    assert!(last < 1e-3, "{last}");
}
