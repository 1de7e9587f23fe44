//! PLATO and DAgger on a robot that is not the quadrotor: a point-mass
//! drone in a 2-D forest with a fan of range beams (see `robot.rs`, written
//! only against the crates' public APIs, as an outside project would).
//!
//! ```text
//! cargo run --release --example custom_robot            # 5 seeds, a few seconds
//! cargo run --release --example custom_robot -- --seeds 5
//! ```
//!
//! Prints, per method and iteration, the mean time to failure of the
//! learned policy (20 evaluation flights capped at 30 s, mean ± std over
//! seeds) and the training crashes per iteration.

mod robot;

use std::process::ExitCode;

use plato_algos::methods::{Dagger, Plato};
use plato_algos::{
    AlgoError, BetaSchedule, IterationRecord, LoopConfig, TaskTrainer, TeacherConfig,
    TrainingMethod,
};
use plato_ilqg::{IlqgConfig, MpcConfig};
use plato_policy::{GaussianMlp, MlpConfig, TrainConfig};

use robot::{ForestSettings, ForestTask, OBS_DIM};

/// The loop settings of this robot: `iterations` of `flight_time_s` of flight,
/// a 15-knot (0.75 s) iLQG teacher with temperature 0.02 (the controls'
/// Quu is ~0.1 here, so the teacher's samples have a std of ~0.4 m/s²).
pub fn loop_config(iterations: usize, flight_time_s: f64) -> LoopConfig<TrainConfig> {
    let teacher = TeacherConfig {
        horizon: 15,
        mpc: MpcConfig {
            solver: IlqgConfig {
                temperature: 0.02,
                ..IlqgConfig::default()
            },
            iterations_per_step: 1,
            first_step_iterations: 20,
            ..MpcConfig::default()
        },
        ..TeacherConfig::default()
    };
    LoopConfig {
        iterations,
        flight_time_s,
        teacher,
        sample_actions: true,
        control_noise: 0.2,
        fit: TrainConfig {
            epochs: 50,
            step_budget: 1500,
            ..TrainConfig::default()
        },
        diagnostics: Default::default(),
    }
}

/// PLATO's KL weight (dimensionless), chosen on tuning seeds 100-104 (see
/// docs/RESULTS.md, "A robot that is not the quadrotor").
pub const LAMBDA: f64 = 3.0;

/// A fresh 2×32 Gaussian MLP for the robot's observation.
pub fn learner(seed: u64) -> Result<GaussianMlp<2>, AlgoError> {
    GaussianMlp::new(
        OBS_DIM,
        MlpConfig {
            hidden: vec![32, 32],
            seed,
            ..MlpConfig::default()
        },
    )
    .map_err(|e| AlgoError::component("plato-policy", e))
}

/// Trains `method` on seed `seed`; one record per iteration.
pub fn run<M: TrainingMethod>(
    method: M,
    seed: u64,
    settings: ForestSettings,
    config: LoopConfig<TrainConfig>,
) -> Result<Vec<IterationRecord>, AlgoError> {
    let task = ForestTask::new(seed, settings);
    let mut trainer = TaskTrainer::with_task(task, learner(seed)?, method, config, seed)?;
    trainer.run(&mut ())
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

fn main() -> ExitCode {
    let (mut seeds, mut first_seed, mut lambda) = (5usize, 0u64, LAMBDA);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next().unwrap_or_default();
        match a.as_str() {
            "--seeds" if value.parse::<usize>().is_ok_and(|n| n > 0) => {
                seeds = value.parse().unwrap_or(seeds)
            }
            "--first-seed" if value.parse::<u64>().is_ok() => {
                first_seed = value.parse().unwrap_or(0)
            }
            "--lambda" if value.parse::<f64>().is_ok_and(|l| l >= 0.0) => {
                lambda = value.parse().unwrap_or(LAMBDA)
            }
            _ => {
                eprintln!("usage: custom_robot [--seeds N] [--first-seed K] [--lambda L]");
                return ExitCode::from(2);
            }
        }
    }
    let started = std::time::Instant::now();
    let settings = ForestSettings::default();
    let config = loop_config(10, 30.0);
    println!(
        "custom_robot: point-mass drone in a 2-D forest, {seeds} seeds x {} iterations of {} s, \
         {} evaluation flights capped at {} s",
        config.iterations, config.flight_time_s, settings.eval_flights, settings.eval_cap_s
    );
    let plato = Plato { lambda };
    let dagger = Dagger {
        schedule: BetaSchedule::OneZero,
    };
    let jobs: Vec<(String, u64)> = [plato.name(), dagger.name()]
        .into_iter()
        .flat_map(|m| (first_seed..first_seed + seeds as u64).map(move |s| (m.clone(), s)))
        .collect();
    // The jobs in parallel, one thread each (the evaluation inside uses rayon).
    let results: Vec<Result<Vec<IterationRecord>, AlgoError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|(name, seed)| {
                let (name, seed, config) = (name.clone(), *seed, config.clone());
                scope.spawn(move || {
                    if name == plato.name() {
                        run(plato, seed, settings, config)
                    } else {
                        run(dagger, seed, settings, config)
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(AlgoError::component_message(
                        "custom_robot",
                        "a training thread panicked",
                    ))
                })
            })
            .collect()
    });
    let mut records = Vec::new();
    for r in results {
        match r {
            Ok(rs) => records.extend(rs),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        }
    }
    println!(
        "\n{:<18} {:>4} {:>16} {:>22}",
        "method", "iter", "MTTF (s)", "training crashes/iter"
    );
    for name in [plato.name(), dagger.name()] {
        for i in 0..config.iterations {
            let rows: Vec<&IterationRecord> = records
                .iter()
                .filter(|r| r.method == name && r.iteration == i)
                .collect();
            let mttf: Vec<f64> = rows.iter().map(|r| r.mttf_s).collect();
            let crashes: Vec<f64> = rows.iter().map(|r| r.training_crashes as f64).collect();
            let (m, s) = mean_std(&mttf);
            let (c, cs) = mean_std(&crashes);
            println!("{name:<18} {i:>4} {m:>8.1} ± {s:<5.1} {c:>14.2} ± {cs:<5.2}");
        }
        let all: Vec<f64> = records
            .iter()
            .filter(|r| r.method == name)
            .map(|r| r.training_crashes as f64)
            .collect();
        println!(
            "{name:<18} training crashes per iteration, mean over all: {:.2}\n",
            mean_std(&all).0
        );
    }
    println!(
        "{} runs in {:.1} s",
        jobs.len(),
        started.elapsed().as_secs_f64()
    );
    ExitCode::SUCCESS
}
