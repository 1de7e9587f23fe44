//! The eight claim tests (definitions in the [parent module](super)).

use std::collections::BTreeMap;

use plato_algos::{IterationRecord, Method, ObservationKind};
use plato_world::WorldConfig;

use super::data::{
    ArmMttf, Data, PAPER_ITERATION_S, fmt_ci, fmt_mttf, is_mixture, is_plato, mttf_at, not_below,
    observes_sensor, paired, point, primary_plato, strictly_above, strictly_below,
};
use super::{ClaimResult, Quantity, Verdict};
use crate::config::Arm;
use crate::stats::{Interval, mean_interval};

use super::data::LEVEL;

/// The claims in words, by number − 1.
const NAMES: [&str; 8] = [
    "PLATO averages under one training crash per 2 minutes of flight",
    "crashes during training increase as the mixing weight beta drops",
    "PLATO's final MTTF is better than or comparable to the baseline's",
    "PLATO reaches an effective MTTF in no more iterations than the baseline",
    "after the canyon-to-forest switch PLATO crashes less than methods executing the learner",
    "a broad range of lambda values produces successful policies",
    "the observation policy outperforms the full-state policy with an oracle map",
    "PLATO outperforms MPC-GPS in MTTF",
];

/// Share of the best (or larger) final MTTF used by claims 4 and 6.
const FRACTION_OF_BEST: f64 = 0.8;

fn result(
    claim: u8,
    subject: impl Into<String>,
    verdict: Verdict,
    evidence: String,
    numbers: Vec<Quantity>,
) -> ClaimResult {
    ClaimResult {
        claim,
        name: NAMES[usize::from(claim - 1)].to_string(),
        subject: subject.into(),
        verdict,
        evidence,
        numbers,
    }
}

fn na(claim: u8, subject: impl Into<String>, reason: impl Into<String>) -> ClaimResult {
    result(
        claim,
        subject,
        Verdict::NotApplicable,
        reason.into(),
        Vec::new(),
    )
}

fn quantity(name: impl Into<String>, unit: &str, interval: Interval) -> Quantity {
    Quantity {
        name: name.into(),
        unit: unit.into(),
        interval,
        capped_fraction: None,
    }
}

fn too_few_seeds(n: usize) -> String {
    format!("needs at least 2 seeds for a 95 % interval; the records have {n}")
}

/// Crashes per 2 minutes of flight in `r` (None without steps).
fn rate_per_2min(r: &IterationRecord, dt: f64) -> Option<f64> {
    let t = r.training_steps as f64 * dt;
    (t > 0.0).then(|| PAPER_ITERATION_S * r.training_crashes as f64 / t)
}

/// Every claim that applies, by claim number.
pub(super) fn all(arms: &[Arm], records: &[IterationRecord]) -> Vec<ClaimResult> {
    let data = Data::new(records);
    let iterations = arms.first().map_or(0, |a| a.trainer.iterations);
    let plato = primary_plato(arms);
    let baselines: Vec<&Arm> = arms.iter().filter(|a| !is_plato(a)).collect();
    let mut out = vec![claim1(&data, plato)];
    for (kind, pick) in [
        (
            "DAgger",
            (|a: &Arm| matches!(a.method, Method::Dagger { .. })) as fn(&Arm) -> bool,
        ),
        ("coaching", |a: &Arm| {
            matches!(a.method, Method::DaggerCoaching { .. })
        }),
    ] {
        let chosen: Vec<&Arm> = arms.iter().filter(|a| pick(a)).collect();
        out.push(claim2(&data, kind, &chosen));
    }
    let Some(plato) = plato else {
        for claim in [3, 4] {
            out.push(na(
                claim,
                "PLATO vs baselines",
                "no PLATO method (lambda > 0)",
            ));
        }
        return out;
    };
    if baselines.is_empty() {
        for claim in [3, 4] {
            out.push(na(
                claim,
                format!("{} vs baselines", plato.label),
                "no baseline method (supervised, DAgger, coaching, MPC-GPS) in this experiment",
            ));
        }
    }
    for b in &baselines {
        out.push(claim3(&data, plato, b, iterations));
    }
    for b in &baselines {
        out.push(claim4(&data, plato, b, iterations));
    }
    if let Some(s) = arms.iter().find_map(|a| a.trainer.switch) {
        // A switch by iteration (the switching preset): exact.
        out.extend(claim5(&data, plato, arms, Ok(s.at_iteration), iterations));
    } else if let Some(c) = arms.iter().find_map(|a| match a.trainer.world {
        WorldConfig::Switching(c) => Some(c),
        _ => None,
    }) {
        // A switch by distance: nominal (from the target speed).
        out.extend(claim5(&data, plato, arms, Err(c.canyon_length), iterations));
    }
    let sensor_platos: Vec<&Arm> = arms
        .iter()
        .filter(|a| is_plato(a) && observes_sensor(a))
        .collect();
    let mut lambdas: Vec<f64> = sensor_platos.iter().map(|a| a.method.lambda()).collect();
    lambdas.sort_by(f64::total_cmp);
    lambdas.dedup();
    if lambdas.len() >= 2 {
        out.push(claim6(&data, &sensor_platos, iterations));
    }
    let full: Vec<&Arm> = arms
        .iter()
        .filter(|a| is_plato(a) && matches!(a.trainer.observation, ObservationKind::FullState(_)))
        .collect();
    if !full.is_empty() {
        out.push(claim7(&data, plato, &full, iterations));
    }
    // PLATO on MPC-GPS's own episodic conditions, if the experiment has it,
    // is compared with MPC-GPS too: that comparison isolates the algorithms
    // from the resets.
    let episodic = arms
        .iter()
        .find(|a| matches!(a.method, Method::PlatoEpisodic { lambda, .. } if lambda > 0.0));
    for g in arms
        .iter()
        .filter(|a| matches!(a.method, Method::MpcGps { .. }))
    {
        out.push(claim8(&data, plato, g, iterations));
        if let Some(e) = episodic {
            out.push(claim8(&data, e, g, iterations));
        }
    }
    out
}

