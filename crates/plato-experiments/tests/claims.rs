//! The claims checker: hand-made records for which each claim holds, fails
//! or cannot be decided; folder errors; one run end to end. The verdict
//! rules at their exact edges are in `claims/verdict.rs`, the comparison
//! claims at the edges of their intervals and margins in
//! `claims/comparisons.rs`, the safety claims in `claims/safety.rs`, the
//! roles of the arms in `claims/roles.rs`.

use std::path::Path;

use plato_algos::IterationRecord;
use plato_experiments::JSONL_FILE;
use plato_experiments::{Arm, CliArgs, Experiment, ExperimentError, run};
use plato_experiments::{
    CLAIMS_FILE, ClaimResult, Comparison, Verdict, check_claims, check_dir, claims_file_name,
    comparison_table, markdown_table, write_claims,
};
use plato_experiments::{CONFIG_FILE, RESOLVED_FILE};

use crate::common::{TWO_METHODS, quiet, scratch, tiny_toml};

mod comparisons;
mod roles;
mod safety;
mod verdict;

/// Evaluation cap of the hand-made experiments (s).
const CAP: f64 = 60.0;
/// Control steps of a 120 s iteration at dt = 0.03 s.
const STEPS: usize = 4000;

const FOREST: &str = r#"
[[methods]]
kind = "plato"
lambda = 10.0

[[methods]]
kind = "dagger"
schedule = "one_zero"

[[methods]]
kind = "coaching"
schedule = "linear_full"
lambda = 10.0
"#;

fn toml(world: &str, iterations: usize, methods: &str, extra: &str) -> String {
    format!(
        r#"
name = "hand"
world = "{world}"
sensor = "laser"
iterations = {iterations}
flight_time_s = 120.0
seeds = {{ count = 3 }}

[evaluation]
flights = 4
max_flight_time_s = {CAP}

[noise]
control_rad_s = 5.0
orientation = 0.01
linear_velocity_m_s = 0.05
angular_velocity_rad_s = 0.05
sensor = 0.05

{methods}
{extra}
"#
    )
}

fn arms(world: &str, iterations: usize, methods: &str, extra: &str) -> Vec<Arm> {
    Experiment::from_toml_str(&toml(world, iterations, methods, extra), "hand")
        .expect("valid experiment")
        .arms
}

/// A record whose four evaluation flights all last `mttf` s (capped at
/// [`CAP`], and then counted as reaching the cap).
fn rec(
    method: &str,
    seed: u64,
    iteration: usize,
    beta: f64,
    (crashes, exits): (usize, usize),
    mttf: f64,
) -> IterationRecord {
    let t = mttf.min(CAP);
    {
        let mut r = IterationRecord::new(method, seed, iteration);
        r.beta = beta;
        r.training_crashes = crashes;
        r.training_envelope_exits = exits;
        r.training_steps = STEPS;
        r.learner_fraction = 1.0 - beta;
        r.mean_task_cost = 0.0;
        r.mttf_s = t;
        r.mttf_std_s = 0.0;
        r.eval_flight_times_s = vec![t; 4];
        r.eval_distances_m = vec![2.0 * t; 4];
        r.eval_completed = if t >= CAP { 4 } else { 0 };
        r.dataset_size = 100;
        r.mean_teacher_kl = 0.0;
        r.mean_lambda = 0.0;
        r.mpc_failures = 0;
        r.label_fallbacks = 0;
        r.diagnostics = None;
        r.training_loss = 0.0;
        r.wall_time_s = 0.0;
        r.wall_teacher_mpc_s = 0.0;
        r.wall_label_mpc_s = 0.0;
        r.wall_fit_s = 0.0;
        r.wall_eval_s = 0.0;
        r.wall_other_s = 0.0;
        r
    }
}

