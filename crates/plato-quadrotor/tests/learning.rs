//! End-to-end learning on a small forest with the laser: PLATO's learned
//! policy improves clearly over its first iteration, over several seeds, and
//! PLATO crashes far less during training than DAgger 1-0.

use plato_algos::{BetaSchedule, IterationRecord, Method, mean_std};
use plato_quadrotor::{TrainerConfig, train};
use rayon::prelude::*;

const SEEDS: u64 = 5;

fn runs(method: Method) -> Vec<Vec<IterationRecord>> {
    (0..SEEDS)
        .into_par_iter()
        .map(|seed| train(TrainerConfig::quick(), method, seed).expect("training run"))
        .collect()
}

#[test]
fn plato_learns_and_crashes_less_than_dagger() {
    let config = TrainerConfig::quick();
    let n = config.iterations;
    let plato = runs(Method::Plato { lambda: 10.0 });
    let dagger = runs(Method::Dagger {
        schedule: BetaSchedule::OneZero,
    });

    // Paired improvement of the MTTF from iteration 0 (the policy after one
    // round of data) to the last iteration, over the seeds.
    let gains: Vec<f64> = plato
        .iter()
        .map(|r| r[n - 1].mttf_s - r[0].mttf_s)
        .collect();
    let (mean, sd) = mean_std(&gains);
    let se = sd / (gains.len() as f64).sqrt();
    let table: Vec<Vec<f64>> = plato
        .iter()
        .map(|r| r.iter().map(|x| x.mttf_s).collect())
        .collect();
    assert!(
        mean > 2.0 * se && mean > 1.0,
        "PLATO MTTF gain {mean:.2} s (standard error {se:.2} s); MTTF per seed and iteration: {table:?}"
    );

    let crashes = |r: &[Vec<IterationRecord>]| -> usize {
        r.iter()
            .map(|s| s.iter().map(|x| x.training_crashes).sum::<usize>())
            .sum()
    };
    let (cp, cd) = (crashes(&plato), crashes(&dagger));
    assert!(cp < cd, "training crashes: PLATO {cp}, DAgger 1-0 {cd}");
    // PLATO stays about as safe as MPC: well under one crash per iteration
    // on average (each iteration is 30 s here).
    assert!(
        (cp as f64) < 0.5 * (SEEDS as f64) * (n as f64),
        "PLATO crashed {cp} times in {} iterations",
        SEEDS as usize * n
    );
    // DAgger 1-0 executes only the learner after the first iteration, PLATO never.
    for r in &dagger {
        assert_eq!(r[0].learner_fraction, 0.0);
        assert!(r[1..].iter().all(|x| x.learner_fraction == 1.0));
    }
    assert!(plato.iter().flatten().all(|x| x.learner_fraction == 0.0));
    // Same first iteration for both (supervised data, same seeds).
    for (p, d) in plato.iter().zip(&dagger) {
        assert_eq!(p[0].mttf_s, d[0].mttf_s);
    }
}
