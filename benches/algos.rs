//! Criterion benches of plato-algos: training control steps in the forest
//! with the laser (the paper's forest/laser task, default configuration).
//!
//! * `algos/plato_step`: one PLATO (λ = 10) training control step after one
//!   training iteration, so the learner is fitted and the adaptive teacher
//!   is active: laser sensing and observation noise, the learner's forward
//!   pass, the adaptive MPC solve `π_λ` (warm-started, 1 iteration), the
//!   label solve `π*` from the teacher's plan (1 iteration), sampling,
//!   control noise, the dataset append, one RK4 step, collision and
//!   envelope checks, world streaming.
//! * `algos/plato_step_first_knot`: the same with `π_λ` in closed form from
//!   the expert's first-knot controller (`AdaptiveSolve::FirstKnot`: one MPC
//!   solve).
//! * `algos/supervised_step`: the same with a single MPC solve (`π*`
//!   executed and labelled).
//! * `algos/eval_flight_10s`: one evaluation flight of a learned policy
//!   flying alone (sensing, forward pass, RK4, collision per step), capped
//!   at 10 s; the flight's length is printed so that the time per step can
//!   be derived.
//!
//! Simulated flight time per wall second is `dt / t_step` with dt = 0.03 s.
//! Everything is seeded. Run with `cargo bench -p plato --bench algos`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use plato::algos::{AdaptiveSolve, Method};
use plato::quadrotor::{EvalConfig, Trainer, TrainerConfig, evaluate_policy};

fn trained(method: Method, adaptive: AdaptiveSolve) -> Trainer {
    let mut config = TrainerConfig {
        iterations: 10,
        flight_time_s: 20.0,
        evaluation: EvalConfig {
            flights: 1,
            max_flight_time_s: 1.0,
            ..EvalConfig::default()
        },
        ..TrainerConfig::forest_laser()
    };
    config.teacher.adaptive = adaptive;
    let mut trainer = Trainer::new(config, method, 7).expect("valid configuration");
    trainer.run_iteration(&mut ()).expect("first iteration");
    trainer
}

fn training_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("algos");
    group.measurement_time(Duration::from_secs(10));
    let mut plato = trained(Method::Plato { lambda: 10.0 }, AdaptiveSolve::Mpc);
    group.bench_function("plato_step", |b| {
        b.iter(|| black_box(plato.step(&mut ()).expect("step")))
    });
    let mut plato = trained(Method::Plato { lambda: 10.0 }, AdaptiveSolve::FirstKnot);
    group.bench_function("plato_step_first_knot", |b| {
        b.iter(|| black_box(plato.step(&mut ()).expect("step")))
    });
    let mut supervised = trained(Method::Supervised, AdaptiveSolve::Mpc);
    group.bench_function("supervised_step", |b| {
        b.iter(|| black_box(supervised.step(&mut ()).expect("step")))
    });
    group.finish();
}

fn evaluation(c: &mut Criterion) {
    // A policy that flies for a while: three PLATO iterations of 30 s.
    let mut trainer =
        Trainer::new(TrainerConfig::quick(), Method::Plato { lambda: 10.0 }, 7).expect("config");
    for _ in 0..3 {
        trainer.run_iteration(&mut ()).expect("iteration");
    }
    let config = TrainerConfig {
        evaluation: EvalConfig {
            flights: 1,
            max_flight_time_s: 10.0,
            ..EvalConfig::default()
        },
        ..trainer.config().clone()
    };
    let probe = evaluate_policy(trainer.policy(), &config, 3, 0).expect("evaluation");
    eprintln!(
        "algos/eval_flight_10s: the benchmarked flight lasts {:.2} s ({} control steps)",
        probe.mttf_s,
        (probe.mttf_s / 0.03).round()
    );
    let mut group = c.benchmark_group("algos");
    group.sample_size(20);
    group.bench_function("eval_flight_10s", |b| {
        b.iter(|| {
            let r = evaluate_policy(trainer.policy(), &config, 3, 0).expect("evaluation");
            black_box(r.mttf_s)
        })
    });
    group.finish();
}

criterion_group!(benches, training_steps, evaluation);
criterion_main!(benches);