/// Records of `arm` for seeds 0..3 and `iterations` iterations: `f(seed,
/// iteration)` gives (crashes, envelope exits, MTTF); β follows the arm's
/// schedule.
fn fill_exits(
    out: &mut Vec<IterationRecord>,
    arm: &Arm,
    iterations: usize,
    f: impl Fn(u64, usize) -> (usize, usize, f64),
) {
    for seed in 0..3 {
        for i in 0..iterations {
            let (crashes, exits, mttf) = f(seed, i);
            let beta = arm.method.beta(i, iterations);
            out.push(rec(&arm.label, seed, i, beta, (crashes, exits), mttf));
        }
    }
}

/// [`fill_exits`] without envelope exits: `f` gives (crashes, MTTF).
fn fill(
    out: &mut Vec<IterationRecord>,
    arm: &Arm,
    iterations: usize,
    f: impl Fn(u64, usize) -> (usize, f64),
) {
    fill_exits(out, arm, iterations, |s, i| {
        let (c, m) = f(s, i);
        (c, 0, m)
    });
}

/// The comparisons of `claim`'s results, in order.
fn comparisons(results: &[ClaimResult], claim: u8) -> Vec<Option<Comparison>> {
    results
        .iter()
        .filter(|r| r.claim == claim)
        .map(|r| r.comparison)
        .collect()
}

fn verdicts(results: &[ClaimResult], claim: u8) -> Vec<Verdict> {
    results
        .iter()
        .filter(|r| r.claim == claim)
        .map(|r| r.verdict)
        .collect()
}

fn one(results: &[ClaimResult], claim: u8) -> &ClaimResult {
    let rs: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == claim).collect();
    assert_eq!(rs.len(), 1, "one result for claim {claim}: {results:#?}");
    rs[0]
}

/// PLATO safe and good, DAgger and coaching crashing once the learner acts
/// and learning slower: claims 1 to 4 hold.
fn forest_records(a: &[Arm], iterations: usize) -> Vec<IterationRecord> {
    let mut r = Vec::new();
    fill(&mut r, &a[0], iterations, |s, i| {
        (
            usize::from(i == 2 && s == 1),
            25.0 + 10.0 * i as f64 + s as f64,
        )
    });
    for arm in &a[1..] {
        fill(&mut r, arm, iterations, |s, i| {
            let beta = arm.method.beta(i, iterations);
            let crashes = (8.0 * (1.0 - beta)).round() as usize + s as usize;
            (crashes, 10.0 + 5.0 * i as f64 + s as f64)
        });
    }
    r
}

#[test]
fn claims_one_to_four_and_nine_pass_on_records_made_to_hold() {
    let a = arms("forest", 4, FOREST, "");
    let results = check_claims(&a, &forest_records(&a, 4));
    assert_eq!(verdicts(&results, 1), [Verdict::Pass]);
    assert_eq!(verdicts(&results, 2), [Verdict::Pass, Verdict::Pass]);
    assert_eq!(verdicts(&results, 3), [Verdict::Pass, Verdict::Pass]);
    assert_eq!(verdicts(&results, 4), [Verdict::Pass, Verdict::Pass]);
    assert_eq!(verdicts(&results, 9), [Verdict::Pass, Verdict::Pass]);
    let better = Some(Comparison::Better);
    for claim in [3, 4, 9] {
        assert_eq!(
            comparisons(&results, claim),
            [better, better],
            "claim {claim}"
        );
    }
    // One-sample claims have no comparison.
    assert_eq!(comparisons(&results, 1), [None]);
    // Only the claims that apply to a plain forest experiment.
    let ids: Vec<u8> = results.iter().map(|r| r.claim).collect();
    assert_eq!(ids, [1, 2, 2, 3, 3, 4, 4, 9, 9], "{results:#?}");
    let c1 = one(&results, 1);
    // One crash in 3 seeds x 3 iterations of 2 min: 1/9 per 2 min.
    assert!((c1.numbers[0].interval.mean - 1.0 / 9.0).abs() < 1e-9);
    assert!(c1.evidence.contains("per 2 min"), "{}", c1.evidence);
    assert!(
        c1.evidence.contains("1 crashes + 0 envelope exits"),
        "{}",
        c1.evidence
    );
    // MTTFs come with the share of capped flights, comparisons with the
    // margin.
    let c3 = results.iter().find(|r| r.claim == 3).expect("claim 3");
    assert_eq!(c3.subject, "plato(lambda=10)");
    assert_eq!(c3.against.as_deref(), Some("dagger(one_zero)"));
    assert!(
        c3.evidence.contains("% of flights at the cap"),
        "{}",
        c3.evidence
    );
    assert!(
        c3.evidence
            .contains("margin m = 10 % of dagger(one_zero)'s mean"),
        "{}",
        c3.evidence
    );
    assert!(
        c3.numbers
            .iter()
            .take(2)
            .all(|q| q.capped_fraction == Some(0.0))
    );
    // Claim 4 reports the first passages, descriptively.
    let c4 = results.iter().find(|r| r.claim == 4).expect("claim 4");
    assert!(c4.evidence.contains("first passage"), "{}", c4.evidence);
    assert!(
        c4.evidence.contains("plato(lambda=10) at iteration"),
        "{}",
        c4.evidence
    );
}

