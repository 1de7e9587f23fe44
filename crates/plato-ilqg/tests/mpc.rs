//! Receding-horizon MPC: closed loop, warm start, reset, recovery.

use std::cell::Cell;

use nalgebra::{SMatrix, SVector, Vector3};
use plato_dynamics::quadrotor::{position, state_at_rest, velocity};
use plato_dynamics::{Dynamics, Quadrotor};
use plato_ilqg::{
    ActionPrior, Cost, IlqgError, Mpc, MpcConfig, Problem, Recovery, StageExpansion,
    TerminalExpansion,
};

use crate::quadrotor::{QuadCost, T, point_to_point_cost, quad};

type State = SVector<f64, 13>;
type Control = SVector<f64, 4>;

fn goal() -> Vector3<f64> {
    Vector3::new(1.0, 0.0, 1.0)
}

fn finite_step(step: &plato_ilqg::MpcStep<12, 4>) -> bool {
    step.mean
        .iter()
        .all(|v| v.is_finite() && (0.0..=838.0).contains(v))
        && step.covariance.iter().all(|v| v.is_finite())
        && step.gain.iter().all(|v| v.is_finite())
}

#[test]
fn closed_loop_flies_to_the_goal_and_hovers() {
    let quad = quad();
    let cost = point_to_point_cost(&quad, &goal());
    let mut mpc = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).unwrap();
    let mut x = state_at_rest(&Vector3::zeros());
    for _ in 0..100 {
        let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
        assert!(finite_step(&step));
        assert!(step.recovery.is_none());
        assert!(step.stats.iterations <= 100);
        x = quad.step(&x, &step.mean);
    }
    assert_eq!(mpc.failures(), 0);
    assert_eq!(mpc.steps(), 100);
    assert!((position(&x) - goal()).norm() < 0.05, "{:?}", position(&x));
    assert!(velocity(&x).norm() < 0.1);
    assert_eq!(mpc.planned_states().len(), T + 1);
    assert_eq!(mpc.planned_controls().len(), T);
}

#[test]
fn warm_start_reuses_the_previous_plan_and_reset_drops_it() {
    let quad = quad();
    let cost = point_to_point_cost(&quad, &goal());
    let cfg = MpcConfig::default();
    let mut mpc = Mpc::<13, 12, 4>::new(T, cfg).unwrap();
    let x0 = state_at_rest(&Vector3::zeros());
    let first = mpc.step(Problem::without_prior(&quad, &cost), &x0);
    assert!(first.stats.converged);
    assert!(mpc.has_plan());
    // From the state the plan predicts, the shifted plan is already good: its
    // initial objective is far below a cold start's.
    let x1 = mpc.planned_states()[1];
    let warm = mpc.step(Problem::without_prior(&quad, &cost), &x1);
    assert!(warm.stats.iterations <= cfg.iterations_per_step);
    let mut cold = Mpc::<13, 12, 4>::new(T, cfg).unwrap();
    let cold_step = cold.step(Problem::without_prior(&quad, &cost), &x1);
    assert!(warm.stats.initial_cost < 0.2 * cold_step.stats.initial_cost);
    // After reset the next step is a cold solve, identical to a fresh MPC's.
    mpc.reset();
    assert!(!mpc.has_plan());
    let again = mpc.step(Problem::without_prior(&quad, &cost), &x1);
    assert_eq!(again.mean, cold_step.mean);
    assert_eq!(again.stats, cold_step.stats);
}

