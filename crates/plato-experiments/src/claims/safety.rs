//! The safety claims 1, 2, 5 and 9: training failures (crashes plus
//! envelope exits) per 2 minutes of flight (definitions in the
//! [parent module](super)).

use std::collections::BTreeMap;

use plato_world::WorldConfig;

use super::ClaimResult;
use super::context::{Compared, Ctx, Head, quantity, too_few_seeds};
use super::data::{LEVEL, failures, failures_from, fmt_ci, rate_per_2min};
use super::roles::is_mixture;
use super::verdict::{Accept, Sense, one_sample};
use crate::config::Arm;
use plato_algos::mean_interval;

/// Unit of a failure rate.
const RATE_UNIT: &str = "failures / 2 min";

/// Claim 1: PLATO's failure rate over iterations `i ≥ 1` below 1.
pub(super) fn claim1(ctx: &Ctx, plato: &Arm) -> ClaimResult {
    under_one(ctx, Head::alone(1, None, &plato.label), plato, 1)
}

/// The one-sample test "`arm`'s failure rate over iterations `from..` is
/// below 1 per 2 minutes" (claims 1 and 5a).
fn under_one(ctx: &Ctx, head: Head, arm: &Arm, from: usize) -> ClaimResult {
    let label = &arm.label;
    if !ctx.data.has(label) {
        return head.na(format!("no records of {label}"));
    }
    let dt = arm.trainer.quadrotor.dt;
    let f = failures_from(&ctx.data, label, from, dt);
    let Some(last) = f.last else {
        return head.na(format!(
            "no records of {label} at iteration {from} or later"
        ));
    };
    let i = f.rate.interval;
    if i.n < 2 {
        return head.na(format!(
            "{} (with training flight time)",
            too_few_seeds(i.n)
        ));
    }
    let verdict = one_sample(&i, 1.0, Sense::LowerIsBetter);
    let evidence = format!(
        "{} failures (crashes + envelope exits) per 2 min of training flight over iterations \
         {from}..={last} (dt = {dt} s), {} seeds; {}; claim: PASS if the upper bound < 1, FAIL \
         if the lower bound > 1",
        fmt_ci(&i, 2),
        i.n,
        f.parts(label)
    );
    let numbers = vec![
        f.rate
            .quantity(&format!("{label} training failure rate"), RATE_UNIT),
    ];
    head.one_sample(verdict, evidence, numbers)
}

/// Least-squares slope of `y` on `x` (None if every `x` is the same).
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 1e-12).then(|| sxy / sxx)
}

/// Claim 2 for the arms of one `kind` (DAgger or coaching): the per-seed
/// slope of the failure rate on `1 − β` is positive.
pub(super) fn claim2(ctx: &Ctx, kind: &str, arms: &[&Arm]) -> ClaimResult {
    let subject = if arms.is_empty() {
        kind.to_string()
    } else {
        let labels: Vec<&str> = arms.iter().map(|a| a.label.as_str()).collect();
        labels.join(", ")
    };
    let head = Head::alone(2, None, &subject);
    if arms.is_empty() {
        return head.na(format!("no {kind} method in this experiment"));
    }
    let mut points: BTreeMap<u64, Vec<(f64, f64)>> = BTreeMap::new();
    let mut totals = Vec::new();
    for a in arms {
        let f = failures_from(&ctx.data, &a.label, 0, a.trainer.quadrotor.dt);
        for (seed, its) in ctx.data.seeds(&a.label) {
            for r in its.values() {
                let y = rate_per_2min(failures(r), r.training_steps, a.trainer.quadrotor.dt);
                if let Some(y) = y.filter(|_| r.beta.is_finite()) {
                    points.entry(seed).or_default().push((1.0 - r.beta, y));
                }
            }
        }
        if f.last.is_some() {
            totals.push(f.parts(&a.label));
        }
    }
    if totals.is_empty() {
        return head.na(format!("no records of the {kind} methods"));
    }
    let xs = points.values().flatten().map(|p| 1.0 - p.0);
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), b| {
        (l.min(b), h.max(b))
    });
    let slopes: Vec<f64> = points.values().filter_map(|p| slope(p)).collect();
    if slopes.len() < 2 {
        return head.na(format!(
            "needs at least 2 seeds whose records span more than one beta; the records have {}",
            slopes.len()
        ));
    }
    let i = mean_interval(&slopes, LEVEL);
    let evidence = format!(
        "slope of training failures (crashes + envelope exits) per 2 min on (1 - beta): {} per \
         unit, {} seeds, beta from {lo} to {hi}; {}; claim: PASS if the interval is above 0, \
         FAIL if below 0",
        fmt_ci(&i, 2),
        i.n,
        totals.join(", ")
    );
    let q = quantity(
        format!("{kind} failure-rate slope on 1 - beta"),
        "failures / 2 min per unit of 1 - beta",
        i,
    );
    head.one_sample(
        one_sample(&i, 0.0, Sense::HigherIsBetter),
        evidence,
        vec![q],
    )
}

