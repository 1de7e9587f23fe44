//! The paper's rule for lambda over a tuning run, on hand-made records.

use plato_algos::IterationRecord;
use plato_experiments::{Arm, Experiment, ExperimentError};
use plato_experiments::{DEFAULT_TOLERANCE, choose_lambda, lambda_rule_dir};

use crate::common::{record, scratch};

fn arms(lambdas: &[f64], supervised: bool) -> Vec<Arm> {
    let mut methods = String::new();
    if supervised {
        methods.push_str("[[methods]]\nkind = \"supervised\"\n");
    }
    for l in lambdas {
        methods.push_str(&format!("[[methods]]\nkind = \"plato\"\nlambda = {l:?}\n"));
    }
    let text = format!(
        "name = \"scan\"\nworld = \"forest\"\nsensor = \"laser\"\niterations = 3\n\
         flight_time_s = 10.0\nseeds = {{ count = 3 }}\n\
         [evaluation]\nflights = 2\nmax_flight_time_s = 20.0\n\
         [noise]\ncontrol_rad_s = 5.0\norientation = 0.01\nlinear_velocity_m_s = 0.05\n\
         angular_velocity_rad_s = 0.05\nsensor = 0.05\n{methods}"
    );
    Experiment::from_toml_str(&text, "scan").unwrap().arms
}

/// Records of `arm` for 3 seeds and 3 iterations: task cost `cost` (plus a
/// small per-seed spread) from iteration 1 on, 9999 at iteration 0 (which
/// the rule must ignore), `crashes` per iteration.
fn fill(out: &mut Vec<IterationRecord>, arm: &str, cost: f64, crashes: usize) {
    for seed in 0..3 {
        for it in 0..3 {
            let mut r = record(arm, seed, it, 10.0 + it as f64);
            r.mean_task_cost = if it == 0 { 9999.0 } else { cost + seed as f64 };
            r.training_crashes = crashes;
            out.push(r);
        }
    }
}

#[test]
fn chooses_the_largest_lambda_before_the_cost_rises() {
    let arms = arms(&[3.0, 10.0, 30.0, 100.0], true);
    let mut records = Vec::new();
    fill(&mut records, "supervised", 100.0, 0);
    fill(&mut records, &arms[1].label, 101.0, 0);
    fill(&mut records, &arms[2].label, 108.0, 0);
    fill(&mut records, &arms[3].label, 130.0, 1);
    // Falls back within tolerance again: the rule stops at the first rise.
    fill(&mut records, &arms[4].label, 105.0, 3);
    let c = choose_lambda(&arms, &records, DEFAULT_TOLERANCE).unwrap();
    assert_eq!(c.reference, "supervised");
    assert_eq!(c.chosen, Some(10.0));
    let lambdas: Vec<f64> = c.rows.iter().map(|r| r.lambda).collect();
    assert_eq!(lambdas, vec![0.0, 3.0, 10.0, 30.0, 100.0]);
    assert!((c.rows[0].task_cost.mean - 101.0).abs() < 1e-12);
    assert!(
        (c.rows[3].rise - 30.0 / 101.0).abs() < 1e-9,
        "{}",
        c.rows[3].rise
    );
    assert!((c.rows[4].crashes_per_iteration.mean - 3.0).abs() < 1e-12);
    assert!((c.rows[1].final_mttf_s.mean - 12.0).abs() < 1e-12);
    let text = c.to_text();
    assert!(text.contains("chosen lambda = 10"), "{text}");
}

#[test]
fn without_supervised_the_smallest_lambda_is_the_reference_and_may_rise_nowhere() {
    let arms = arms(&[1.0, 10.0], false);
    let mut records = Vec::new();
    fill(&mut records, &arms[0].label, 100.0, 0);
    fill(&mut records, &arms[1].label, 200.0, 0);
    let c = choose_lambda(&arms, &records, DEFAULT_TOLERANCE).unwrap();
    assert_eq!(c.reference, arms[0].label);
    assert_eq!(c.chosen, Some(1.0));
    // A tolerance below zero rejects even the reference itself.
    assert_eq!(choose_lambda(&arms, &records, -0.5).unwrap().chosen, None);
}

#[test]
fn a_run_without_plato_or_records_is_an_error() {
    let arms = arms(&[], true);
    let mut records = Vec::new();
    fill(&mut records, "supervised", 100.0, 0);
    assert!(matches!(
        choose_lambda(&arms, &records, DEFAULT_TOLERANCE),
        Err(ExperimentError::Invalid { .. })
    ));
    let dir = scratch("lambda_rule_missing");
    let err = lambda_rule_dir(&dir, DEFAULT_TOLERANCE)
        .unwrap_err()
        .to_string();
    assert!(err.contains("records.jsonl"), "{err}");
}