#[test]
fn claims_one_to_four_fail_when_plato_crashes_and_is_worse() {
    let a = arms("forest", 4, FOREST, "");
    let mut r = Vec::new();
    // PLATO: 3 crashes per iteration, worse and slower than the baselines.
    fill(&mut r, &a[0], 4, |s, i| {
        (3 + s as usize, 5.0 + i as f64 + s as f64)
    });
    for arm in &a[1..] {
        // Baselines crash *less* as beta drops.
        fill(&mut r, arm, 4, |s, i| {
            let beta = arm.method.beta(i, 4);
            ((6.0 * beta).round() as usize + s as usize, 40.0 + s as f64)
        });
    }
    let results = check_claims(&a, &r);
    assert_eq!(verdicts(&results, 1), [Verdict::Fail]);
    assert_eq!(verdicts(&results, 2), [Verdict::Fail, Verdict::Fail]);
    let worse = Some(Comparison::Worse);
    for claim in [3, 4, 9] {
        assert_eq!(
            verdicts(&results, claim),
            [Verdict::Fail, Verdict::Fail],
            "claim {claim}"
        );
        assert_eq!(
            comparisons(&results, claim),
            [worse, worse],
            "claim {claim}"
        );
    }
}

#[test]
fn close_calls_are_inconclusive_not_comparable() {
    let a = arms("forest", 4, FOREST, "");
    let mut r = Vec::new();
    // Failure rate mean 2/3 per 2 min but very different between seeds.
    fill(&mut r, &a[0], 4, |s, _| {
        (if s == 0 { 2 } else { 0 }, 20.0 + s as f64)
    });
    // DAgger within noise of PLATO, but the noise reaches past the 10 %
    // margin: not "comparable" (this used to pass because the interval
    // reached 0).
    fill(&mut r, &a[1], 4, |s, _| {
        (0, 20.0 + [2.0, -1.5, 0.5][s as usize])
    });
    let results = check_claims(&a, &r);
    assert_eq!(verdicts(&results, 1), [Verdict::Inconclusive]);
    let c3: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == 3).collect();
    assert_eq!(c3[0].comparison, Some(Comparison::Inconclusive));
    assert_eq!(c3[0].verdict, Verdict::Inconclusive, "{}", c3[0].evidence);
    // Coaching has no records at all.
    assert_eq!(c3[1].verdict, Verdict::NotApplicable);
    assert_eq!(c3[1].comparison, None);
    assert!(
        c3[1].evidence.contains("no records of coaching"),
        "{}",
        c3[1].evidence
    );
}

