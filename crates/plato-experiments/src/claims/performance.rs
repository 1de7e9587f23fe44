//! The performance claims 3, 4, 6, 7 and 8: MTTFs of the learned policies
//! (definitions in the [parent module](super)).

use plato_algos::Method;
use plato_quadrotor::ObservationKind;

use super::ClaimResult;
use super::context::{Compared, Ctx, Head, quantity};
use super::data::{ArmStat, fmt_mttf, mttf_area, mttf_at, point};
use super::roles::{Role, is_plato, observes_sensor, role};
use super::verdict::{Accept, CENSORED_SHARE, Sense};
use crate::config::Arm;

/// Share of the larger final MTTF that defines claim 4's first passage.
const FRACTION_OF_BEST: f64 = 0.8;

/// Both arms' final MTTF, or the N/A reason.
fn final_mttfs(ctx: &Ctx, a: &Arm, b: &Arm) -> Result<(usize, ArmStat, ArmStat), String> {
    let Some(f) = ctx.iterations.checked_sub(1) else {
        return Err("the experiment has no iterations".into());
    };
    let get = |arm: &Arm| {
        mttf_at(&ctx.data, &arm.label, f).ok_or_else(|| {
            format!(
                "no records of {} at the final iteration {f} (incomplete run?)",
                arm.label
            )
        })
    };
    Ok((f, get(a)?, get(b)?))
}

/// Whether the better of two MTTF statistics (the higher seed mean) has
/// more than [`CENSORED_SHARE`] of its flights at the cap, and the
/// sentence saying so (empty if not).
fn censoring(x: (&Arm, &ArmStat), y: (&Arm, &ArmStat)) -> (bool, String) {
    let (arm, stat) = if y.1.interval.mean > x.1.interval.mean {
        y
    } else {
        x
    };
    let capped = stat.capped.unwrap_or(0.0);
    if capped <= CENSORED_SHARE {
        return (false, String::new());
    }
    let cap = arm.trainer.evaluation.max_flight_time_s;
    let note = format!(
        "; censored: {} (the better arm) has {:.0} % of its flights at the {cap} s cap \
         (over {:.0} %), so these MTTFs are restricted means to {cap} s",
        arm.label,
        capped * 100.0,
        CENSORED_SHARE * 100.0
    );
    (true, note)
}

/// The comparison of the final MTTFs of `ours` and `reference` (claims 3,
/// 6, 7, 8), `lead` starting the evidence.
fn final_comparison(
    ctx: &Ctx,
    head: Head,
    (ours, reference): (&Arm, &Arm),
    accept: Accept,
    lead: &str,
) -> ClaimResult {
    let (f, mo, mr) = match final_mttfs(ctx, ours, reference) {
        Ok(x) => x,
        Err(why) => return head.na(why),
    };
    let c = match Compared::new(ctx, &mo, &mr, Sense::HigherIsBetter) {
        Ok(c) => c,
        Err(why) => return head.na(why),
    };
    let (censored, note) = censoring((ours, &mo), (reference, &mr));
    let evidence = format!(
        "{lead}final iteration {f}: {}; {}; {}{note}",
        fmt_mttf(&ours.label, &mo),
        fmt_mttf(&reference.label, &mr),
        c.describe(&reference.label, "s", 1)
    );
    let mut numbers = vec![
        mo.quantity(&format!("{} final MTTF", ours.label), "s"),
        mr.quantity(&format!("{} final MTTF", reference.label), "s"),
    ];
    let what = format!("{} - {} final MTTF", ours.label, reference.label);
    numbers.extend(c.quantities(&what, "s"));
    c.result(head, accept, censored, evidence, numbers)
}

/// Claim 3: PLATO's final MTTF is BETTER than or LEVEL with `base`'s.
pub(super) fn claim3(ctx: &Ctx, plato: &Arm, base: &Arm) -> ClaimResult {
    let head = Head::versus(3, None, &plato.label, &base.label);
    final_comparison(ctx, head, (plato, base), Accept::BetterOrLevel, "")
}

/// Claim 4: PLATO's area under the MTTF curve is BETTER than `base`'s.
pub(super) fn claim4(ctx: &Ctx, plato: &Arm, base: &Arm) -> ClaimResult {
    let head = Head::versus(4, None, &plato.label, &base.label);
    let n = ctx.iterations;
    let area = |a: &Arm| {
        mttf_area(&ctx.data, &a.label, n).ok_or_else(|| {
            format!(
                "no seed of {} has every iteration 0..={} (incomplete run?)",
                a.label,
                n.saturating_sub(1)
            )
        })
    };
    let (ap, ab) = match (area(plato), area(base)) {
        (Ok(p), Ok(b)) => (p, b),
        (Err(why), _) | (_, Err(why)) => return head.na(why),
    };
    let c = match Compared::new(ctx, &ap, &ab, Sense::HigherIsBetter) {
        Ok(c) => c,
        Err(why) => return head.na(format!("{why}, with every iteration")),
    };
    let (censored, note) = censoring((plato, &ap), (base, &ab));
    let (passage, mut extra) = first_passage(ctx, plato, base);
    let evidence = format!(
        "area under the MTTF curve (mean MTTF over iterations 0..={}): {}; {}; {}{note}; \
         first passage (descriptive, not part of the verdict): {passage}",
        n - 1,
        fmt_mttf(&plato.label, &ap),
        fmt_mttf(&base.label, &ab),
        c.describe(&base.label, "s", 1)
    );
    let mut numbers = vec![
        ap.quantity(&format!("{} MTTF area", plato.label), "s"),
        ab.quantity(&format!("{} MTTF area", base.label), "s"),
    ];
    let what = format!("{} - {} MTTF area", plato.label, base.label);
    numbers.extend(c.quantities(&what, "s"));
    numbers.append(&mut extra);
    c.result(head, Accept::Better, censored, evidence, numbers)
}

