//! Which claims apply to an experiment, in claim order (the shared pieces
//! are in [`context`](super::context)).

use plato_algos::IterationRecord;

use super::context::{Ctx, Head};
use super::data::Data;
use super::roles::{is_baseline, is_coaching, is_dagger, primary_plato};
use super::{ClaimOptions, ClaimResult, performance, safety};
use crate::config::Arm;

/// Every claim that applies, by claim number.
pub(super) fn all(
    arms: &[Arm],
    records: &[IterationRecord],
    options: &ClaimOptions,
) -> Vec<ClaimResult> {
    let ctx = Ctx {
        data: Data::new(records),
        arms,
        iterations: arms.first().map_or(0, |a| a.trainer.iterations),
        margin: options.margin_fraction(),
    };
    let plato = match primary_plato(arms, options.primary.as_deref()) {
        Ok(p) => p,
        Err(why) => {
            let mut out = vec![Head::alone(1, None, "PLATO").na(why.clone())];
            out.extend(claim2_both(&ctx));
            for claim in [3, 4] {
                out.push(Head::alone(claim, None, "PLATO").na(why.clone()));
            }
            out.extend(performance::claim6(&ctx));
            out.push(Head::alone(9, None, "PLATO").na(why));
            return out;
        }
    };
    let mut out = vec![safety::claim1(&ctx, plato)];
    out.extend(claim2_both(&ctx));
    let baselines: Vec<&Arm> = arms.iter().filter(|a| is_baseline(a)).collect();
    if baselines.is_empty() {
        for claim in [3, 4] {
            out.push(
                Head::alone(claim, None, &plato.label)
                    .na("no baseline method (supervised, DAgger, coaching) in this experiment"),
            );
        }
    }
    out.extend(
        baselines
            .iter()
            .map(|b| performance::claim3(&ctx, plato, b)),
    );
    out.extend(
        baselines
            .iter()
            .map(|b| performance::claim4(&ctx, plato, b)),
    );
    out.extend(safety::claim5(&ctx, plato));
    out.extend(performance::claim6(&ctx));
    out.extend(performance::claim7(&ctx, plato));
    out.extend(performance::claim8(&ctx, plato));
    out.extend(safety::claim9(&ctx, plato));
    out
}

/// Claim 2 for the DAgger arms, then for the coaching arms.
fn claim2_both(ctx: &Ctx) -> [ClaimResult; 2] {
    let dagger: Vec<&Arm> = ctx.arms.iter().filter(|a| is_dagger(a)).collect();
    let coaching: Vec<&Arm> = ctx.arms.iter().filter(|a| is_coaching(a)).collect();
    [
        safety::claim2(ctx, "DAgger", &dagger),
        safety::claim2(ctx, "coaching", &coaching),
    ]
}