#[test]
fn missing_methods_seeds_and_iterations_are_not_applicable() {
    // No PLATO, no coaching.
    let a = arms(
        "forest",
        3,
        "[[methods]]\nkind = \"dagger\"\nschedule = \"one_zero\"\n",
        "",
    );
    let results = check_claims(&a, &[]);
    for claim in 1..=4 {
        assert!(
            verdicts(&results, claim)
                .iter()
                .all(|v| *v == Verdict::NotApplicable),
            "claim {claim}: {results:#?}"
        );
    }
    assert!(one(&results, 1).evidence.contains("no PLATO"));
    // One seed only: no interval.
    let a = arms("forest", 4, FOREST, "");
    let r: Vec<IterationRecord> = forest_records(&a, 4)
        .into_iter()
        .filter(|r| r.seed == 0)
        .collect();
    let results = check_claims(&a, &r);
    assert_eq!(verdicts(&results, 1), [Verdict::NotApplicable]);
    assert!(one(&results, 1).evidence.contains("at least 2 seeds"));
    // An incomplete run: no final iteration.
    let r: Vec<IterationRecord> = forest_records(&a, 4)
        .into_iter()
        .filter(|r| r.iteration < 3)
        .collect();
    let results = check_claims(&a, &r);
    assert!(
        verdicts(&results, 3)
            .iter()
            .all(|v| *v == Verdict::NotApplicable)
    );
    assert!(
        results
            .iter()
            .any(|r| r.evidence.contains("final iteration 3"))
    );
}

/// Switching records: PLATO one failure after the switch (seed 0,
/// iteration 3), the mixtures `6 + seed` crashes per iteration from the
/// switch (iteration 2) on.
fn switching_records(a: &[Arm]) -> Vec<IterationRecord> {
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, |s, i| {
        (usize::from(i == 3 && s == 0), 30.0)
    });
    for arm in &a[1..] {
        fill(&mut r, arm, 4, |s, i| {
            (if i >= 2 { 6 + s as usize } else { 0 }, 30.0)
        });
    }
    r
}

#[test]
fn switching_claim_holds_fails_or_is_out_of_reach() {
    // The switching kind: canyon for iterations 0-1, forest from 2 on.
    let a = arms("switching", 4, FOREST, "");
    assert_eq!(a[0].trainer.switch.map(|s| s.at_iteration), Some(2));
    let results = check_claims(&a, &switching_records(&a));
    let parts: Vec<String> = results
        .iter()
        .filter(|r| r.claim == 5)
        .map(ClaimResult::id)
        .collect();
    assert_eq!(parts, ["5a", "5b", "5b"]);
    assert_eq!(verdicts(&results, 5), [Verdict::Pass; 3]);
    let better = Some(Comparison::Better);
    assert_eq!(comparisons(&results, 5), [None, better, better]);
    let c5: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == 5).collect();
    assert!(
        c5[0].evidence.contains("iterations 2..=3"),
        "{}",
        c5[0].evidence
    );
    assert!(
        c5[2].evidence.contains("iterations 2..=3"),
        "{}",
        c5[2].evidence
    );
    // Every arm `seed` crashes per iteration: PLATO's own rate (0, 1, 2)
    // reaches 1 (5a INCONCLUSIVE) and it fails no less than the mixtures
    // (5b LEVEL, which does not hold).
    let mut r = Vec::new();
    for arm in &a {
        fill(&mut r, arm, 4, |s, _| (s as usize, 30.0));
    }
    let results = check_claims(&a, &r);
    assert_eq!(
        verdicts(&results, 5),
        [Verdict::Inconclusive, Verdict::Fail, Verdict::Fail]
    );
    let level = Some(Comparison::Level);
    assert_eq!(comparisons(&results, 5), [None, level, level]);
    // plato-world's distance-based switching track (a library user's
    // configuration): 2 m/s x 120 s = 240 m per iteration, so a 480 m
    // canyon switches at iteration 2 as well.
    let track = |canyon_length: f64| -> Vec<Arm> {
        let mut a = arms("forest", 4, FOREST, "");
        for arm in &mut a {
            arm.trainer.world = plato_world::WorldConfig::Switching(plato_world::SwitchingConfig {
                canyon_length,
                forest_length: 240.0,
                ..plato_world::SwitchingConfig::default()
            });
        }
        a
    };
    assert_eq!(
        verdicts(&check_claims(&track(480.0), &switching_records(&a)), 5),
        [Verdict::Pass; 3]
    );
    // A canyon longer than the whole training flight.
    let results = check_claims(&track(5000.0), &r);
    assert_eq!(verdicts(&results, 5), [Verdict::NotApplicable]);
    assert!(
        one(&results, 5)
            .evidence
            .contains("never reaches the forest")
    );
    // Not a switching world: claim 5 is not listed.
    let a = arms("forest", 4, FOREST, "");
    assert!(verdicts(&check_claims(&a, &r), 5).is_empty());
}

