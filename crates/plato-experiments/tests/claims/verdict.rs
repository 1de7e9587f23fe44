//! The verdict rules at their exact edges: intervals touching 0 and
//! touching minus the margin, both senses, the one-sample test and the
//! claim-level verdict.

use plato_algos::Interval;
use plato_experiments::Verdict;
use plato_experiments::{
    Accept, Comparison, NON_INFERIORITY_MARGIN, Sense, claim_verdict, compare, one_sample,
};

/// The interval `[lo, hi]` (exact for the dyadic values used here).
fn iv(lo: f64, hi: f64) -> Interval {
    Interval {
        n: 3,
        mean: (lo + hi) / 2.0,
        std: 1.0,
        half_width: Some((hi - lo) / 2.0),
    }
}

const UP: Sense = Sense::HigherIsBetter;
const DOWN: Sense = Sense::LowerIsBetter;

#[test]
fn the_margin_is_ten_percent() {
    assert_eq!(NON_INFERIORITY_MARGIN, 0.10);
}

#[test]
fn better_needs_the_lower_end_strictly_above_zero() {
    assert_eq!(compare(&iv(0.5, 2.5), 1.0, UP), Comparison::Better);
    // A lower end just above 0 (2^-20, exact).
    let tiny = 1.0 / 1_048_576.0;
    assert_eq!(iv(tiny, 2.0).lower(), tiny);
    assert_eq!(compare(&iv(tiny, 2.0), 1.0, UP), Comparison::Better);
    // Touching 0: not better, but non-inferior.
    assert_eq!(compare(&iv(0.0, 2.0), 1.0, UP), Comparison::Level);
    // A zero-width interval at 0 (identical arms): LEVEL.
    assert_eq!(compare(&iv(0.0, 0.0), 1.0, UP), Comparison::Level);
}

#[test]
fn level_needs_the_lower_end_strictly_above_minus_the_margin() {
    assert_eq!(compare(&iv(-0.5, 1.5), 1.0, UP), Comparison::Level);
    // Touching −m with the interval reaching 0: inconclusive.
    assert_eq!(compare(&iv(-1.0, 1.0), 1.0, UP), Comparison::Inconclusive);
    assert_eq!(compare(&iv(-1.5, 0.5), 1.0, UP), Comparison::Inconclusive);
    // Significantly below 0 but inside the margin: non-inferior.
    assert_eq!(compare(&iv(-0.75, -0.25), 1.0, UP), Comparison::Level);
    // Touching −m entirely below 0: worse.
    assert_eq!(compare(&iv(-1.0, -0.25), 1.0, UP), Comparison::Worse);
}

#[test]
fn worse_needs_the_upper_end_strictly_below_zero() {
    assert_eq!(compare(&iv(-3.0, -0.5), 1.0, UP), Comparison::Worse);
    // Touching 0 from below with the lower end past −m: inconclusive.
    assert_eq!(compare(&iv(-2.0, 0.0), 1.0, UP), Comparison::Inconclusive);
    // … and inside the margin: level.
    assert_eq!(compare(&iv(-2.0, 0.0), 3.0, UP), Comparison::Level);
}

#[test]
fn lower_is_better_mirrors_the_interval() {
    assert_eq!(compare(&iv(-2.5, -0.5), 1.0, DOWN), Comparison::Better);
    // Upper end touching 0: not better.
    assert_eq!(compare(&iv(-2.0, 0.0), 1.0, DOWN), Comparison::Level);
    // Upper end touching +m: inconclusive.
    assert_eq!(compare(&iv(-1.0, 1.0), 1.0, DOWN), Comparison::Inconclusive);
    assert_eq!(compare(&iv(0.25, 0.75), 1.0, DOWN), Comparison::Level);
    assert_eq!(compare(&iv(0.25, 1.0), 1.0, DOWN), Comparison::Worse);
    assert_eq!(compare(&iv(0.5, 3.0), 1.0, DOWN), Comparison::Worse);
    assert_eq!(compare(&iv(0.0, 2.0), 1.0, DOWN), Comparison::Inconclusive);
}

#[test]
fn a_zero_or_bad_margin_makes_level_impossible() {
    for m in [0.0, -1.0, f64::NAN] {
        assert_eq!(compare(&iv(0.0, 0.0), m, UP), Comparison::Inconclusive);
        assert_eq!(compare(&iv(-0.5, 0.5), m, UP), Comparison::Inconclusive);
        assert_eq!(compare(&iv(0.5, 1.0), m, UP), Comparison::Better);
        assert_eq!(compare(&iv(-1.0, -0.5), m, UP), Comparison::Worse);
    }
    let nan = Interval {
        mean: f64::NAN,
        ..iv(0.0, 1.0)
    };
    assert_eq!(compare(&nan, 1.0, UP), Comparison::Inconclusive);
}

#[test]
fn one_sample_tests_the_whole_interval_against_the_threshold() {
    assert_eq!(one_sample(&iv(0.0, 0.5), 1.0, DOWN), Verdict::Pass);
    // Touching the threshold: inconclusive.
    assert_eq!(one_sample(&iv(0.0, 1.0), 1.0, DOWN), Verdict::Inconclusive);
    assert_eq!(one_sample(&iv(0.5, 1.5), 1.0, DOWN), Verdict::Inconclusive);
    assert_eq!(one_sample(&iv(1.0, 2.0), 1.0, DOWN), Verdict::Inconclusive);
    assert_eq!(one_sample(&iv(1.5, 2.0), 1.0, DOWN), Verdict::Fail);
    assert_eq!(one_sample(&iv(0.5, 2.0), 0.0, UP), Verdict::Pass);
    assert_eq!(one_sample(&iv(0.0, 2.0), 0.0, UP), Verdict::Inconclusive);
    assert_eq!(one_sample(&iv(-2.0, -0.5), 0.0, UP), Verdict::Fail);
}

#[test]
fn claim_verdicts_follow_what_the_claim_accepts() {
    use Comparison::*;
    let cases = [
        (Better, Accept::BetterOrLevel, false, Verdict::Pass),
        (Level, Accept::BetterOrLevel, false, Verdict::Pass),
        (Worse, Accept::BetterOrLevel, false, Verdict::Fail),
        (
            Inconclusive,
            Accept::BetterOrLevel,
            false,
            Verdict::Inconclusive,
        ),
        (Better, Accept::Better, false, Verdict::Pass),
        // A tie does not pass a "better" claim.
        (Level, Accept::Better, false, Verdict::Fail),
        (Worse, Accept::Better, false, Verdict::Fail),
        (Inconclusive, Accept::Better, false, Verdict::Inconclusive),
        // Censored: a LEVEL decides nothing, a BETTER still passes.
        (Level, Accept::BetterOrLevel, true, Verdict::Inconclusive),
        (Level, Accept::Better, true, Verdict::Inconclusive),
        (Better, Accept::Better, true, Verdict::Pass),
        (Worse, Accept::BetterOrLevel, true, Verdict::Fail),
    ];
    for (c, accept, censored, expected) in cases {
        assert_eq!(
            claim_verdict(c, accept, censored),
            expected,
            "{c:?} {accept:?} censored {censored}"
        );
    }
}
