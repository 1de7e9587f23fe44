//! PLATO, DAgger 1-0 and DART on a robot that is not the quadrotor: a
//! point-mass drone in a 2-D forest with a fan of range beams (`robot.rs`,
//! written only against the crates' public APIs, as an outside project
//! would).
//!
//! ```text
//! cargo run --release --example custom_robot            # 5 seeds, a few seconds
//! cargo run --release --example custom_robot -- --seeds 5 --first-seed 100 --lambda 3
//! ```
//!
//! Prints, per method and iteration, the mean time to failure of the
//! learned policy (20 evaluation flights capped at 30 s, mean ± std over
//! seeds) and the training failures (crashes and corridor exits) per
//! iteration.

mod robot;

use std::process::ExitCode;

use plato_algos::{
    AlgoError, BetaSchedule, Dagger, Dart, IterationRecord, LoopConfig, Plato, TaskTrainer,
    TrainingMethod, mean_std,
};
use plato_policy::{GaussianMlp, MlpConfig, TrainConfig};
use rayon::prelude::*;

use robot::{ForestTask, OBS_DIM};

/// The loop settings of this robot: `iterations` of `flight_time_s` of
/// flight, a 15-knot (0.75 s) teacher with temperature 0.02 (the controls'
/// Quu is ~0.1 here, so the teacher's samples have a std of ~0.4 m/s²),
/// 20 evaluation flights capped at 30 s.
pub fn loop_config(iterations: usize, flight_time_s: f64) -> LoopConfig<TrainConfig> {
    let mut c = LoopConfig::<TrainConfig>::default();
    (c.iterations, c.flight_time_s, c.control_noise) = (iterations, flight_time_s, 0.2);
    c.teacher.horizon = 15;
    c.teacher.mpc.solver.temperature = 0.02;
    (
        c.teacher.mpc.iterations_per_step,
        c.teacher.mpc.first_step_iterations,
    ) = (1, 20);
    (c.fit.epochs, c.fit.step_budget) = (50, 1500);
    c.evaluation.max_flight_time_s = 30.0;
    c
}

/// PLATO's KL weight (dimensionless), chosen on tuning seeds 100-104 (see
/// docs/RESULTS.md, "A robot that is not the quadrotor").
pub const LAMBDA: f64 = 0.5;

/// DART's noise scale `α`.
pub const DART_SCALE: f64 = 1.0;

/// Trains `method` on seed `seed` with a fresh 2×32 Gaussian MLP.
pub fn run<M: TrainingMethod<2>>(
    method: M,
    seed: u64,
    config: LoopConfig<TrainConfig>,
) -> Result<Vec<IterationRecord>, AlgoError> {
    let mlp = MlpConfig {
        hidden: vec![32, 32],
        seed,
        ..MlpConfig::default()
    };
    let learner = GaussianMlp::new(OBS_DIM, mlp)?;
    TaskTrainer::new(ForestTask::new(seed), learner, method, config, seed)?.run(&mut ())
}

/// `--seeds N --first-seed K --lambda L`.
fn arguments() -> Option<(usize, u64, f64)> {
    let (mut seeds, mut first, mut lambda) = (5, 0, LAMBDA);
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next()?;
        match flag.as_str() {
            "--seeds" => seeds = value.parse().ok().filter(|&n| n > 0)?,
            "--first-seed" => first = value.parse().ok()?,
            "--lambda" => lambda = value.parse().ok().filter(|&l: &f64| l >= 0.0)?,
            _ => return None,
        }
    }
    Some((seeds, first, lambda))
}

fn main() -> ExitCode {
    let Some((seeds, first_seed, lambda)) = arguments() else {
        eprintln!("usage: custom_robot [--seeds N] [--first-seed K] [--lambda L]");
        return ExitCode::from(2);
    };
    let started = std::time::Instant::now();
    let config = loop_config(10, 30.0);
    println!(
        "custom_robot: point-mass drone in a 2-D forest, {seeds} seeds x {} iterations of {} s, \
         {} evaluation flights capped at {} s",
        config.iterations,
        config.flight_time_s,
        config.evaluation.flights,
        config.evaluation.max_flight_time_s
    );
    let plato = Plato { lambda };
    let dagger = Dagger {
        schedule: BetaSchedule::OneZero,
    };
    let dart = Dart::<2>::new(DART_SCALE);
    let jobs: Vec<(usize, u64)> = (0..3)
        .flat_map(|m| (first_seed..first_seed + seeds as u64).map(move |s| (m, s)))
        .collect();
    let results: Result<Vec<Vec<IterationRecord>>, AlgoError> = jobs
        .par_iter()
        .map(|&(m, seed)| match m {
            0 => run(plato, seed, config.clone()),
            1 => run(dagger, seed, config.clone()),
            _ => run(dart, seed, config.clone()),
        })
        .collect();
    let records: Vec<IterationRecord> = match results {
        Ok(r) => r.into_iter().flatten().collect(),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let mut names: Vec<&str> = records.iter().map(|r| r.method.as_str()).collect();
    names.dedup();
    println!(
        "\n{:<18} {:>4} {:>16} {:>24}",
        "method", "iter", "MTTF (s)", "training failures/iter"
    );
    for name in &names {
        let of = |i: Option<usize>, f: &dyn Fn(&IterationRecord) -> f64| -> Vec<f64> {
            let rows = records.iter().filter(|r| r.method == *name);
            rows.filter(|r| i.is_none_or(|i| r.iteration == i))
                .map(f)
                .collect()
        };
        let failures = |r: &IterationRecord| r.training_failures() as f64;
        for i in 0..config.iterations {
            let (m, s) = mean_std(&of(Some(i), &|r| r.mttf_s));
            let (c, cs) = mean_std(&of(Some(i), &failures));
            println!("{name:<18} {i:>4} {m:>8.1} ± {s:<5.1} {c:>16.2} ± {cs:<5.2}");
        }
        let all = mean_std(&of(None, &failures)).0;
        println!("{name:<18} training failures per iteration, mean over all: {all:.2}\n");
    }
    println!(
        "{} runs in {:.1} s",
        jobs.len(),
        started.elapsed().as_secs_f64()
    );
    ExitCode::SUCCESS
}