fn claim1(data: &Data, plato: Option<&Arm>) -> ClaimResult {
    let Some(plato) = plato else {
        return na(
            1,
            "PLATO",
            "no PLATO method (lambda > 0) in this experiment",
        );
    };
    let label = &plato.label;
    if !data.has(label) {
        return na(1, label.as_str(), format!("no records of {label}"));
    }
    let dt = plato.trainer.quadrotor.dt;
    let mut rates = Vec::new();
    let mut last = 0;
    for (_, its) in data.seeds(label) {
        let (mut crashes, mut steps) = (0usize, 0usize);
        for (i, r) in its.range(1..) {
            crashes += r.training_crashes;
            steps += r.training_steps;
            last = last.max(*i);
        }
        if steps > 0 {
            rates.push(PAPER_ITERATION_S * crashes as f64 / (steps as f64 * dt));
        }
    }
    if rates.is_empty() {
        return na(
            1,
            label.as_str(),
            "no records at iteration 1 or later (where the learner influences the teacher)",
        );
    }
    if rates.len() < 2 {
        return na(1, label.as_str(), too_few_seeds(rates.len()));
    }
    let i = mean_interval(&rates, LEVEL);
    let verdict = strictly_below(&i, 1.0);
    let evidence = format!(
        "{} training crashes per 2 min of flight over iterations 1..={last} (dt = {dt} s), {} seeds; \
         claim: upper bound < 1",
        fmt_ci(&i, 2),
        i.n
    );
    result(
        1,
        label.as_str(),
        verdict,
        evidence,
        vec![quantity(
            format!("{label} training crash rate"),
            "crashes / 2 min",
            i,
        )],
    )
}