const LAMBDAS: &str = r#"
[[methods]]
kind = "plato"
lambda = 1.0

[[methods]]
kind = "plato"
lambda = 10.0

[[methods]]
kind = "plato"
lambda = 100.0
"#;

#[test]
fn lambda_claim_holds_for_level_arms_and_not_for_worse_or_noisy_ones() {
    let a = arms("forest", 3, LAMBDAS, "");
    let mut r = Vec::new();
    for (k, arm) in a.iter().enumerate() {
        fill(&mut r, arm, 3, |s, _| (0, 40.0 + 2.0 * k as f64 + s as f64));
    }
    // Best lambda = 100 (45 s on average); the others 4 and 2 s below it
    // in every seed: significantly below, but within the 4.5 s margin.
    let results = check_claims(&a, &r);
    assert_eq!(verdicts(&results, 6), [Verdict::Pass, Verdict::Pass]);
    let level = Some(Comparison::Level);
    assert_eq!(comparisons(&results, 6), [level, level]);
    let c6: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == 6).collect();
    assert_eq!(c6[0].subject, "plato(lambda=1)");
    assert_eq!(c6[0].against.as_deref(), Some("plato(lambda=100)"));
    assert!(c6[0].evidence.contains("works if LEVEL or BETTER"));
    // Claims 3 and 4 need a baseline; the other PLATO arms are none.
    assert_eq!(verdicts(&results, 3), [Verdict::NotApplicable]);
    assert_eq!(verdicts(&results, 4), [Verdict::NotApplicable]);
    // One lambda far below the best.
    let mut r = Vec::new();
    for (k, arm) in a.iter().enumerate() {
        let base = if k == 2 { 10.0 } else { 40.0 };
        fill(&mut r, arm, 3, |s, _| (0, base + s as f64 * 0.5));
    }
    let results = check_claims(&a, &r);
    let c6: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == 6).collect();
    assert_eq!(c6.len(), 2);
    let low = c6
        .iter()
        .find(|r| r.subject == "plato(lambda=100)")
        .expect("lambda = 100 compared with the best");
    assert_eq!(low.comparison, Some(Comparison::Worse));
    assert_eq!(low.verdict, Verdict::Fail);
    // Below the best on average and too noisy to tell: this used to count
    // as working (the interval reached 0); it reaches past the margin too.
    let mut r = Vec::new();
    for (k, arm) in a.iter().enumerate() {
        fill(&mut r, arm, 3, |s, _| {
            let noisy = [10.0, 58.0, 20.0][s as usize];
            (0, if k == 2 { noisy } else { 40.0 + s as f64 })
        });
    }
    let results = check_claims(&a, &r);
    let noisy = results
        .iter()
        .find(|r| r.claim == 6 && r.subject == "plato(lambda=100)")
        .expect("lambda = 100");
    assert_eq!(noisy.comparison, Some(Comparison::Inconclusive));
    assert_eq!(noisy.verdict, Verdict::Inconclusive, "{}", noisy.evidence);
}

const FULL_STATE: &str = r#"
[[methods]]
kind = "plato"
lambda = 10.0