/// Each arm's first iteration whose seed-mean MTTF reaches 80 % of the
/// larger final seed-mean MTTF, in words and as numbers.
fn first_passage(ctx: &Ctx, a: &Arm, b: &Arm) -> (String, Vec<crate::claims::Quantity>) {
    let Ok((_, ma, mb)) = final_mttfs(ctx, a, b) else {
        return ("no final MTTF".into(), Vec::new());
    };
    let best = ma.interval.mean.max(mb.interval.mean);
    if best.is_nan() || best <= 0.0 {
        return ("both final MTTFs are 0 s".into(), Vec::new());
    }
    let target = FRACTION_OF_BEST * best;
    let n = ma.interval.n.min(mb.interval.n);
    let mut numbers = vec![quantity("first-passage target MTTF", "s", point(target, n))];
    let mut parts = Vec::new();
    for arm in [a, b] {
        let reach = (0..ctx.iterations).find_map(|i| {
            mttf_at(&ctx.data, &arm.label, i)
                .filter(|m| m.interval.mean >= target)
                .map(|m| (i, m))
        });
        match reach {
            Some((i, m)) => {
                parts.push(format!("{} at iteration {i}", arm.label));
                numbers.push(quantity(
                    format!("{} first-passage iteration", arm.label),
                    "iteration",
                    point(i as f64, m.interval.n),
                ));
            }
            None => parts.push(format!("{} never", arm.label)),
        }
    }
    let text = format!(
        "{:.0} % of the larger final seed-mean MTTF = {target:.1} s reached by {}",
        FRACTION_OF_BEST * 100.0,
        parts.join(", ")
    );
    (text, numbers)
}

/// Claim 6 (two or more PLATO arms observing the sensor with distinct λ):
/// each arm's final MTTF is LEVEL with or BETTER than the best arm's.
pub(super) fn claim6(ctx: &Ctx) -> Vec<ClaimResult> {
    let platos: Vec<&Arm> = ctx
        .arms
        .iter()
        .filter(|a| is_plato(a) && observes_sensor(a))
        .collect();
    let mut lambdas: Vec<f64> = platos.iter().map(|a| a.method.lambda()).collect();
    lambdas.sort_by(f64::total_cmp);
    lambdas.dedup();
    if lambdas.len() < 2 {
        return Vec::new();
    }
    let labels: Vec<&str> = platos.iter().map(|a| a.label.as_str()).collect();
    let all = labels.join(", ");
    let Some(f) = ctx.iterations.checked_sub(1) else {
        return vec![Head::alone(6, None, &all).na("the experiment has no iterations")];
    };
    let mut finals = Vec::new();
    for a in &platos {
        match mttf_at(&ctx.data, &a.label, f) {
            Some(m) => finals.push((*a, m.interval.mean)),
            None => {
                return vec![Head::alone(6, None, &all).na(format!(
                    "no records of {} at the final iteration {f} (incomplete run?)",
                    a.label
                ))];
            }
        }
    }
    let best = finals
        .iter()
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .map(|x| x.0);
    let Some(best) = best else {
        return Vec::new();
    };
    let lead = format!(
        "best lambda arm (highest final seed-mean MTTF): {}; this lambda works if LEVEL or \
         BETTER; ",
        best.label
    );
    platos
        .iter()
        .filter(|a| a.label != best.label)
        .map(|a| {
            let head = Head::versus(6, None, &a.label, &best.label);
            final_comparison(ctx, head, (a, best), Accept::BetterOrLevel, &lead)
        })
        .collect()
}

/// Claim 7: PLATO observing the sensor is BETTER than a PLATO arm
/// observing the full state (the same λ if there is one).
pub(super) fn claim7(ctx: &Ctx, plato: &Arm) -> Option<ClaimResult> {
    let full: Vec<&Arm> = ctx
        .arms
        .iter()
        .filter(|a| is_plato(a) && matches!(a.trainer.observation, ObservationKind::FullState(_)))
        .collect();
    let first = *full.first()?;
    if !observes_sensor(plato) {
        let head = Head::versus(7, None, &plato.label, &first.label);
        return Some(head.na(format!("{} does not observe the sensor", plato.label)));
    }
    let lambda = plato.method.lambda();
    let f = full
        .iter()
        .find(|a| a.method.lambda() == lambda)
        .copied()
        .unwrap_or(first);
    let head = Head::versus(7, None, &plato.label, &f.label);
    Some(final_comparison(ctx, head, (plato, f), Accept::Better, ""))
}

/// Claim 8: PLATO (and PLATO on the episodic conditions, if any) is BETTER
/// than each MPC-GPS arm.
pub(super) fn claim8(ctx: &Ctx, plato: &Arm) -> Vec<ClaimResult> {
    let episodic = ctx.arms.iter().find(|a| {
        a.label != plato.label
            && matches!(a.method, Method::PlatoEpisodic { lambda, .. } if lambda > 0.0)
    });
    let mut out = Vec::new();
    for g in ctx.arms.iter().filter(|a| role(a) == Role::MpcGps) {
        for p in std::iter::once(plato).chain(episodic) {
            let head = Head::versus(8, None, &p.label, &g.label);
            out.push(final_comparison(ctx, head, (p, g), Accept::Better, ""));
        }
    }
    out
}
