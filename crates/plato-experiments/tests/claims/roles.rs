//! Which arms are baselines and which arm is PLATO: PLATO on the episodic
//! conditions and other PLATO arms are never baselines, PLATO with λ = 0
//! is one, and the PLATO arm can be chosen by label.

use plato_experiments::{ClaimOptions, check_claims_with, check_dir_with};

use super::*;

const EPISODIC: &str = r#"
[[methods]]
kind = "plato"
lambda = 10.0

[[methods]]
kind = "plato_episodic"
lambda = 10.0
conditions = 2

[[methods]]
kind = "mpc_gps"
lambda = 10.0
conditions = 2

[[methods]]
kind = "supervised"

[[methods]]
kind = "dagger"
schedule = "one_zero"
"#;

/// The reference arms of `claim`'s results.
fn against(results: &[ClaimResult], claim: u8) -> Vec<String> {
    results
        .iter()
        .filter(|r| r.claim == claim)
        .filter_map(|r| r.against.clone())
        .collect()
}

/// Records of every arm: MTTF `30 + 5·k + seed` for arm `k`, no failures.
fn plain(a: &[Arm]) -> Vec<IterationRecord> {
    let mut r = Vec::new();
    for (k, arm) in a.iter().enumerate() {
        fill(&mut r, arm, 3, |s, _| (0, 30.0 + 5.0 * k as f64 + s as f64));
    }
    r
}

#[test]
fn plato_on_the_episodic_conditions_is_no_baseline() {
    let a = arms("forest", 3, EPISODIC, "");
    let labels: Vec<&str> = a.iter().map(|x| x.label.as_str()).collect();
    let results = check_claims(&a, &plain(&a));
    // Claims 3 and 4: supervised and DAgger only (not the episodic PLATO,
    // not MPC-GPS).
    for claim in [3, 4] {
        assert_eq!(
            against(&results, claim),
            [labels[3], labels[4]],
            "claim {claim}"
        );
    }
    for r in results.iter().filter(|r| r.claim <= 4 || r.claim == 9) {
        assert_ne!(r.subject, labels[1], "{r:#?}");
    }
    // Claim 8: PLATO and the episodic PLATO, each against MPC-GPS.
    let c8: Vec<String> = results
        .iter()
        .filter(|r| r.claim == 8)
        .map(ClaimResult::subjects)
        .collect();
    assert_eq!(
        c8,
        [
            format!("{} vs {}", labels[0], labels[2]),
            format!("{} vs {}", labels[1], labels[2]),
        ]
    );
    // Claim 9: the mixtures only.
    assert_eq!(against(&results, 9), [labels[4]]);
}

#[test]
fn plato_with_lambda_zero_is_supervised_learning_a_baseline() {
    let methods = "[[methods]]\nkind = \"plato\"\nlambda = 10.0\n\n\
                   [[methods]]\nkind = \"plato\"\nlambda = 0.0\n";
    let a = arms("forest", 3, methods, "");
    let results = check_claims(&a, &plain(&a));
    assert_eq!(against(&results, 3), ["plato(lambda=0)"]);
    assert_eq!(one(&results, 3).comparison, Some(Comparison::Worse));
    // One lambda > 0: no lambda claim.
    assert!(verdicts(&results, 6).is_empty());
}

const TWO_PLATOS: &str = r#"
[[methods]]
kind = "plato"
lambda = 10.0
label = "fixed"

[[methods]]
kind = "plato"
lambda = 3.0
label = "new default"

[[methods]]
kind = "supervised"
"#;

#[test]
fn the_plato_arm_can_be_chosen_by_label() {
    let a = arms("forest", 3, TWO_PLATOS, "");
    let r = plain(&a);
    // Default: the first PLATO arm; the other is no baseline.
    let results = check_claims(&a, &r);
    assert_eq!(one(&results, 1).subject, "fixed");
    assert_eq!(against(&results, 3), ["supervised"]);
    assert_eq!(one(&results, 3).comparison, Some(Comparison::Worse));
    // The other PLATO arm, by label.
    let results = check_claims_with(&a, &r, &ClaimOptions::with_primary("new default"));
    assert_eq!(one(&results, 1).subject, "new default");
    assert_eq!(against(&results, 3), ["supervised"]);
    assert_eq!(one(&results, 3).subject, "new default");
    assert_eq!(one(&results, 3).comparison, Some(Comparison::Worse));
    // Claim 6 compares the lambda arms whichever is primary.
    assert_eq!(against(&results, 6), ["new default"]);
    // A label that is no PLATO arm: the PLATO claims are N/A, saying why.
    for (label, why) in [
        ("nope", "no method labelled `nope`"),
        ("supervised", "is not a PLATO method"),
    ] {
        let results = check_claims_with(&a, &r, &ClaimOptions::with_primary(label));
        for claim in [1, 3, 4, 9] {
            let c = one(&results, claim);
            assert_eq!(c.verdict, Verdict::NotApplicable);
            assert!(c.evidence.contains(why), "{}", c.evidence);
        }
    }
}

#[test]
fn a_folder_is_checked_against_the_chosen_plato_arm() {
    let dir = scratch("claims-primary");
    std::fs::write(dir.join(CONFIG_FILE), toml("forest", 3, TWO_PLATOS, "")).expect("write");
    let a = arms("forest", 3, TWO_PLATOS, "");
    plato_experiments::write_records(&dir, &plain(&a)).expect("write records");
    let options = ClaimOptions {
        margin: 0.5,
        ..ClaimOptions::with_primary("new default")
    };
    let report = check_dir_with(&dir, &options).expect("checked");
    assert_eq!(report.options, options);
    let c3 = report
        .results
        .iter()
        .find(|r| r.claim == 3)
        .expect("claim 3");
    assert_eq!(c3.subject, "new default");
    // 35 + s against 40 + s with a 50 % margin (20.5 s): LEVEL.
    assert_eq!(c3.comparison, Some(Comparison::Level));
    assert!(c3.evidence.contains("margin m = 50 %"), "{}", c3.evidence);
    let text = report.to_text();
    assert!(
        text.contains("the PLATO arm was chosen by label: new default"),
        "{text}"
    );
    assert!(text.contains("margin of 50 %"), "{text}");
}