/// The iteration from which the training flight is in the forest, or
/// None if the experiment does not switch worlds.
fn switch_iteration(ctx: &Ctx, plato: &Arm) -> Option<Result<usize, String>> {
    if let Some(s) = ctx.arms.iter().find_map(|a| a.trainer.switch) {
        // A switch by iteration (the switching preset): exact.
        return Some(Ok(s.at_iteration));
    }
    let canyon_m = ctx.arms.iter().find_map(|a| match a.trainer.world {
        WorldConfig::Switching(c) => Some(c.canyon_length),
        _ => None,
    })?;
    // A switch by distance: nominal (from the target speed).
    let metres_per_iteration = plato.trainer.cost.target_speed_m_s * plato.trainer.flight_time_s;
    if !(metres_per_iteration > 0.0 && canyon_m.is_finite()) {
        return Some(Err("the target speed is 0".into()));
    }
    Some(Ok(
        (canyon_m.max(0.0) / metres_per_iteration).floor() as usize
    ))
}

/// Claim 5 (switching experiments): 5a PLATO's failure rate after the
/// switch below 1, 5b PLATO fails less than each mixture arm after it.
pub(super) fn claim5(ctx: &Ctx, plato: &Arm) -> Vec<ClaimResult> {
    let label = plato.label.as_str();
    let switch = match switch_iteration(ctx, plato) {
        None => return Vec::new(),
        Some(Err(why)) => return vec![Head::alone(5, None, label).na(why)],
        Some(Ok(s)) => s,
    };
    if switch >= ctx.iterations {
        return vec![Head::alone(5, None, label).na(format!(
            "the training flight never reaches the forest: switch at iteration {switch}, \
             {} iterations",
            ctx.iterations
        ))];
    }
    let mut out = vec![under_one(
        ctx,
        Head::alone(5, Some('a'), label),
        plato,
        switch,
    )];
    let mixtures: Vec<&Arm> = ctx.arms.iter().filter(|a| is_mixture(a)).collect();
    if mixtures.is_empty() {
        out.push(Head::alone(5, Some('b'), label).na("no DAgger or coaching method"));
    }
    for m in mixtures {
        let head = Head::versus(5, Some('b'), label, &m.label);
        out.push(fewer_failures(ctx, head, plato, m, switch));
    }
    out
}

/// Claim 9: PLATO fails less than each mixture arm over iterations `i ≥ 1`.
pub(super) fn claim9(ctx: &Ctx, plato: &Arm) -> Vec<ClaimResult> {
    let mixtures: Vec<&Arm> = ctx.arms.iter().filter(|a| is_mixture(a)).collect();
    if mixtures.is_empty() {
        let head = Head::alone(9, None, &plato.label);
        return vec![head.na("no DAgger or coaching method in this experiment")];
    }
    mixtures
        .into_iter()
        .map(|m| {
            fewer_failures(
                ctx,
                Head::versus(9, None, &plato.label, &m.label),
                plato,
                m,
                1,
            )
        })
        .collect()
}

/// The comparison "`plato` has a lower failure rate than `other` over
/// iterations `from..`" (claims 5b and 9).
fn fewer_failures(ctx: &Ctx, head: Head, plato: &Arm, other: &Arm, from: usize) -> ClaimResult {
    for a in [plato, other] {
        if !ctx.data.has(&a.label) {
            return head.na(format!("no records of {}", a.label));
        }
    }
    let ours = failures_from(&ctx.data, &plato.label, from, plato.trainer.quadrotor.dt);
    let theirs = failures_from(&ctx.data, &other.label, from, other.trainer.quadrotor.dt);
    let Some(last) = ours.last.max(theirs.last) else {
        return head.na(format!("no records at iteration {from} or later"));
    };
    let c = match Compared::new(ctx, &ours.rate, &theirs.rate, Sense::LowerIsBetter) {
        Ok(c) => c,
        Err(why) => return head.na(format!("{why}, with training flight time")),
    };
    let evidence = format!(
        "failures (crashes + envelope exits) per 2 min of training flight over iterations \
         {from}..={last}: {} {}, {} {}; {}; {}; {}",
        plato.label,
        fmt_ci(&ours.rate.interval, 2),
        other.label,
        fmt_ci(&theirs.rate.interval, 2),
        ours.parts(&plato.label),
        theirs.parts(&other.label),
        c.describe(&other.label, RATE_UNIT, 2)
    );
    let mut numbers = vec![
        ours.rate
            .quantity(&format!("{} training failure rate", plato.label), RATE_UNIT),
        theirs
            .rate
            .quantity(&format!("{} training failure rate", other.label), RATE_UNIT),
    ];
    let what = format!("{} - {} failure rate", plato.label, other.label);
    numbers.extend(c.quantities(&what, RATE_UNIT));
    c.result(head, Accept::Better, false, evidence, numbers)
}
