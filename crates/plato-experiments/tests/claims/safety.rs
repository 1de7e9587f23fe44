//! The safety claims count failures, crashes plus envelope exits: claim 1
//! (PLATO under one failure per 2 minutes), claim 2 (failures rise as β
//! drops), claim 5 (after the switch, both parts) and claim 9 (the
//! mixtures fail significantly more than PLATO).

use plato_experiments::Comparison;

use super::*;

#[test]
fn envelope_exits_make_claim_one_fail_although_crashes_alone_would_pass() {
    let a = arms("forest", 4, FOREST, "");
    let with = |exits: usize| {
        let mut r = Vec::new();
        fill_exits(&mut r, &a[0], 4, |_, _| (0, exits, 30.0));
        check_claims(&a, &r)
    };
    // No crashes and no exits: 0 failures per 2 min.
    assert_eq!(one(&with(0), 1).verdict, Verdict::Pass);
    // No crash at all, but two envelope exits in every 2-minute iteration.
    let results = with(2);
    let c1 = one(&results, 1);
    assert_eq!(c1.verdict, Verdict::Fail, "{}", c1.evidence);
    assert!((c1.numbers[0].interval.mean - 2.0).abs() < 1e-9);
    assert!(
        c1.evidence
            .contains("plato(lambda=10) 0 crashes + 18 envelope exits in 18.0 min of flight"),
        "{}",
        c1.evidence
    );
    assert!(c1.evidence.contains("iterations 1..=3"), "{}", c1.evidence);
}

#[test]
fn claim_two_counts_exits_as_failures() {
    let a = arms("forest", 4, FOREST, "");
    let mut r = Vec::new();
    for arm in &a[1..] {
        // Exits only, rising as beta drops.
        fill_exits(&mut r, arm, 4, |s, i| {
            let beta = arm.method.beta(i, 4);
            (0, (4.0 * (1.0 - beta)).round() as usize + s as usize, 30.0)
        });
    }
    let results = check_claims(&a, &r);
    assert_eq!(verdicts(&results, 2), [Verdict::Pass, Verdict::Pass]);
    let c2 = results.iter().find(|r| r.claim == 2).expect("claim 2");
    assert!(
        c2.evidence.contains("dagger(one_zero) 0 crashes + "),
        "{}",
        c2.evidence
    );
}

/// PLATO and DAgger with `(crashes, exits)` per iteration from `f(arm
/// index, seed)`, coaching absent.
fn mixture_results(f: impl Fn(usize, u64) -> (usize, usize)) -> Vec<ClaimResult> {
    let a = arms("forest", 4, FOREST, "");
    let mut r = Vec::new();
    for (k, arm) in a.iter().take(2).enumerate() {
        fill_exits(&mut r, arm, 4, |s, _| {
            let (c, e) = f(k, s);
            (c, e, 30.0)
        });
    }
    check_claims(&a, &r)
}

#[test]
fn the_mixtures_fail_significantly_more_than_plato() {
    // DAgger leaves the envelope 3 + seed times per iteration, never
    // crashes; PLATO neither.
    let results = mixture_results(|k, s| if k == 0 { (0, 0) } else { (0, 3 + s as usize) });
    let c9: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == 9).collect();
    assert_eq!(c9.len(), 2);
    assert_eq!(c9[0].against.as_deref(), Some("dagger(one_zero)"));
    assert_eq!(c9[0].comparison, Some(Comparison::Better));
    assert_eq!(c9[0].verdict, Verdict::Pass, "{}", c9[0].evidence);
    assert!(
        c9[0]
            .evidence
            .contains("dagger(one_zero) 0 crashes + 36 envelope exits"),
        "{}",
        c9[0].evidence
    );
    assert!(
        c9[0]
            .evidence
            .contains("margin m = 10 % of dagger(one_zero)'s mean = 0.40 failures / 2 min"),
        "{}",
        c9[0].evidence
    );
    // Coaching has no records.
    assert_eq!(c9[1].verdict, Verdict::NotApplicable);
    // The same failures as DAgger (seed s: s crashes): LEVEL, no pass.
    let results = mixture_results(|_, s| (s as usize, 0));
    let c9 = results.iter().find(|r| r.claim == 9).expect("claim 9");
    assert_eq!(c9.comparison, Some(Comparison::Level));
    assert_eq!(c9.verdict, Verdict::Fail);
    // No failures in either: the margin is 0, nothing can be told.
    let results = mixture_results(|_, _| (0, 0));
    let c9 = results.iter().find(|r| r.claim == 9).expect("claim 9");
    assert_eq!(c9.comparison, Some(Comparison::Inconclusive));
    assert_eq!(c9.verdict, Verdict::Inconclusive);
    // PLATO fails more.
    let results = mixture_results(|k, s| if k == 0 { (2, s as usize) } else { (0, 0) });
    let c9 = results.iter().find(|r| r.claim == 9).expect("claim 9");
    assert_eq!(c9.comparison, Some(Comparison::Worse));
    assert_eq!(c9.verdict, Verdict::Fail);
}

#[test]
fn switching_claim_counts_exits_in_both_parts() {
    let a = arms("switching", 4, FOREST, "");
    let mut r = Vec::new();
    // PLATO: no crash, but 2 exits per iteration after the switch (2).
    fill_exits(&mut r, &a[0], 4, |_, i| {
        (0, if i >= 2 { 2 } else { 0 }, 30.0)
    });
    // The mixtures: 6 + seed exits per iteration after the switch.
    for arm in &a[1..] {
        fill_exits(&mut r, arm, 4, |s, i| {
            (0, if i >= 2 { 6 + s as usize } else { 0 }, 30.0)
        });
    }
    let results = check_claims(&a, &r);
    let c5: Vec<&ClaimResult> = results.iter().filter(|r| r.claim == 5).collect();
    assert_eq!(c5.len(), 3);
    // 5a: two failures per 2 min, although PLATO never crashed.
    assert_eq!(c5[0].id(), "5a");
    assert_eq!(c5[0].verdict, Verdict::Fail, "{}", c5[0].evidence);
    assert!(c5[0].evidence.contains("0 crashes + 12 envelope exits"));
    // 5b: still significantly fewer than each mixture.
    for c in &c5[1..] {
        assert_eq!(c.id(), "5b");
        assert_eq!(c.comparison, Some(Comparison::Better), "{}", c.evidence);
        assert_eq!(c.verdict, Verdict::Pass);
    }
    // Claim 1 (iterations 1..=3) sees 4 exits per seed in 6 minutes: 4/3
    // failures per 2 min.
    let c1 = one(&results, 1);
    assert!((c1.numbers[0].interval.mean - 4.0 / 3.0).abs() < 1e-12);
    assert_eq!(c1.verdict, Verdict::Fail);
}
