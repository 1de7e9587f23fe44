//! Online adaptation of PLATO's KL weight.

use plato_algos::{AlgoError, LambdaAdaptation, Method, RiseSignal};
use plato_quadrotor::{Trainer, TrainerConfig};

#[test]
fn off_by_default_and_then_lambda_is_fixed() {
    let a = LambdaAdaptation::default();
    assert!(!a.enabled());
    assert_eq!(a.update(10.0, 1e6, 1.0), 10.0);
}

#[test]
fn cheap_pull_raises_lambda_and_costly_pull_lowers_it() {
    let a = LambdaAdaptation::with_cost_rise(0.1);
    // No rise: the full step up.
    let up = a.update(10.0, 100.0, 100.0);
    assert!((up - 10.0 * a.rate.exp()).abs() < 1e-12, "{up}");
    // A rise of exactly δ: no change.
    assert!((a.update(10.0, 110.0, 100.0) - 10.0).abs() < 1e-12);
    // A rise of 2δ or more: the full step down, never more.
    let down = a.update(10.0, 120.0, 100.0);
    assert!((down - 10.0 * (-a.rate).exp()).abs() < 1e-12, "{down}");
    assert_eq!(a.update(10.0, 1e9, 100.0), down);
    // Half the tolerated rise: half a step up.
    let half = a.update(10.0, 105.0, 100.0);
    assert!((half - 10.0 * (0.5 * a.rate).exp()).abs() < 1e-12, "{half}");
}

#[test]
fn lambda_stays_within_bounds_and_ignores_non_finite_costs() {
    let mut a = LambdaAdaptation::with_cost_rise(0.05);
    a.lambda_min = 2.0;
    a.lambda_max = 50.0;
    let mut l = 10.0;
    for _ in 0..10_000 {
        l = a.update(l, 1.0, 1.0);
    }
    assert_eq!(l, 50.0);
    for _ in 0..10_000 {
        l = a.update(l, 1e3, 1.0);
    }
    assert_eq!(l, 2.0);
    assert_eq!(a.update(7.0, f64::NAN, 1.0), 7.0);
    assert_eq!(a.update(7.0, 1.0, f64::INFINITY), 7.0);
}

/// Breaks one field of the settings.
type Breaker = fn(&mut LambdaAdaptation);

#[test]
fn invalid_settings_are_refused_by_name() {
    let cases: [(Breaker, &str); 4] = [
        (|a| a.cost_rise = -0.1, "LambdaAdaptation::cost_rise"),
        (|a| a.rate = 0.0, "LambdaAdaptation::rate"),
        (|a| a.lambda_min = 0.0, "LambdaAdaptation::lambda_min"),
        (|a| a.lambda_max = 0.5, "LambdaAdaptation::lambda_max"),
    ];
    for (break_it, name) in cases {
        let mut a = LambdaAdaptation::with_cost_rise(0.1);
        break_it(&mut a);
        match a.validate() {
            Err(AlgoError::InvalidConfig { field, .. }) => assert_eq!(field, name),
            other => panic!("{name}: expected InvalidConfig, got {other:?}"),
        }
        let mut config = TrainerConfig::quick();
        config.teacher.lambda_adaptation = a;
        assert!(Trainer::new(config, Method::Plato { lambda: 10.0 }, 0).is_err());
    }
}

/// [`tiny`](crate::common::tiny) with 3 s iterations.
fn short() -> TrainerConfig {
    TrainerConfig {
        flight_time_s: 3.0,
        ..crate::common::tiny()
    }
}

/// 3 iterations of 3 s with the per-step plan signal: λ is reported, fixed
/// without adaptation and moving within its bounds with it.
#[test]
fn plan_signal_moves_lambda_every_step() {
    let mut config = short();
    let method = Method::Plato { lambda: 10.0 };
    let fixed = Trainer::new(config.clone(), method, 2)
        .unwrap()
        .run(&mut ())
        .unwrap();
    // Iteration 0 has no fitted learner: no teacher solve.
    assert_eq!(fixed[0].mean_lambda, 0.0);
    assert!(fixed[1..].iter().all(|r| r.mean_lambda == 10.0));
    let mut adaptation = LambdaAdaptation::with_cost_rise(0.05);
    adaptation.signal = RiseSignal::Plan;
    adaptation.rate = 0.05;
    adaptation.lambda_max = 100.0;
    config.teacher.lambda_adaptation = adaptation;
    let adapted = Trainer::new(config, method, 2)
        .unwrap()
        .run(&mut ())
        .unwrap();
    let mut first = adapted[0].clone();
    first.clear_wall_times();
    let mut expected = fixed[0].clone();
    expected.clear_wall_times();
    assert_eq!(first, expected);
    for r in &adapted[1..] {
        assert!(r.mean_lambda != 10.0, "{}", r.mean_lambda);
        assert!((1.0..=100.0).contains(&r.mean_lambda), "{}", r.mean_lambda);
    }
}

/// The executed signal updates once per iteration from the flights' mean
/// task cost against iteration 0's: exactly `update(λ, cost_i, cost_0)`.
#[test]
fn executed_signal_moves_lambda_once_per_iteration() {
    let mut config = short();
    let adaptation = LambdaAdaptation::with_cost_rise(0.1);
    config.teacher.lambda_adaptation = adaptation;
    let r = Trainer::new(config, Method::Plato { lambda: 10.0 }, 5)
        .unwrap()
        .run(&mut ())
        .unwrap();
    assert_eq!(r[0].mean_lambda, 0.0);
    assert_eq!(r[1].mean_lambda, 10.0);
    let next = adaptation.update(10.0, r[1].mean_task_cost, r[0].mean_task_cost);
    assert!(next != 10.0);
    assert!(
        (r[2].mean_lambda - next).abs() < 1e-12 * next,
        "{} vs {next}",
        r[2].mean_lambda
    );
}

/// Adaptation concerns PLATO only: other methods are unchanged by it.
#[test]
fn adaptation_leaves_other_methods_alone() {
    let mut config = short();
    let plain = Trainer::new(config.clone(), Method::Supervised, 1)
        .unwrap()
        .run(&mut ())
        .unwrap();
    config.teacher.lambda_adaptation = LambdaAdaptation::with_cost_rise(0.1);
    let adapted = Trainer::new(config, Method::Supervised, 1)
        .unwrap()
        .run(&mut ())
        .unwrap();
    for (mut a, mut b) in plain.into_iter().zip(adapted) {
        a.clear_wall_times();
        b.clear_wall_times();
        assert_eq!(a, b);
    }
}
