//! The linear-Gaussian controller, regularisation paths, time budget.

use nalgebra::{SMatrix, SVector, Vector2};
use plato_dynamics::{Pendulum, PendulumParams};
use plato_ilqg::{
    Cost, Ilqg, IlqgConfig, IlqgError, KlPrior, LinearGaussianController, Problem, QuadraticCost,
    RegularisationConfig, RegularisationKind, StageExpansion, TerminalExpansion, Termination,
};

use crate::systems::LinearSystem;

fn double_integrator() -> LinearSystem<2, 1> {
    LinearSystem::unbounded(
        SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0),
        SMatrix::<f64, 2, 1>::new(0.005, 0.1),
        SVector::zeros(),
    )
}

fn tracking(sys: &LinearSystem<2, 1>) -> QuadraticCost<LinearSystem<2, 1>, 2, 2, 1> {
    QuadraticCost::diagonal(
        sys.clone(),
        Vector2::new(1.0, 0.0),
        SVector::zeros(),
        Vector2::new(1.0, 0.1),
        SVector::<f64, 1>::new(0.01),
        Vector2::new(100.0, 10.0),
    )
    .unwrap()
}

#[test]
fn controller_reproduces_the_solution_and_samples_with_its_covariance() {
    let sys = double_integrator();
    let cost = tracking(&sys);
    let mut solver = Ilqg::<2, 2, 1>::new(30, IlqgConfig::default()).unwrap();
    let sol = solver
        .solve(
            Problem::without_prior(&sys, &cost),
            &Vector2::new(0.2, -0.1),
            None,
        )
        .unwrap();
    let ctrl = sol.controller();
    assert_eq!(ctrl.len(), 30);
    let x = Vector2::new(0.3, 0.05);
    for t in [0, 7, 29] {
        assert_eq!(ctrl.mean(&sys, t, &x), sol.mean(&sys, t, &x));
        assert_eq!(ctrl.mean(&sys, t, &sol.states[t]), sol.controls[t]);
        assert_eq!(
            ctrl.sample(&sys, t, &x, &SVector::zeros()),
            ctrl.mean(&sys, t, &x)
        );
        // L Lᵀ = Σ: a unit normal draw z gives mean + sqrt(Σ) z in 1-D.
        let z = SVector::<f64, 1>::new(1.0);
        let d = ctrl.sample(&sys, t, &x, &z) - ctrl.mean(&sys, t, &x);
        assert!((d[0] * d[0] - ctrl.covariance(t)[(0, 0)]).abs() < 1e-12);
    }
    // Past the end the last knot is used.
    assert_eq!(ctrl.mean(&sys, 100, &x), ctrl.mean(&sys, 29, &x));
    // As a prior it has a term at every knot, none past the end.
    let prior = ctrl.to_prior().unwrap();
    assert!(prior.term(29).is_some() && prior.term(30).is_none());
    assert!(LinearGaussianController::<2, 2, 1>::new(vec![], vec![], vec![], vec![]).is_err());
}

/// A cost whose control Hessian is negative: `Quu = R + ... < 0` until the
/// regularisation exceeds `|luu|`.
struct Concave;

impl Cost<2, 2, 1> for Concave {
    fn stage_cost(&self, _: usize, x: &SVector<f64, 2>, u: &SVector<f64, 1>) -> f64 {
        0.5 * x.norm_squared() - 0.5 * u[0] * u[0]
    }
    fn stage_expansion(
        &self,
        k: usize,
        x: &SVector<f64, 2>,
        u: &SVector<f64, 1>,
        out: &mut StageExpansion<2, 1>,
    ) -> f64 {
        out.lx = *x;
        out.lu = -u;
        out.lxx = SMatrix::identity();
        out.luu = SMatrix::<f64, 1, 1>::new(-1.0);
        out.lux = SMatrix::zeros();
        self.stage_cost(k, x, u)
    }
    fn terminal_cost(&self, x: &SVector<f64, 2>) -> f64 {
        0.5 * x.norm_squared()
    }
    fn terminal_expansion(&self, x: &SVector<f64, 2>, out: &mut TerminalExpansion<2>) -> f64 {
        out.lx = *x;
        out.lxx = SMatrix::identity();
        self.terminal_cost(x)
    }
}

