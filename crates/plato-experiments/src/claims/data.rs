//! Record lookup, per-seed statistics and the verdict rules shared by the
//! claim checks (see the [parent module](super) for the definitions).

use std::collections::BTreeMap;

use plato_algos::{IterationRecord, Method, ObservationKind};

use super::{Quantity, Verdict};
use crate::config::Arm;
use crate::stats::{Interval, mean_interval};

/// Confidence level of every interval.
pub(super) const LEVEL: f64 = 0.95;

/// Seconds of training flight the paper calls one iteration (2 minutes).
pub(super) const PAPER_ITERATION_S: f64 = 120.0;

/// Records indexed by method label, seed and iteration. A duplicate key
/// keeps the last record.
pub(super) struct Data<'a> {
    by: BTreeMap<&'a str, BTreeMap<u64, BTreeMap<usize, &'a IterationRecord>>>,
}

impl<'a> Data<'a> {
    pub(super) fn new(records: &'a [IterationRecord]) -> Self {
        let mut by: BTreeMap<&str, BTreeMap<u64, BTreeMap<usize, &IterationRecord>>> =
            BTreeMap::new();
        for r in records {
            by.entry(r.method.as_str())
                .or_default()
                .entry(r.seed)
                .or_default()
                .insert(r.iteration, r);
        }
        Data { by }
    }

    /// Every seed's records of `label`, by iteration.
    pub(super) fn seeds(
        &self,
        label: &str,
    ) -> impl Iterator<Item = (u64, &BTreeMap<usize, &'a IterationRecord>)> + '_ {
        self.by
            .get(label)
            .into_iter()
            .flat_map(|m| m.iter().map(|(s, its)| (*s, its)))
    }

    /// Whether `label` has any record.
    pub(super) fn has(&self, label: &str) -> bool {
        self.by.get(label).is_some_and(|m| !m.is_empty())
    }

    /// The record of each seed of `label` at `iteration`.
    pub(super) fn at(&self, label: &str, iteration: usize) -> BTreeMap<u64, &'a IterationRecord> {
        self.seeds(label)
            .filter_map(|(s, its)| its.get(&iteration).map(|r| (s, *r)))
            .collect()
    }
}

/// MTTF of one arm at one iteration, per seed and over seeds.
pub(super) struct ArmMttf {
    /// Each seed's MTTF (s).
    pub per_seed: BTreeMap<u64, f64>,
    /// Mean over seeds with its interval (s).
    pub interval: Interval,
    /// Share of the evaluation flights (all seeds) that reached the cap.
    pub capped: f64,
}

impl ArmMttf {
    /// As a [`Quantity`] named `name`.
    pub(super) fn quantity(&self, name: &str) -> Quantity {
        Quantity {
            name: name.to_string(),
            unit: "s".into(),
            interval: self.interval,
            capped_fraction: Some(self.capped),
        }
    }
}

/// The MTTF of `label` at `iteration` (None without records there).
pub(super) fn mttf_at(data: &Data, label: &str, iteration: usize) -> Option<ArmMttf> {
    let at = data.at(label, iteration);
    if at.is_empty() {
        return None;
    }
    let per_seed: BTreeMap<u64, f64> = at.iter().map(|(s, r)| (*s, r.mttf_s)).collect();
    let values: Vec<f64> = per_seed.values().copied().collect();
    let flights: usize = at.values().map(|r| r.eval_flight_times_s.len()).sum();
    let completed: usize = at.values().map(|r| r.eval_completed).sum();
    Some(ArmMttf {
        interval: mean_interval(&values, LEVEL),
        capped: if flights == 0 {
            0.0
        } else {
            completed as f64 / flights as f64
        },
        per_seed,
    })
}

/// Mean and interval of `a[s] − b[s]` over the seeds both have, and that
/// number of seeds.
pub(super) fn paired(a: &BTreeMap<u64, f64>, b: &BTreeMap<u64, f64>) -> Interval {
    let diffs: Vec<f64> = a
        .iter()
        .filter_map(|(s, x)| b.get(s).map(|y| x - y))
        .collect();
    mean_interval(&diffs, LEVEL)
}

/// "Strictly better" rule for an estimate whose good side is above
/// `threshold`: PASS if the whole interval is above it, INCONCLUSIVE if only
/// the mean is, FAIL otherwise.
pub(super) fn strictly_above(i: &Interval, threshold: f64) -> Verdict {
    if i.lower() > threshold {
        Verdict::Pass
    } else if i.mean > threshold {
        Verdict::Inconclusive
    } else {
        Verdict::Fail
    }
}

/// "Strictly below" rule, the mirror of [`strictly_above`].
pub(super) fn strictly_below(i: &Interval, threshold: f64) -> Verdict {
    if i.upper() < threshold {
        Verdict::Pass
    } else if i.mean < threshold {
        Verdict::Inconclusive
    } else {
        Verdict::Fail
    }
}

/// "Better or comparable" rule: FAIL only if the whole interval is below
/// `threshold`.
pub(super) fn not_below(i: &Interval, threshold: f64) -> Verdict {
    if i.upper() < threshold {
        Verdict::Fail
    } else {
        Verdict::Pass
    }
}

/// Whether `arm` is PLATO proper (`λ > 0`; PLATO with `λ = 0` is
/// supervised learning).
pub(super) fn is_plato(arm: &Arm) -> bool {
    matches!(arm.method, Method::Plato { lambda } if lambda > 0.0)
}

/// Whether `arm` observes the sensor (not the full state).
pub(super) fn observes_sensor(arm: &Arm) -> bool {
    matches!(arm.trainer.observation, ObservationKind::Sensor(_))
}

/// The PLATO arm the claims are about: the first PLATO arm observing the
/// sensor, else the first PLATO arm.
pub(super) fn primary_plato(arms: &[Arm]) -> Option<&Arm> {
    arms.iter()
        .find(|a| is_plato(a) && observes_sensor(a))
        .or_else(|| arms.iter().find(|a| is_plato(a)))
}

/// Whether `arm` executes a mixture with the learner (DAgger or coaching).
pub(super) fn is_mixture(arm: &Arm) -> bool {
    matches!(
        arm.method,
        Method::Dagger { .. } | Method::DaggerCoaching { .. }
    )
}

/// `mean [lower, upper]` with `d` decimals, or the mean alone without an
/// interval.
pub(super) fn fmt_ci(i: &Interval, d: usize) -> String {
    match i.half_width {
        Some(_) => format!(
            "{:.d$} [{:.d$}, {:.d$}]",
            i.mean,
            i.lower(),
            i.upper(),
            d = d
        ),
        None => format!("{:.d$}", i.mean, d = d),
    }
}

/// `label MTTF s [lo, hi] (x % capped)`.
pub(super) fn fmt_mttf(label: &str, m: &ArmMttf) -> String {
    format!(
        "{label} {} s ({:.0} % of flights at the cap)",
        fmt_ci(&m.interval, 1),
        m.capped * 100.0
    )
}

/// A point value (no interval) as an [`Interval`] over `n` seeds.
pub(super) fn point(value: f64, n: usize) -> Interval {
    Interval {
        n,
        mean: value,
        std: 0.0,
        half_width: None,
    }
}
