//! The verdict rules shared by every claim (definitions in the
//! [parent module](super)): the four-way comparison of a paired
//! difference, the one-sample test against a threshold, and the claim-level
//! verdict a comparison gives.

use super::Verdict;
use plato_algos::Interval;

/// Default non-inferiority margin `m`, as a fraction of the reference arm's
/// seed-mean value (the baseline, the best λ, the full-state arm, MPC-GPS,
/// the mixture arm): 10 %.
pub const NON_INFERIORITY_MARGIN: f64 = 0.10;

/// Share of the evaluation flights at the cap above which the better arm
/// of an MTTF comparison is called censored: 20 %.
pub const CENSORED_SHARE: f64 = 0.20;

/// Four-way outcome of comparing PLATO (or the arm a claim is about) with
/// another arm, from the 95 % interval of their paired difference and a
/// non-inferiority margin (see [`compare`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Comparison {
    /// Significantly better: the whole interval is on the good side of 0.
    Better,
    /// Non-inferior but not significantly better: the whole interval is on
    /// the good side of minus the margin, and it reaches 0.
    Level,
    /// Significantly worse and not non-inferior: the whole interval is on
    /// the bad side of 0 and it reaches minus the margin.
    Worse,
    /// The interval reaches both 0 and minus the margin: the records cannot
    /// tell comparable from worse.
    Inconclusive,
}

impl Comparison {
    /// `BETTER`, `LEVEL`, `WORSE` or `INCONCLUSIVE`.
    pub fn label(self) -> &'static str {
        match self {
            Comparison::Better => "BETTER",
            Comparison::Level => "LEVEL",
            Comparison::Worse => "WORSE",
            Comparison::Inconclusive => "INCONCLUSIVE",
        }
    }

    /// The four outcomes, best first (for tallies).
    pub const ALL: [Comparison; 4] = [
        Comparison::Better,
        Comparison::Level,
        Comparison::Worse,
        Comparison::Inconclusive,
    ];
}

/// Which side of a quantity is good.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sense {
    /// Higher is better (an MTTF, a slope that should be positive).
    HigherIsBetter,
    /// Lower is better (a failure rate).
    LowerIsBetter,
}

/// Which comparisons make a two-arm claim hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Accept {
    /// "Better" claims: only [`Comparison::Better`].
    Better,
    /// "Better than or comparable" claims: [`Comparison::Better`] or
    /// [`Comparison::Level`].
    BetterOrLevel,
}

/// The four-way verdict of a paired difference `diff` (the subject minus
/// the reference arm) with non-inferiority margin `margin ≥ 0`, in the
/// units of `diff`. With `[lo, hi]` the interval oriented so that higher
/// is better (for [`Sense::LowerIsBetter`], `[−upper, −lower]`), in this
/// order:
///
/// * [`Comparison::Better`] if `lo > 0`;
/// * [`Comparison::Level`] if `lo > −margin` (non-inferior, also when
///   `hi < 0`: a significant difference smaller than the margin);
/// * [`Comparison::Worse`] if `hi < 0` (and `lo ≤ −margin`);
/// * [`Comparison::Inconclusive`] otherwise (`lo ≤ −margin` and `hi ≥ 0`).
///
/// The inequalities are strict: an interval whose lower end touches 0 is
/// LEVEL, one whose lower end touches `−margin` is WORSE or INCONCLUSIVE,
/// one whose upper end touches 0 is not WORSE. A margin that is 0,
/// negative or NaN makes LEVEL impossible; a NaN interval is INCONCLUSIVE.
/// Without an interval (one seed) the mean stands for both ends: callers
/// need 2 seeds.
pub fn compare(diff: &Interval, margin: f64, sense: Sense) -> Comparison {
    let (lo, hi) = match sense {
        Sense::HigherIsBetter => (diff.lower(), diff.upper()),
        Sense::LowerIsBetter => (-diff.upper(), -diff.lower()),
    };
    if lo > 0.0 {
        Comparison::Better
    } else if margin > 0.0 && lo > -margin {
        Comparison::Level
    } else if hi < 0.0 {
        Comparison::Worse
    } else {
        Comparison::Inconclusive
    }
}

/// The one-sample test of an estimate against `threshold`: [`compare`] of
/// `estimate − threshold` with margin 0, so PASS if the whole interval is on
/// the good side of the threshold, FAIL if it is entirely on the bad side,
/// INCONCLUSIVE otherwise (including an interval touching the threshold).
pub fn one_sample(estimate: &Interval, threshold: f64, sense: Sense) -> Verdict {
    let shifted = Interval {
        mean: estimate.mean - threshold,
        ..*estimate
    };
    match compare(&shifted, 0.0, sense) {
        Comparison::Better => Verdict::Pass,
        Comparison::Worse => Verdict::Fail,
        Comparison::Level | Comparison::Inconclusive => Verdict::Inconclusive,
    }
}

/// The claim-level verdict of a comparison: INCONCLUSIVE for a LEVEL on
/// `censored` MTTFs (the cap may hide a difference either way) and for an
/// INCONCLUSIVE comparison; otherwise PASS if `accept` takes the
/// comparison, FAIL if not (WORSE, or LEVEL where only BETTER is
/// accepted).
pub fn claim_verdict(comparison: Comparison, accept: Accept, censored: bool) -> Verdict {
    match comparison {
        Comparison::Better => Verdict::Pass,
        Comparison::Level if censored => Verdict::Inconclusive,
        Comparison::Level if accept == Accept::BetterOrLevel => Verdict::Pass,
        Comparison::Level | Comparison::Worse => Verdict::Fail,
        Comparison::Inconclusive => Verdict::Inconclusive,
    }
}