[[methods]]
kind = "plato"
lambda = 10.0
observation = "full_state"
"#;

#[test]
fn full_state_claim_passes_fails_and_sees_censoring() {
    let a = arms("forest", 3, FULL_STATE, "");
    let with = |obs: f64, full: f64| {
        let mut r = Vec::new();
        fill(&mut r, &a[0], 3, |s, _| (0, obs + s as f64));
        fill(&mut r, &a[1], 3, |s, _| (0, full + 2.0 * s as f64));
        check_claims(&a, &r)
    };
    let c7 = with(40.0, 20.0);
    assert_eq!(one(&c7, 7).verdict, Verdict::Pass);
    assert_eq!(one(&c7, 7).comparison, Some(Comparison::Better));
    assert_eq!(one(&with(20.0, 40.0), 7).verdict, Verdict::Fail);
    // Equal within the margin, not better: does not hold.
    let c7 = with(30.0, 29.5);
    assert_eq!(one(&c7, 7).comparison, Some(Comparison::Level));
    assert_eq!(one(&c7, 7).verdict, Verdict::Fail);
    // Every flight at the cap: LEVEL on restricted means, INCONCLUSIVE.
    let capped = with(100.0, 100.0);
    let c7 = one(&capped, 7);
    assert_eq!(c7.comparison, Some(Comparison::Level));
    assert_eq!(c7.verdict, Verdict::Inconclusive);
    assert!(c7.evidence.contains("censored"), "{}", c7.evidence);
    assert!(
        c7.evidence.contains("restricted means to 60 s"),
        "{}",
        c7.evidence
    );
    assert_eq!(c7.numbers[0].capped_fraction, Some(1.0));
    assert!(
        verdicts(&capped, 6).is_empty(),
        "one lambda: no lambda claim"
    );
}

#[test]
fn mpc_gps_claim_passes_or_is_inconclusive() {
    let methods = "[[methods]]\nkind = \"plato\"\nlambda = 10.0\n\n[[methods]]\nkind = \"mpc_gps\"\nlambda = 10.0\nconditions = 2\n";
    let a = arms("forest", 3, methods, "");
    let with = |gps: [f64; 3]| {
        let mut r = Vec::new();
        fill(&mut r, &a[0], 3, |s, _| (0, 30.0 + s as f64));
        fill(&mut r, &a[1], 3, |s, _| (0, gps[s as usize]));
        check_claims(&a, &r)
    };
    let c8 = with([10.0, 12.0, 11.0]);
    assert_eq!(one(&c8, 8).verdict, Verdict::Pass);
    assert_eq!(one(&c8, 8).comparison, Some(Comparison::Better));
    assert_eq!(
        one(&with([10.0, 50.0, 20.0]), 8).verdict,
        Verdict::Inconclusive
    );
    let c8 = with([40.0, 41.0, 42.0]);
    assert_eq!(one(&c8, 8).verdict, Verdict::Fail);
    assert_eq!(one(&c8, 8).comparison, Some(Comparison::Worse));
    // MPC-GPS is no baseline of claims 3 and 4.
    assert_eq!(verdicts(&c8, 3), [Verdict::NotApplicable]);
}

#[test]
fn markdown_table_has_one_escaped_row_per_result() {
    let a = arms("forest", 4, FOREST, "");
    let results = check_claims(&a, &forest_records(&a, 4));
    let md = markdown_table(&results);
    assert_eq!(md.lines().count(), 2 + results.len());
    assert!(md.starts_with("| # | claim | subject | comparison | verdict | evidence |"));
    assert!(md.contains("| BETTER | **PASS** |"), "{md}");
    // One-sample claims have no comparison.
    assert!(md.contains("| - | **PASS** |"), "{md}");
    let mut odd = results[0].clone();
    odd.subject = "a|b".into();
    assert!(markdown_table(&[odd]).contains("a\\|b"));
}