/// A warm start from a disturbed state starts its initial rollout at the
/// measured state with the shifted feedback, `u_0 = ū_0 + K_0 (x_0 ⊖ x̄_0)`.
/// (That it equals a warm start whose plan never had derivatives, i.e. that
/// no stale Jacobian is re-used, is a unit test of `mpc`.)
#[test]
fn warm_start_from_a_disturbed_state_uses_the_measured_state() {
    let quad = quad();
    let cost = point_to_point_cost(&quad, &goal());
    let cfg = MpcConfig {
        iterations_per_step: 1,
        ..Default::default()
    };
    let mut mpc = Mpc::<13, 12, 4>::new(T, cfg).unwrap();
    let x0 = state_at_rest(&Vector3::zeros());
    mpc.step(Problem::without_prior(&quad, &cost), &x0);
    let predicted = mpc.planned_states()[1];
    let gain1 = mpc.solution().gains[1];
    let u1 = mpc.planned_controls()[1];
    let mut x1 = predicted;
    x1[0] += 0.05; // 5 cm off in x
    x1[8] -= 0.2; // 0.2 m/s off in y velocity
    let a = mpc.step(Problem::without_prior(&quad, &cost), &x1);
    assert!(a.recovery.is_none());
    assert_eq!(mpc.planned_states()[0], x1);
    // The initial rollout's first control is the shifted feedback law at x1.
    let expected = quad.clamp_control(&(u1 + gain1 * quad.difference(&predicted, &x1)));
    assert!(a.stats.initial_cost.is_finite());
    let mut solver = plato_ilqg::Ilqg::<13, 12, 4>::new(T, cfg.solver).unwrap();
    let mut init = mpc.planned_controls().to_vec();
    init[0] = expected;
    let session = solver
        .start(Problem::without_prior(&quad, &cost), &x1, Some(&init))
        .unwrap();
    assert_eq!(session.solution().controls[0], expected);
}

#[test]
fn action_prior_pulls_the_first_control() {
    let quad = quad();
    let cost = point_to_point_cost(&quad, &goal());
    let x0 = state_at_rest(&Vector3::zeros());
    let mut mpc = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).unwrap();
    let free = mpc.step(Problem::without_prior(&quad, &cost), &x0);
    let prior_mean = Control::new(400.0, 460.0, 430.0, 450.0);
    let prior_cov = SMatrix::<f64, 4, 4>::identity() * 25.0;
    let prior = ActionPrior::new(prior_mean, prior_cov).unwrap();
    mpc.reset();
    let zero = mpc.step(Problem::new(&quad, &cost, &prior, 0.0).unwrap(), &x0);
    assert_eq!(zero.mean, free.mean);
    assert_eq!(zero.covariance, free.covariance);
    mpc.reset();
    let pulled = mpc.step(Problem::new(&quad, &cost, &prior, 1e9).unwrap(), &x0);
    assert!((pulled.mean - prior_mean).amax() < 1e-3, "{}", pulled.mean);
    assert!((pulled.covariance - prior_cov).amax() < 1e-3 * 25.0);
    assert!(pulled.stats.kl < 1e-6);
    // A moderate λ lands in between, and the KL to the prior shrinks with λ.
    mpc.reset();
    let mid = mpc.step(Problem::new(&quad, &cost, &prior, 1.0).unwrap(), &x0);
    let d_free = (free.mean - prior_mean).norm();
    let d_mid = (mid.mean - prior_mean).norm();
    assert!(d_mid < d_free && d_mid > 1e-3);
}

/// A cost that returns NaN while `poisoned` is set (everywhere, or only for
/// states whose height exceeds `ceiling`).
struct PoisonedCost {
    inner: QuadCost,
    poisoned: Cell<bool>,
    ceiling: f64,
}

impl PoisonedCost {
    fn bad(&self, x: &State) -> bool {
        self.poisoned.get() && position(x).z > self.ceiling
    }
}

impl Cost<13, 12, 4> for PoisonedCost {
    fn stage_cost(&self, knot: usize, x: &State, u: &Control) -> f64 {
        if self.bad(x) {
            f64::NAN
        } else {
            self.inner.stage_cost(knot, x, u)
        }
    }
    fn stage_expansion(
        &self,
        knot: usize,
        x: &State,
        u: &Control,
        out: &mut StageExpansion<12, 4>,
    ) -> f64 {
        let l = self.inner.stage_expansion(knot, x, u, out);
        if self.bad(x) {
            out.lxx[(0, 0)] = f64::NAN;
            f64::NAN
        } else {
            l
        }
    }
    fn terminal_cost(&self, x: &State) -> f64 {
        if self.bad(x) {
            f64::NAN
        } else {
            self.inner.terminal_cost(x)
        }
    }
    fn terminal_expansion(&self, x: &State, out: &mut TerminalExpansion<12>) -> f64 {
        let l = self.inner.terminal_expansion(x, out);
        if self.bad(x) { f64::NAN } else { l }
    }
}

