//! The pieces every claim test shares: the context, the claim names, the
//! result builders and the two-arm comparison (definitions in the
//! [parent module](super)).

use super::data::{ArmStat, Data, fmt_ci, paired, point};
use super::verdict::{Accept, Comparison, Sense, claim_verdict, compare};
use super::{ClaimResult, Quantity, Verdict};
use crate::config::Arm;
use plato_algos::Interval;

/// What every claim test needs.
pub(super) struct Ctx<'a> {
    /// The records by label, seed and iteration.
    pub data: Data<'a>,
    /// The experiment's arms, in order.
    pub arms: &'a [Arm],
    /// The experiment's iteration count `N` (the first arm's).
    pub iterations: usize,
    /// The non-inferiority margin as a fraction of the reference's mean.
    pub margin: f64,
}

/// The claim in words, by number and part.
fn name(claim: u8, part: Option<char>) -> &'static str {
    match (claim, part) {
        (1, _) => "PLATO averages under one training failure per 2 minutes of flight",
        (2, _) => "training failures increase as the mixing weight beta drops",
        (3, _) => "PLATO's final MTTF is better than or comparable to the baseline's",
        (4, _) => "PLATO learns effective policies faster than the baseline",
        (5, Some('a')) => {
            "after the canyon-to-forest switch PLATO averages under one failure per 2 minutes"
        }
        (5, _) => {
            "after the canyon-to-forest switch PLATO fails less than a method executing the learner"
        }
        (6, _) => "a broad range of lambda values produces successful policies",
        (7, _) => "the observation policy outperforms the full-state policy with an oracle map",
        (8, _) => "PLATO outperforms MPC-GPS in MTTF",
        (9, _) => "DAgger and coaching experience significantly more training failures than PLATO",
        _ => "unknown claim",
    }
}

/// What a result is about: the claim, its part, the subject and the
/// reference arm of a comparison.
#[derive(Debug, Clone, Copy)]
pub(super) struct Head<'s> {
    /// Claim number.
    pub claim: u8,
    /// Part of the claim (claim 5).
    pub part: Option<char>,
    /// The arm (or group) the claim is about.
    pub subject: &'s str,
    /// The reference arm of a comparison.
    pub against: Option<&'s str>,
}

impl<'s> Head<'s> {
    /// A one-sample claim about `subject`.
    pub(super) fn alone(claim: u8, part: Option<char>, subject: &'s str) -> Self {
        Head {
            claim,
            part,
            subject,
            against: None,
        }
    }

    /// A comparison of `subject` with `against`.
    pub(super) fn versus(
        claim: u8,
        part: Option<char>,
        subject: &'s str,
        against: &'s str,
    ) -> Self {
        Head {
            claim,
            part,
            subject,
            against: Some(against),
        }
    }

    fn result(
        self,
        comparison: Option<Comparison>,
        verdict: Verdict,
        evidence: String,
        numbers: Vec<Quantity>,
    ) -> ClaimResult {
        ClaimResult {
            claim: self.claim,
            part: self.part,
            name: name(self.claim, self.part).to_string(),
            subject: self.subject.to_string(),
            against: self.against.map(str::to_string),
            comparison,
            verdict,
            evidence,
            numbers,
        }
    }

    /// An N/A result with its reason.
    pub(super) fn na(self, reason: impl Into<String>) -> ClaimResult {
        self.result(None, Verdict::NotApplicable, reason.into(), Vec::new())
    }

    /// The result of a one-sample claim.
    pub(super) fn one_sample(
        self,
        verdict: Verdict,
        evidence: String,
        numbers: Vec<Quantity>,
    ) -> ClaimResult {
        self.result(None, verdict, evidence, numbers)
    }
}

/// A named [`Quantity`] without a capped share.
pub(super) fn quantity(name: impl Into<String>, unit: &str, interval: Interval) -> Quantity {
    Quantity {
        name: name.into(),
        unit: unit.into(),
        interval,
        capped_fraction: None,
    }
}

/// `needs at least 2 seeds …`.
pub(super) fn too_few_seeds(n: usize) -> String {
    format!("needs at least 2 seeds for a 95 % interval; the records have {n}")
}

/// A comparison of the subject's per-seed statistic with a reference
/// arm's: the one place every two-arm claim gets its verdict from.
pub(super) struct Compared {
    /// Paired difference `subject − reference` over the common seeds.
    pub diff: Interval,
    /// Non-inferiority margin, in the statistic's unit.
    pub margin: f64,
    /// The four-way verdict.
    pub comparison: Comparison,
    /// The margin fraction behind `margin`.
    fraction: f64,
    /// Which side is good.
    sense: Sense,
}

impl Compared {
    /// Compares `ours` with `reference` (margin `ctx.margin · |reference's
    /// mean|`), or says why not (fewer than 2 paired seeds).
    pub(super) fn new(
        ctx: &Ctx,
        ours: &ArmStat,
        reference: &ArmStat,
        sense: Sense,
    ) -> Result<Self, String> {
        let diff = paired(&ours.per_seed, &reference.per_seed);
        if diff.n < 2 {
            return Err(format!("{} (paired seeds)", too_few_seeds(diff.n)));
        }
        let margin = ctx.margin * reference.interval.mean.abs();
        Ok(Compared {
            diff,
            margin,
            comparison: compare(&diff, margin, sense),
            fraction: ctx.margin,
            sense,
        })
    }

    /// `difference D over n paired seeds; margin m = …; LABEL`.
    pub(super) fn describe(&self, reference: &str, unit: &str, decimals: usize) -> String {
        let good = match self.sense {
            Sense::HigherIsBetter => "higher is better",
            Sense::LowerIsBetter => "lower is better",
        };
        format!(
            "difference {} {unit} over {} paired seeds ({good}); margin m = {:.0} % of \
             {reference}'s mean = {:.d$} {unit}: {}",
            fmt_ci(&self.diff, decimals),
            self.diff.n,
            self.fraction * 100.0,
            self.margin,
            self.comparison.label(),
            d = decimals
        )
    }

    /// The difference and the margin as numbers.
    pub(super) fn quantities(&self, what: &str, unit: &str) -> [Quantity; 2] {
        [
            quantity(format!("{what} difference"), unit, self.diff),
            quantity(
                format!("{what} margin"),
                unit,
                point(self.margin, self.diff.n),
            ),
        ]
    }

    /// The result of a comparison claim: the verdict of
    /// [`claim_verdict`], the evidence ending with the rule.
    pub(super) fn result(
        &self,
        head: Head,
        accept: Accept,
        censored: bool,
        evidence: String,
        numbers: Vec<Quantity>,
    ) -> ClaimResult {
        let verdict = claim_verdict(self.comparison, accept, censored);
        let rule = match (accept, censored) {
            (Accept::Better, false) => "holds only if BETTER",
            (Accept::BetterOrLevel, false) => "holds if BETTER or LEVEL",
            (Accept::Better, true) => {
                "holds only if BETTER; a LEVEL on censored MTTFs is INCONCLUSIVE"
            }
            (Accept::BetterOrLevel, true) => {
                "holds if BETTER, or LEVEL on uncensored MTTFs (a LEVEL here is INCONCLUSIVE)"
            }
        };
        let evidence = format!("{evidence}; claim {rule}");
        head.result(Some(self.comparison), verdict, evidence, numbers)
    }
}