#[test]
fn comparison_table_has_a_row_per_claim_and_a_column_per_arm() {
    let a = arms("forest", 4, FOREST, "");
    let results = check_claims(&a, &forest_records(&a, 4));
    let t = comparison_table(&results);
    let lines: Vec<&str> = t.lines().collect();
    assert_eq!(
        lines[0],
        "| claim | alone | dagger(one_zero) | coaching(linear_full,lambda=10) |"
    );
    assert_eq!(lines[1], "|---|---|---|---|");
    // Claims 1, 2 (DAgger), 2 (coaching), 3, 4, 9.
    assert_eq!(lines.len(), 2 + 6, "{t}");
    assert_eq!(
        lines[2],
        "| 1 under 1 failure / 2 min: plato(lambda=10) | PASS ✓ |  |  |"
    );
    assert!(
        t.contains(
            "| 3 final MTTF better or comparable: plato(lambda=10) |  | BETTER ✓ | BETTER ✓ |"
        ),
        "{t}"
    );
    // A claim that does not hold has no mark.
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, |s, _| (0, 30.0 + s as f64));
    for arm in &a[1..] {
        fill(&mut r, arm, 4, |s, _| (0, 30.0 + s as f64));
    }
    let t = comparison_table(&check_claims(&a, &r));
    assert!(
        t.contains("| 4 learns faster (MTTF area): plato(lambda=10) |  | LEVEL | LEVEL |"),
        "{t}"
    );
    assert!(
        t.contains(
            "| 3 final MTTF better or comparable: plato(lambda=10) |  | LEVEL ✓ | LEVEL ✓ |"
        ),
        "{t}"
    );
}

fn write_hand_folder(dir: &Path) {
    let text = toml("forest", 4, FOREST, "");
    std::fs::write(dir.join(CONFIG_FILE), text).expect("write toml");
    let a = arms("forest", 4, FOREST, "");
    plato_experiments::write_records(dir, &forest_records(&a, 4)).expect("write records");
}

#[test]
fn folder_errors_name_the_file() {
    let dir = scratch("claims-errors");
    let missing = dir.join("nothing-here");
    let e = check_dir(&missing).expect_err("missing folder");
    assert!(matches!(e, ExperimentError::Io { .. }));
    assert!(e.to_string().contains(JSONL_FILE), "{e}");
    // Records but no experiment file.
    let a = arms("forest", 4, FOREST, "");
    plato_experiments::write_records(&dir, &forest_records(&a, 4)).expect("write");
    let e = check_dir(&dir).expect_err("no config");
    assert!(e.to_string().contains(CONFIG_FILE), "{e}");
    // A corrupt experiment file.
    std::fs::write(dir.join(CONFIG_FILE), "name = [").expect("write");
    let e = check_dir(&dir).expect_err("corrupt toml");
    assert!(e.to_string().contains(CONFIG_FILE), "{e}");
    // A corrupt record line before the last.
    write_hand_folder(&dir);
    let jsonl = dir.join(JSONL_FILE);
    let text = std::fs::read_to_string(&jsonl).expect("read");
    std::fs::write(&jsonl, format!("{{broken\n{text}")).expect("write");
    let e = check_dir(&dir).expect_err("corrupt records");
    assert!(e.to_string().contains(JSONL_FILE), "{e}");
}

#[test]
fn a_hand_written_folder_is_checked_and_claims_md_written() {
    let dir = scratch("claims-hand");
    write_hand_folder(&dir);
    let report = write_claims(&dir).expect("checked");
    assert_eq!(report.count(Verdict::Fail), 0, "{}", report.to_text());
    assert_eq!(report.count(Verdict::Pass), 9);
    assert_eq!(report.count_comparison(Comparison::Better), 6);
    let md = std::fs::read_to_string(dir.join(CLAIMS_FILE)).expect("claims.md");
    assert_eq!(md, report.to_markdown());
    assert!(md.contains(&markdown_table(&report.results)));
    assert!(md.contains(&comparison_table(&report.results)));
    let tally = "claims: 9 PASS, 0 FAIL, 0 INCONCLUSIVE, 0 N/A; \
                 comparisons: 6 BETTER, 0 LEVEL, 0 WORSE, 0 INCONCLUSIVE";
    assert!(report.to_text().contains(tally), "{}", report.to_text());
    assert!(md.contains(tally), "{md}");
    assert!(md.contains("margin of 10 %"), "{md}");
}