#[test]
fn indefinite_quu_raises_regularisation_or_fails_with_an_error() {
    let sys = LinearSystem {
        lower: SVector::repeat(-1.0),
        upper: SVector::repeat(1.0),
        ..double_integrator()
    };
    let x0 = Vector2::new(1.0, 0.0);
    // Enough regularisation available: the solve proceeds after failures.
    let mut solver = Ilqg::<2, 2, 1>::new(10, IlqgConfig::default()).unwrap();
    let sol = solver
        .solve(Problem::without_prior(&sys, &Concave), &x0, None)
        .unwrap();
    assert!(sol.stats.cholesky_failures > 0);
    assert!(sol.stats.regularisation >= 1.0 || sol.stats.iterations > 1);
    assert!(
        sol.controls
            .iter()
            .all(|u| u[0].abs() <= 1.0 && u[0].is_finite())
    );
    assert!(
        sol.covariances
            .iter()
            .all(|c| c.iter().all(|v| v.is_finite()))
    );
    // Not enough: an error naming the knot, no panic.
    let cfg = IlqgConfig {
        regularisation: RegularisationConfig {
            max: 0.5,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut solver = Ilqg::<2, 2, 1>::new(10, cfg).unwrap();
    match solver.solve(Problem::without_prior(&sys, &Concave), &x0, None) {
        Err(IlqgError::BackwardPassFailed {
            knot,
            regularisation,
        }) => {
            assert!(knot < 10);
            assert_eq!(regularisation, 0.5);
        }
        other => panic!("expected BackwardPassFailed, got {other:?}"),
    }
}

#[test]
fn state_regularisation_reaches_the_same_swing_up() {
    let (p, cost) = pendulum_swing_up();
    let mut costs = Vec::new();
    for kind in [RegularisationKind::Control, RegularisationKind::State] {
        let cfg = IlqgConfig {
            regularisation: RegularisationConfig {
                kind,
                initial: 1e-3,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut solver = Ilqg::<2, 2, 1>::new(100, cfg).unwrap();
        let sol = solver
            .solve(Problem::without_prior(&p, &cost), &Vector2::zeros(), None)
            .unwrap();
        assert!(sol.stats.converged, "{kind:?}: {:?}", sol.stats);
        let end = sol.states.last().unwrap();
        assert!(
            (end[0] - std::f64::consts::PI).abs() < 0.05,
            "{kind:?}: {}",
            end[0]
        );
        costs.push(sol.stats.cost);
    }
    // Both reach a swing-up of similar quality (possibly different local optima).
    assert!((costs[0] - costs[1]).abs() < 0.2 * costs[0], "{costs:?}");
}

#[test]
fn time_budget_stops_the_solve() {
    let (p, cost) = pendulum_swing_up();
    let cfg = IlqgConfig {
        time_budget: Some(1e-9),
        ..Default::default()
    };
    let mut solver = Ilqg::<2, 2, 1>::new(100, cfg).unwrap();
    let sol = solver
        .solve(Problem::without_prior(&p, &cost), &Vector2::zeros(), None)
        .unwrap();
    assert_eq!(sol.stats.termination, Termination::TimeBudget);
    assert_eq!(sol.stats.iterations, 1);
    assert!(!sol.stats.converged);
}

/// The pendulum and a swing-up cost (hanging → upright).
fn pendulum_swing_up() -> (Pendulum, QuadraticCost<Pendulum, 2, 2, 1>) {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let cost = QuadraticCost::diagonal(
        p.clone(),
        Pendulum::upright(),
        SVector::zeros(),
        Vector2::new(0.1, 0.01),
        SVector::<f64, 1>::new(0.01),
        Vector2::new(100.0, 10.0),
    )
    .unwrap();
    (p, cost)
}
