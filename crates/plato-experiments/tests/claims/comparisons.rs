//! Claims 3 (final MTTF better or comparable) and 4 (learns faster) on
//! records built so that the interval of the paired difference sits at
//! each edge of the four-way verdict, and the censoring rule.

use plato_algos::student_t_quantile;
use plato_experiments::Comparison;

use super::*;

const PLATO_AND_SUPERVISED: &str = r#"
[[methods]]
kind = "plato"
lambda = 10.0

[[methods]]
kind = "supervised"
"#;

/// Supervised flies 40 s in every seed and iteration (mean 40 s, so the
/// 10 % margin is exactly 4 s); PLATO flies `40 + mu + spread·(s − 1)` s
/// in seed `s` at every iteration. Claims 3 and 4 then see the same
/// paired difference `mu + spread·(s − 1)`.
fn at(mu: f64, spread: f64) -> Vec<ClaimResult> {
    let a = arms("forest", 4, PLATO_AND_SUPERVISED, "");
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, |s, _| {
        (0, 40.0 + mu + spread * (s as f64 - 1.0))
    });
    fill(&mut r, &a[1], 4, |_, _| (0, 40.0));
    check_claims(&a, &r)
}

/// Half-width of the 95 % interval of `{−k, 0, k}` (3 seeds).
fn half_width(k: f64) -> f64 {
    student_t_quantile(0.975, 2.0) * k / 3f64.sqrt()
}

/// The comparison and verdicts of claims 3 and 4 (one result each).
fn outcome(results: &[ClaimResult]) -> (Comparison, Verdict, Comparison, Verdict) {
    let (c3, c4) = (one(results, 3), one(results, 4));
    let c = |r: &ClaimResult| r.comparison.expect("a comparison");
    (c(c3), c3.verdict, c(c4), c4.verdict)
}

#[test]
fn better_just_above_zero_and_level_just_below() {
    let h = half_width(1.0);
    // Lower end 1e-6 s above 0: both claims hold.
    let r = at(h + 1e-6, 1.0);
    let d = &one(&r, 3).numbers[2].interval;
    assert!((d.lower() - 1e-6).abs() < 1e-9, "{d:?}");
    use Comparison::*;
    assert_eq!(outcome(&r), (Better, Verdict::Pass, Better, Verdict::Pass));
    // Lower end 1e-6 s below 0: comparable, not faster.
    let r = at(h - 1e-6, 1.0);
    assert_eq!(outcome(&r), (Level, Verdict::Pass, Level, Verdict::Fail));
    let c4 = one(&r, 4);
    assert!(
        c4.evidence.contains("holds only if BETTER"),
        "{}",
        c4.evidence
    );
}

#[test]
fn identical_arms_are_level_and_a_tie_is_not_faster() {
    // Zero-width interval at 0 exactly.
    use Comparison::*;
    let r = at(0.0, 0.0);
    assert_eq!(outcome(&r), (Level, Verdict::Pass, Level, Verdict::Fail));
    let c3 = one(&r, 3);
    assert!(
        c3.evidence
            .contains("margin m = 10 % of supervised's mean = 4.0 s: LEVEL"),
        "{}",
        c3.evidence
    );
    // The margin is a number too.
    assert_eq!(c3.numbers[3].interval.mean, 4.0);
}

#[test]
fn level_just_inside_the_margin_and_inconclusive_just_outside() {
    use Comparison::*;
    let h = half_width(3.0);
    // Lower end 1e-6 s above −m = −4 s, upper end far above 0.
    let r = at(h - 4.0 + 1e-6, 3.0);
    let d = &one(&r, 3).numbers[2].interval;
    assert!((d.lower() + 4.0 - 1e-6).abs() < 1e-9, "{d:?}");
    assert!(d.upper() > 0.0);
    assert_eq!(outcome(&r), (Level, Verdict::Pass, Level, Verdict::Fail));
    // 1e-6 s below −m: the records cannot tell comparable from worse.
    let r = at(h - 4.0 - 1e-6, 3.0);
    assert_eq!(
        outcome(&r),
        (
            Inconclusive,
            Verdict::Inconclusive,
            Inconclusive,
            Verdict::Inconclusive
        )
    );
    // Significantly worse by less than the margin: still comparable.
    let r = at(-3.5, 0.0);
    assert_eq!(outcome(&r), (Level, Verdict::Pass, Level, Verdict::Fail));
    // Exactly −m in every seed: worse.
    let r = at(-4.0, 0.0);
    assert_eq!(outcome(&r), (Worse, Verdict::Fail, Worse, Verdict::Fail));
}

#[test]
fn worse_just_below_zero_and_inconclusive_just_above() {
    use Comparison::*;
    let h = half_width(3.0);
    // Upper end 1e-6 s below 0, lower end far below −m.
    let r = at(-h - 1e-6, 3.0);
    let d = &one(&r, 3).numbers[2].interval;
    assert!((d.upper() + 1e-6).abs() < 1e-9, "{d:?}");
    assert_eq!(outcome(&r), (Worse, Verdict::Fail, Worse, Verdict::Fail));
    // 1e-6 s above 0: inconclusive (it used to pass claim 3 with PLATO's
    // mean 7 s below the baseline).
    let r = at(-h + 1e-6, 3.0);
    assert_eq!(
        outcome(&r),
        (
            Inconclusive,
            Verdict::Inconclusive,
            Inconclusive,
            Verdict::Inconclusive
        )
    );
}