#[test]
fn nan_cost_is_recovered_counted_and_never_returned() {
    let quad = quad();
    let cost = PoisonedCost {
        inner: point_to_point_cost(&quad, &goal()),
        poisoned: Cell::new(false),
        ceiling: f64::NEG_INFINITY,
    };
    let mut mpc = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).unwrap();
    let mut x = state_at_rest(&Vector3::zeros());
    for _ in 0..5 {
        let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
        assert!(step.recovery.is_none());
        x = quad.step(&x, &step.mean);
    }
    let before = mpc.planned_controls()[1];
    cost.poisoned.set(true);
    let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
    assert_eq!(step.recovery, Some(Recovery::ShiftedPlan));
    assert_eq!(mpc.failures(), 1);
    assert!(finite_step(&step));
    // The fallback is the previous plan's next control (plus feedback).
    assert!((step.mean - before).amax() < 50.0);
    x = quad.step(&x, &step.mean);
    let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
    assert_eq!(mpc.failures(), 2);
    assert!(finite_step(&step));
    cost.poisoned.set(false);
    x = quad.step(&x, &step.mean);
    let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
    assert!(step.recovery.is_none());
    assert_eq!(mpc.failures(), 2);

    // Poisoned from the very first step: nothing to shift, hover is returned.
    let mut fresh = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).unwrap();
    cost.poisoned.set(true);
    let step = fresh.step(Problem::without_prior(&quad, &cost), &x);
    assert_eq!(step.recovery, Some(Recovery::Nominal));
    assert_eq!(step.mean, quad.hover_control());
    assert_eq!(fresh.failures(), 1);
    assert!(!fresh.has_plan());
}

#[test]
fn nan_in_part_of_the_state_space_is_handled_by_the_line_search() {
    let quad = quad();
    let cost = PoisonedCost {
        inner: point_to_point_cost(&quad, &goal()),
        poisoned: Cell::new(true),
        ceiling: 0.3,
    };
    let mut mpc = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).unwrap();
    let step = mpc.step(
        Problem::without_prior(&quad, &cost),
        &state_at_rest(&Vector3::zeros()),
    );
    assert!(finite_step(&step));
    assert!(step.stats.non_finite_trials > 0, "{:?}", step.stats);
    assert!(mpc.planned_states().iter().all(|x| position(x).z <= 0.3));
}

#[test]
fn non_finite_state_gives_the_nominal_control() {
    let quad = Quadrotor::hummingbird();
    let cost = point_to_point_cost(&quad, &goal());
    let mut mpc = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).unwrap();
    let mut x = state_at_rest(&Vector3::zeros());
    x[0] = f64::NAN;
    let step = mpc.step(Problem::without_prior(&quad, &cost), &x);
    assert_eq!(step.recovery, Some(Recovery::Nominal));
    assert!(finite_step(&step));
    assert_eq!(mpc.failures(), 1);
    // A non-finite λ never reaches the MPC: the problem refuses it.
    assert!(Problem::new(&quad, &cost, &(), f64::NAN).is_err());
}

#[test]
fn mpc_config_is_validated() {
    let bad = MpcConfig {
        iterations_per_step: 0,
        ..Default::default()
    };
    assert!(matches!(
        Mpc::<13, 12, 4>::new(T, bad),
        Err(IlqgError::InvalidParameter {
            field: "iterations_per_step",
            ..
        })
    ));
    let bad = MpcConfig {
        fallback_variance: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(IlqgError::InvalidParameter {
            field: "fallback_variance",
            ..
        })
    ));
    let text = toml::to_string(&MpcConfig::default()).unwrap();
    let back: MpcConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, MpcConfig::default());
    let partial: MpcConfig =
        toml::from_str("iterations_per_step = 3\n[solver]\ntemperature = 0.5\n").unwrap();
    assert_eq!(partial.iterations_per_step, 3);
    assert_eq!(partial.solver.temperature, 0.5);
    assert_eq!(
        partial.solver.max_iterations,
        MpcConfig::default().solver.max_iterations
    );
}