#[test]
fn resolved_json_is_enough_without_the_experiment_file() {
    let dir = scratch("claims-resolved");
    let a = arms("forest", 4, FOREST, "");
    plato_experiments::write_records(&dir, &forest_records(&a, 4)).expect("write");
    let json = serde_json::to_string_pretty(&a).expect("serialise arms");
    std::fs::write(dir.join(RESOLVED_FILE), json).expect("write");
    let report = check_dir(&dir).expect("checked");
    assert_eq!(report.count(Verdict::Pass), 9, "{}", report.to_text());
    assert!(report.config_file.ends_with(RESOLVED_FILE));
    std::fs::write(dir.join(RESOLVED_FILE), "[{\"label\": 3}]").expect("write");
    let e = check_dir(&dir).expect_err("corrupt json");
    assert!(e.to_string().contains(RESOLVED_FILE), "{e}");
}

#[test]
fn claims_flag_parses_and_is_refused_where_it_would_train() {
    let a = CliArgs::parse(["--claims", "results/x"]).expect("parses");
    assert_eq!(a.claims.as_deref(), Some(Path::new("results/x")));
    let e = a
        .apply(Experiment::from_toml_str(&tiny_toml(TWO_METHODS), "tiny").expect("valid"))
        .expect_err("refused");
    assert!(e.to_string().contains("--claims"), "{e}");
    assert!(CliArgs::parse(["--claims"]).is_err());
    let a = CliArgs::parse(["--claims", "results/x", "--primary", "plato trust"]).expect("parses");
    assert_eq!(a.primary.as_deref(), Some("plato trust"));
    let e = CliArgs::parse(["--primary", "plato"]).expect_err("--primary needs --claims");
    assert!(e.to_string().contains("--primary"), "{e}");
    assert_eq!(claims_file_name(None), CLAIMS_FILE);
    assert_eq!(
        claims_file_name(Some("plato(trust, 16 nats)")),
        "claims.plato_trust__16_nats_.md"
    );
}

#[test]
fn a_tiny_run_is_checked_end_to_end() {
    let dir = scratch("claims-run");
    let experiment = Experiment::from_toml_str(&tiny_toml(TWO_METHODS), "tiny")
        .expect("valid")
        .with_output(&dir);
    run(&experiment, &quiet(false)).expect("tiny run");
    let report = write_claims(&dir).expect("checked");
    assert_eq!(report.records, 2 * 2 * 2);
    assert!(report.config_file.ends_with(CONFIG_FILE));
    assert!(report.unknown_methods.is_empty());
    // PLATO vs DAgger in a forest: claims 1, 2 (DAgger and coaching), 3,
    // 4, 9.
    let claims: Vec<u8> = report.results.iter().map(|r| r.claim).collect();
    assert_eq!(claims, [1, 2, 2, 3, 4, 9]);
    // No coaching arm.
    assert_eq!(report.results[2].verdict, Verdict::NotApplicable);
    // Claims 1, 3, 4 and 9 are decided (2 seeds, complete run, every
    // record with flight time).
    for i in [0, 3, 4, 5] {
        let r = &report.results[i];
        assert_ne!(r.verdict, Verdict::NotApplicable, "{}", report.to_text());
        assert!(!r.numbers.is_empty());
    }
    for r in &report.results[3..] {
        assert!(r.comparison.is_some(), "{}", report.to_text());
    }
    let md = std::fs::read_to_string(dir.join(CLAIMS_FILE)).expect("claims.md");
    assert!(md.contains("| 3 |"), "{md}");
    println!("{}", report.to_text());
}
