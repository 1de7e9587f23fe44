//! Record lookup and the per-seed statistics of the claim checks (see the
//! [parent module](super) for the definitions): MTTFs, the area under the
//! MTTF curve, failure rates, paired differences, and their formatting.

use std::collections::BTreeMap;

use plato_algos::IterationRecord;

use super::Quantity;
use plato_algos::{Interval, mean_interval};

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
}

/// One arm's statistic per seed, with its mean and interval over seeds.
#[derive(Debug, Clone)]
pub(super) struct ArmStat {
    /// Each seed's value.
    pub per_seed: BTreeMap<u64, f64>,
    /// Mean over seeds with its 95 % interval.
    pub interval: Interval,
    /// For an MTTF: the share of the evaluation flights behind it (all
    /// seeds) that reached the cap.
    pub capped: Option<f64>,
}

impl ArmStat {
    fn new(per_seed: BTreeMap<u64, f64>, capped: Option<f64>) -> Self {
        let values: Vec<f64> = per_seed.values().copied().collect();
        ArmStat {
            interval: mean_interval(&values, LEVEL),
            per_seed,
            capped,
        }
    }

    /// As a [`Quantity`] named `name` in `unit`.
    pub(super) fn quantity(&self, name: &str, unit: &str) -> Quantity {
        Quantity {
            name: name.to_string(),
            unit: unit.into(),
            interval: self.interval,
            capped_fraction: self.capped,
        }
    }
}

/// Share of `records`' evaluation flights that reached the cap (0 without
/// flights).
fn capped_share<'r>(records: impl Iterator<Item = &'r IterationRecord>) -> f64 {
    let (mut flights, mut completed) = (0usize, 0usize);
    for r in records {
        flights = flights.saturating_add(r.eval_flight_times_s.len());
        completed = completed.saturating_add(r.eval_completed);
    }
    if flights == 0 {
        0.0
    } else {
        (completed as f64 / flights as f64).min(1.0)
    }
}

/// The MTTF of `label` at `iteration` per seed (None without records
/// there).
pub(super) fn mttf_at(data: &Data, label: &str, iteration: usize) -> Option<ArmStat> {
    let at: Vec<(u64, &IterationRecord)> = data
        .seeds(label)
        .filter_map(|(s, its)| its.get(&iteration).map(|r| (s, *r)))
        .collect();
    if at.is_empty() {
        return None;
    }
    let capped = capped_share(at.iter().map(|(_, r)| *r));
    let per_seed = at.into_iter().map(|(s, r)| (s, r.mttf_s)).collect();
    Some(ArmStat::new(per_seed, Some(capped)))
}

/// The area under the MTTF curve of `label` per seed: the mean of its MTTF
/// over iterations `0..iterations` (s), for the seeds that have every one
/// of them (None if no seed has).
pub(super) fn mttf_area(data: &Data, label: &str, iterations: usize) -> Option<ArmStat> {
    if iterations == 0 {
        return None;
    }
    let mut per_seed = BTreeMap::new();
    let mut used = Vec::new();
    for (s, its) in data.seeds(label) {
        let recs: Option<Vec<&IterationRecord>> =
            (0..iterations).map(|i| its.get(&i).copied()).collect();
        if let Some(recs) = recs {
            let area = recs.iter().map(|r| r.mttf_s).sum::<f64>() / iterations as f64;
            per_seed.insert(s, area);
            used.extend(recs);
        }
    }
    if per_seed.is_empty() {
        return None;
    }
    let capped = capped_share(used.into_iter());
    Some(ArmStat::new(per_seed, Some(capped)))
}

/// Failures of one training flight: crashes plus envelope exits.
pub(super) fn failures(r: &IterationRecord) -> usize {
    r.training_crashes.saturating_add(r.training_envelope_exits)
}

/// The one failure-rate formula: `120 s · failures / (steps · dt)`,
/// failures per 2 minutes of training flight (None without flight time).
pub(super) fn rate_per_2min(failures: usize, steps: usize, dt: f64) -> Option<f64> {
    let t = steps as f64 * dt;
    (t > 0.0 && t.is_finite()).then(|| PAPER_ITERATION_S * failures as f64 / t)
}

/// An arm's training failures over the iterations `from..` of each seed.
#[derive(Debug, Clone)]
pub(super) struct Failures {
    /// Failures per 2 minutes per seed (seeds without flight time there are
    /// left out).
    pub rate: ArmStat,
    /// Crashes summed over those seeds and iterations.
    pub crashes: usize,
    /// Envelope exits summed over those seeds and iterations.
    pub exits: usize,
    /// Training flight time summed over those seeds and iterations (s).
    pub flight_s: f64,
    /// The last iteration seen (None without records from `from` on).
    pub last: Option<usize>,
}

/// The training failures of `label` over its iterations `from..` (the
/// arm's control period is `dt`, s).
pub(super) fn failures_from(data: &Data, label: &str, from: usize, dt: f64) -> Failures {
    let mut out = Failures {
        rate: ArmStat::new(BTreeMap::new(), None),
        crashes: 0,
        exits: 0,
        flight_s: 0.0,
        last: None,
    };
    let mut per_seed = BTreeMap::new();
    for (s, its) in data.seeds(label) {
        let (mut fails, mut steps) = (0usize, 0usize);
        for (i, r) in its.range(from..) {
            fails = fails.saturating_add(failures(r));
            steps = steps.saturating_add(r.training_steps);
            out.crashes = out.crashes.saturating_add(r.training_crashes);
            out.exits = out.exits.saturating_add(r.training_envelope_exits);
            out.last = out.last.max(Some(*i));
        }
        if let Some(rate) = rate_per_2min(fails, steps, dt) {
            per_seed.insert(s, rate);
            out.flight_s += steps as f64 * dt;
        }
    }
    out.rate = ArmStat::new(per_seed, None);
    out
}

impl Failures {
    /// `label X crashes + Y envelope exits in Z min of flight`.
    pub(super) fn parts(&self, label: &str) -> String {
        format!(
            "{label} {} crashes + {} envelope exits in {:.1} min of flight",
            self.crashes,
            self.exits,
            self.flight_s / 60.0
        )
    }
}

/// Mean and interval of `a[s] − b[s]` over the seeds both have (`n` is
/// that number of seeds).
pub(super) fn paired(a: &BTreeMap<u64, f64>, b: &BTreeMap<u64, f64>) -> Interval {
    let diffs: Vec<f64> = a
        .iter()
        .filter_map(|(s, x)| b.get(s).map(|y| x - y))
        .collect();
    mean_interval(&diffs, LEVEL)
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

/// `label mean [lo, hi] s (x % of flights at the cap)` for an MTTF.
pub(super) fn fmt_mttf(label: &str, m: &ArmStat) -> String {
    let capped = m
        .capped
        .map(|c| format!(" ({:.0} % of flights at the cap)", c * 100.0))
        .unwrap_or_default();
    format!("{label} {} s{capped}", fmt_ci(&m.interval, 1))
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