#[test]
fn learning_faster_is_the_area_under_the_curve() {
    let a = arms("forest", 4, PLATO_AND_SUPERVISED, "");
    let curve = |fast: usize| {
        move |s: u64, i: usize| {
            let mttf = if i >= fast {
                40.0
            } else {
                10.0 * (i + 1) as f64
            };
            (0, mttf + s as f64)
        }
    };
    // PLATO at 40 s from iteration 0, supervised only at the end: the same
    // final MTTF (claim 3 LEVEL), a larger area (claim 4 BETTER).
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, curve(0));
    fill(&mut r, &a[1], 4, curve(3));
    let results = check_claims(&a, &r);
    use Comparison::*;
    assert_eq!(
        outcome(&results),
        (Level, Verdict::Pass, Better, Verdict::Pass)
    );
    let c4 = one(&results, 4);
    assert!(
        c4.evidence.contains("mean MTTF over iterations 0..=3"),
        "{}",
        c4.evidence
    );
    // 80 % of 41 s = 32.8 s: PLATO at iteration 0, supervised at 3.
    assert!(
        c4.evidence
            .contains("plato(lambda=10) at iteration 0, supervised at iteration 3"),
        "{}",
        c4.evidence
    );
    // The other way round: slower.
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, curve(3));
    fill(&mut r, &a[1], 4, curve(0));
    let results = check_claims(&a, &r);
    assert_eq!(
        outcome(&results),
        (Level, Verdict::Pass, Worse, Verdict::Fail)
    );
    // An incomplete curve (iteration 1 missing in every seed) is N/A.
    let r: Vec<IterationRecord> = r.into_iter().filter(|r| r.iteration != 1).collect();
    let results = check_claims(&a, &r);
    assert_eq!(one(&results, 4).verdict, Verdict::NotApplicable);
    assert!(one(&results, 4).evidence.contains("every iteration 0..=3"));
}

/// Claim 3 with PLATO at `plato` s and supervised at `base` s in every
/// seed, and `capped` of PLATO's 5 final flights at the cap.
fn censored(plato: f64, base: f64, capped: usize) -> ClaimResult {
    let a = arms("forest", 4, PLATO_AND_SUPERVISED, "");
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, |_, _| (0, plato));
    fill(&mut r, &a[1], 4, |_, _| (0, base));
    for x in r
        .iter_mut()
        .filter(|x| x.iteration == 3 && x.method == a[0].label)
    {
        x.eval_flight_times_s = vec![x.mttf_s; 5];
        x.eval_completed = capped;
    }
    one(&check_claims(&a, &r), 3).clone()
}

#[test]
fn a_level_on_censored_mttfs_is_inconclusive_a_better_still_passes() {
    // 1 of 5 flights (20 %) at the cap: not censored.
    let c = censored(50.0, 50.0, 1);
    assert_eq!(c.comparison, Some(Comparison::Level));
    assert_eq!(c.verdict, Verdict::Pass);
    assert!(!c.evidence.contains("censored"), "{}", c.evidence);
    assert!(
        c.evidence.contains("20 % of flights at the cap"),
        "{}",
        c.evidence
    );
    // 2 of 5 (40 %): censored, restricted means, the LEVEL decides nothing.
    let c = censored(50.0, 50.0, 2);
    assert_eq!(c.comparison, Some(Comparison::Level));
    assert_eq!(c.verdict, Verdict::Inconclusive);
    assert!(
        c.evidence.contains(
            "censored: plato(lambda=10) (the better arm) has 40 % of its flights at the 60 s cap"
        ),
        "{}",
        c.evidence
    );
    assert!(
        c.evidence.contains("restricted means to 60 s"),
        "{}",
        c.evidence
    );
    // PLATO at the cap, supervised far below: a real difference of
    // restricted means.
    let c = censored(60.0, 30.0, 5);
    assert_eq!(c.comparison, Some(Comparison::Better));
    assert_eq!(c.verdict, Verdict::Pass);
    assert!(c.evidence.contains("censored"), "{}", c.evidence);
    // Only the better arm counts: the baseline capped, PLATO better.
    let a = arms("forest", 4, PLATO_AND_SUPERVISED, "");
    let mut r = Vec::new();
    fill(&mut r, &a[0], 4, |s, _| (0, 45.0 + s as f64));
    fill(&mut r, &a[1], 4, |s, _| (0, 44.0 + s as f64));
    for x in r.iter_mut().filter(|x| x.method == a[1].label) {
        x.eval_completed = 4;
    }
    let results = check_claims(&a, &r);
    assert!(!one(&results, 3).evidence.contains("censored"));
}