fn claim2(data: &Data, kind: &str, arms: &[&Arm]) -> ClaimResult {
    let subject = if arms.is_empty() {
        kind.to_string()
    } else {
        arms.iter()
            .map(|a| a.label.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if arms.is_empty() {
        return na(2, subject, format!("no {kind} method in this experiment"));
    }
    let mut points: BTreeMap<u64, Vec<(f64, f64)>> = BTreeMap::new();
    let mut totals = Vec::new();
    for a in arms {
        let dt = a.trainer.quadrotor.dt;
        let mut total = 0usize;
        let mut n_rec = 0usize;
        for (seed, its) in data.seeds(&a.label) {
            for r in its.values() {
                total += r.training_crashes;
                n_rec += 1;
                if let Some(y) = rate_per_2min(r, dt) {
                    points.entry(seed).or_default().push((1.0 - r.beta, y));
                }
            }
        }
        if n_rec > 0 {
            totals.push(format!(
                "{} {total} crashes in {n_rec} seed-iterations",
                a.label
            ));
        }
    }
    let mut slopes = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for pts in points.values() {
        for (x, _) in pts {
            lo = lo.min(1.0 - x);
            hi = hi.max(1.0 - x);
        }
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        if sxx > 1e-12 {
            slopes.push(sxy / sxx);
        }
    }
    if totals.is_empty() {
        return na(2, subject, format!("no records of the {kind} methods"));
    }
    if slopes.len() < 2 {
        return na(
            2,
            subject,
            format!(
                "needs at least 2 seeds whose records span more than one beta; the records have {}",
                slopes.len()
            ),
        );
    }
    let i = mean_interval(&slopes, LEVEL);
    let evidence = format!(
        "slope of training crashes per 2 min on (1 - beta): {} per unit, {} seeds, beta from {lo} to {hi}; \
         claim: interval above 0; {}",
        fmt_ci(&i, 2),
        i.n,
        totals.join(", ")
    );
    result(
        2,
        subject,
        strictly_above(&i, 0.0),
        evidence,
        vec![quantity(
            format!("{kind} crash-rate slope on 1 - beta"),
            "crashes / 2 min per unit of 1 - beta",
            i,
        )],
    )
}

/// Both arms' final MTTF, or the N/A reason.
fn finals(
    data: &Data,
    a: &Arm,
    b: &Arm,
    iterations: usize,
) -> Result<(usize, ArmMttf, ArmMttf), String> {
    let Some(f) = iterations.checked_sub(1) else {
        return Err("the experiment has no iterations".into());
    };
    let get = |arm: &Arm| {
        mttf_at(data, &arm.label, f).ok_or_else(|| {
            format!(
                "no records of {} at the final iteration {f} (incomplete run?)",
                arm.label
            )
        })
    };
    Ok((f, get(a)?, get(b)?))
}

/// Final MTTF difference `a − b` with its evidence, or the N/A reason.
fn final_difference(
    data: &Data,
    a: &Arm,
    b: &Arm,
    iterations: usize,
) -> Result<(Interval, String, Vec<Quantity>), String> {
    let (f, ma, mb) = finals(data, a, b, iterations)?;
    let d = paired(&ma.per_seed, &mb.per_seed);
    if d.n < 2 {
        return Err(format!("{} (paired seeds)", too_few_seeds(d.n)));
    }
    let evidence = format!(
        "final iteration {f}: {}; {}; difference {} s over {} paired seeds",
        fmt_mttf(&a.label, &ma),
        fmt_mttf(&b.label, &mb),
        fmt_ci(&d, 1),
        d.n
    );
    let numbers = vec![
        ma.quantity(&format!("{} final MTTF", a.label)),
        mb.quantity(&format!("{} final MTTF", b.label)),
        quantity(format!("{} - {} final MTTF", a.label, b.label), "s", d),
    ];
    let censored = ma.capped >= 1.0 && mb.capped >= 1.0;
    let evidence = if censored {
        format!("{evidence}; every flight of both reached the cap (censored)")
    } else {
        evidence
    };
    Ok((d, evidence, numbers))
}

fn claim3(data: &Data, plato: &Arm, base: &Arm, iterations: usize) -> ClaimResult {
    let subject = format!("{} vs {}", plato.label, base.label);
    match final_difference(data, plato, base, iterations) {
        Err(reason) => na(3, subject, reason),
        Ok((d, evidence, numbers)) => result(
            3,
            subject,
            not_below(&d, 0.0),
            format!("{evidence}; claim: interval not entirely below 0"),
            numbers,
        ),
    }
}

/// Seed-mean MTTF of `label` at each iteration `0..iterations` (NaN where
/// there are no records).
fn curve(data: &Data, label: &str, iterations: usize) -> Vec<Option<ArmMttf>> {
    (0..iterations).map(|i| mttf_at(data, label, i)).collect()
}

fn claim4(data: &Data, plato: &Arm, base: &Arm, iterations: usize) -> ClaimResult {
    let subject = format!("{} vs {}", plato.label, base.label);
    let (_, mp, mb) = match finals(data, plato, base, iterations) {
        Ok(x) => x,
        Err(reason) => return na(4, subject, reason),
    };
    let best = mp.interval.mean.max(mb.interval.mean);
    if best <= 0.0 {
        return na(4, subject, "both final MTTFs are 0 s");
    }
    let target = FRACTION_OF_BEST * best;
    let reach = |label: &str| {
        curve(data, label, iterations)
            .into_iter()
            .enumerate()
            .find_map(|(i, m)| m.filter(|m| m.interval.mean >= target).map(|m| (i, m)))
    };
    let (rp, rb) = (reach(&plato.label), reach(&base.label));
    let at = |label: &str, r: &Option<(usize, ArmMttf)>| match r {
        Some((i, m)) => format!("{label} at iteration {i}, {}", fmt_mttf("MTTF", m)),
        None => format!("{label} never"),
    };
    let verdict = match (&rp, &rb) {
        (Some((ip, _)), Some((ib, _))) if ip <= ib => Verdict::Pass,
        (Some(_), None) => Verdict::Pass,
        _ => Verdict::Fail,
    };
    let evidence = format!(
        "target {target:.1} s = {:.0} % of the larger final seed-mean MTTF; reached by {}; by {}; \
         claim: PLATO's iteration <= the baseline's (first passage of seed means, no interval)",
        FRACTION_OF_BEST * 100.0,
        at(&plato.label, &rp),
        at(&base.label, &rb)
    );
    let n = mp.interval.n.min(mb.interval.n);
    let mut numbers = vec![quantity("target MTTF", "s", point(target, n))];
    for (label, r) in [(&plato.label, &rp), (&base.label, &rb)] {
        if let Some((i, m)) = r {
            numbers.push(quantity(
                format!("{label} reach iteration"),
                "iteration",
                point(*i as f64, m.interval.n),
            ));
            numbers.push(m.quantity(&format!("{label} MTTF at iteration {i}")));
        }
    }
    result(4, subject, verdict, evidence, numbers)
}

/// Each seed's training crashes of `label` summed over `from..to` (seeds
/// missing one of those iterations are left out).
fn crashes_over(data: &Data, label: &str, from: usize, to: usize) -> BTreeMap<u64, f64> {
    data.seeds(label)
        .filter_map(|(s, its)| {
            (from..to)
                .map(|i| its.get(&i).map(|r| r.training_crashes as f64))
                .sum::<Option<f64>>()
                .map(|c| (s, c))
        })
        .collect()
}

fn claim5(
    data: &Data,
    plato: &Arm,
    arms: &[Arm],
    switch: Result<usize, f64>,
    iterations: usize,
) -> Vec<ClaimResult> {
    let mixtures: Vec<&Arm> = arms.iter().filter(|a| is_mixture(a)).collect();
    if mixtures.is_empty() {
        return vec![na(
            5,
            plato.label.as_str(),
            "no DAgger or coaching method in this experiment",
        )];
    }
    let switch = match switch {
        Ok(at_iteration) => at_iteration,
        Err(canyon_length_m) => {
            let metres_per_iteration =
                plato.trainer.cost.target_speed_m_s * plato.trainer.flight_time_s;
            if metres_per_iteration <= 0.0 {
                return vec![na(5, plato.label.as_str(), "the target speed is 0")];
            }
            (canyon_length_m / metres_per_iteration).floor() as usize
        }
    };
    if switch >= iterations {
        return vec![na(
            5,
            plato.label.as_str(),
            format!(
                "the training flight never reaches the forest: switch at iteration {switch}, \
                 {iterations} iterations"
            ),
        )];
    }
    let ours = crashes_over(data, &plato.label, switch, iterations);
    mixtures
        .iter()
        .map(|m| {
            let subject = format!("{} vs {}", plato.label, m.label);
            let theirs = crashes_over(data, &m.label, switch, iterations);
            let d = paired(&ours, &theirs);
            if d.n < 2 {
                return na(
                    5,
                    subject,
                    format!(
                        "{} (seeds with every iteration {switch}..={})",
                        too_few_seeds(d.n),
                        iterations - 1
                    ),
                );
            }
            let ip = mean_interval(&ours.values().copied().collect::<Vec<_>>(), LEVEL);
            let im = mean_interval(&theirs.values().copied().collect::<Vec<_>>(), LEVEL);
            let evidence = format!(
                "training crashes over iterations {switch}..={} (the switch to the forest at \
                 iteration {switch}): {} {}, {} {}; difference {} over {} paired seeds; \
                 claim: interval below 0",
                iterations - 1,
                plato.label,
                fmt_ci(&ip, 2),
                m.label,
                fmt_ci(&im, 2),
                fmt_ci(&d, 2),
                d.n
            );
            let numbers = vec![
                quantity(
                    format!("{} crashes after the switch", plato.label),
                    "crashes",
                    ip,
                ),
                quantity(
                    format!("{} crashes after the switch", m.label),
                    "crashes",
                    im,
                ),
                quantity(
                    format!("{} - {} crashes after the switch", plato.label, m.label),
                    "crashes",
                    d,
                ),
            ];
            result(5, subject, strictly_below(&d, 0.0), evidence, numbers)
        })
        .collect()
}

fn claim6(data: &Data, platos: &[&Arm], iterations: usize) -> ClaimResult {
    let subject = platos
        .iter()
        .map(|a| a.label.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let Some(f) = iterations.checked_sub(1) else {
        return na(6, subject, "the experiment has no iterations");
    };
    let mut finals = Vec::new();
    for a in platos {
        match mttf_at(data, &a.label, f) {
            Some(m) => finals.push((*a, m)),
            None => {
                return na(
                    6,
                    subject,
                    format!(
                        "no records of {} at the final iteration {f} (incomplete run?)",
                        a.label
                    ),
                );
            }
        }
    }
    let Some(best) = finals
        .iter()
        .max_by(|x, y| x.1.interval.mean.total_cmp(&y.1.interval.mean))
    else {
        return na(6, subject, "no PLATO method");
    };
    if best.1.interval.mean <= 0.0 {
        return na(6, subject, "every final MTTF is 0 s");
    }
    let mut parts = vec![format!("best {}", fmt_mttf(&best.0.label, &best.1))];
    let mut numbers = vec![best.1.quantity(&format!("{} final MTTF", best.0.label))];
    let mut failing = Vec::new();
    for (a, m) in &finals {
        if a.label == best.0.label {
            continue;
        }
        let d = paired(&m.per_seed, &best.1.per_seed);
        if d.n < 2 {
            return na(6, subject, format!("{} (paired seeds)", too_few_seeds(d.n)));
        }
        let ratio = m.interval.mean / best.1.interval.mean;
        let works = ratio >= FRACTION_OF_BEST || d.upper() >= 0.0;
        if !works {
            failing.push(a.label.clone());
        }
        parts.push(format!(
            "{}, {:.0} % of the best, difference {} s: {}",
            fmt_mttf(&a.label, m),
            ratio * 100.0,
            fmt_ci(&d, 1),
            if works { "works" } else { "does not work" }
        ));
        numbers.push(m.quantity(&format!("{} final MTTF", a.label)));
        numbers.push(quantity(
            format!("{} - {} final MTTF", a.label, best.0.label),
            "s",
            d,
        ));
    }
    let verdict = if failing.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    let evidence = format!(
        "final iteration {f}: {}; claim: every lambda within {:.0} % of the best or not \
         significantly below it{}",
        parts.join("; "),
        FRACTION_OF_BEST * 100.0,
        if failing.is_empty() {
            String::new()
        } else {
            format!(" (fails: {})", failing.join(", "))
        }
    );
    result(6, subject, verdict, evidence, numbers)
}

/// Strict "a beats b in final MTTF" test shared by claims 7 and 8.
fn outperforms(claim: u8, data: &Data, a: &Arm, b: &Arm, iterations: usize) -> ClaimResult {
    let subject = format!("{} vs {}", a.label, b.label);
    match final_difference(data, a, b, iterations) {
        Err(reason) => na(claim, subject, reason),
        Ok((d, evidence, numbers)) => {
            let censored = numbers
                .iter()
                .take(2)
                .all(|q| q.capped_fraction.is_some_and(|c| c >= 1.0));
            let verdict = if censored {
                Verdict::Inconclusive
            } else {
                strictly_above(&d, 0.0)
            };
            result(
                claim,
                subject,
                verdict,
                format!("{evidence}; claim: interval above 0"),
                numbers,
            )
        }
    }
}

fn claim7(data: &Data, plato: &Arm, full: &[&Arm], iterations: usize) -> ClaimResult {
    if !observes_sensor(plato) {
        return na(
            7,
            "observation vs full state",
            "no PLATO method observing the sensor",
        );
    }
    let lambda = plato.method.lambda();
    let f = full
        .iter()
        .find(|a| a.method.lambda() == lambda)
        .unwrap_or(&full[0]);
    outperforms(7, data, plato, f, iterations)
}

fn claim8(data: &Data, plato: &Arm, gps: &Arm, iterations: usize) -> ClaimResult {
    outperforms(8, data, plato, gps, iterations)
}
