//! Criterion benches of plato-ilqg on the quadrotor point-to-point problem of
//! the crocoddyl comparison: 13 states (12 tangent), 4 motor speeds,
//! T = 33 knots, dt = 0.03 s, from rest at the origin (hover speeds as the
//! initial guess) to hover at (1, 0, 1) m.
//!
//! * `ilqg/iteration`: one solver iteration (backward pass, box QPs, line
//!   search with fused dynamics/cost derivatives), averaged over the
//!   iterations of cold solves (the solve is restarted, untimed, when it
//!   converges).
//! * `ilqg/cold_solve`: a full solve to convergence from the hover guess.
//! * `mpc/warm_step`, `mpc/warm_step_1iter`: a warm-started receding-horizon
//!   step in closed loop (the simulated vehicle flies the MPC's mean towards
//!   the goal; every 40 steps, untimed, it is put back at the origin with a
//!   cold re-plan), with the default budget of 2 iterations or with 1.
//! * `mpc/warm_step_noisy`: the same with seeded noise of ±2 rad/s on the
//!   executed motor speeds, so the measured state never equals the predicted
//!   one (no re-use of the shifted plan's Jacobians).
//!
//! Deterministic (fixed initial state, seeded ChaCha8 noise). Run with
//! `cargo bench -p plato --bench ilqg`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SVector, Vector3};
use plato::dynamics::quadrotor::{State, state_at_rest};
use plato::dynamics::{Dynamics, Quadrotor, QuadrotorParams};
use plato::ilqg::{Ilqg, IlqgConfig, Mpc, MpcConfig, Problem, QuadraticCost};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const T: usize = 33;

type QuadCost = QuadraticCost<Quadrotor, 13, 12, 4>;

/// Same weights as the crate's point-to-point test.
fn point_to_point_cost(quad: &Quadrotor, goal: &Vector3<f64>) -> QuadCost {
    let mut q = SVector::<f64, 12>::zeros();
    let mut qf = SVector::<f64, 12>::zeros();
    for i in 0..3 {
        q[i] = 1.0;
        q[3 + i] = 1.0;
        q[6 + i] = 0.1;
        q[9 + i] = 0.1;
        qf[i] = 1e3;
        qf[3 + i] = 1e2;
        qf[6 + i] = 1e2;
        qf[9 + i] = 10.0;
    }
    QuadraticCost::diagonal(
        quad.clone(),
        state_at_rest(goal),
        quad.hover_control(),
        q,
        SVector::repeat(1e-5),
        qf,
    )
    .expect("valid weights")
}

fn setup() -> (Quadrotor, QuadCost, State) {
    let quad = Quadrotor::new(QuadrotorParams::default()).expect("default parameters");
    let cost = point_to_point_cost(&quad, &Vector3::new(1.0, 0.0, 1.0));
    (quad, cost, state_at_rest(&Vector3::zeros()))
}

fn bench_solver(c: &mut Criterion) {
    let (quad, cost, x0) = setup();
    let hover = vec![quad.hover_control(); T];
    let mut solver = Ilqg::<13, 12, 4>::new(T, IlqgConfig::default()).expect("solver");
    {
        let sol = solver
            .solve(Problem::without_prior(&quad, &cost), &x0, Some(&hover))
            .expect("solve");
        eprintln!(
            "cold solve: {} iterations, {} rollouts, {} Jacobian evaluations, cost {:.4} -> {:.4}, {:?}",
            sol.stats.iterations,
            sol.stats.rollouts,
            sol.stats.jacobian_evaluations,
            sol.stats.initial_cost,
            sol.stats.cost,
            sol.stats.termination
        );
    }

    let problem = Problem::without_prior(&quad, &cost);
    c.bench_function("ilqg/iteration", |b| {
        b.iter_custom(|n| {
            let mut total = Duration::ZERO;
            let mut done = 0;
            while done < n {
                let mut session = solver.start(problem, &x0, Some(&hover)).expect("start");
                while done < n {
                    let t = Instant::now();
                    let report = session.iterate().expect("iterate");
                    total += t.elapsed();
                    black_box(report.cost);
                    done += 1;
                    if report.termination.is_some() {
                        break;
                    }
                }
            }
            total
        })
    });

    c.bench_function("ilqg/cold_solve", |b| {
        b.iter(|| {
            let sol = solver
                .solve(
                    Problem::without_prior(&quad, &cost),
                    black_box(&x0),
                    Some(&hover),
                )
                .expect("solve");
            black_box(sol.stats.cost)
        })
    });
}

/// Closed-loop receding-horizon steps; with `noise > 0` every executed motor
/// speed gets seeded uniform noise in `±noise` rad/s (as when PLATO executes
/// samples of the teacher), so the state never equals the prediction and no
/// Jacobian of the shifted plan can be re-used.
fn bench_mpc_with(c: &mut Criterion, name: &str, iterations_per_step: usize, noise: f64) {
    let (quad, cost, x0) = setup();
    let cfg = MpcConfig {
        iterations_per_step,
        ..Default::default()
    };
    let mut mpc = Mpc::<13, 12, 4>::new(T, cfg).expect("mpc");
    let mut rng = ChaCha8Rng::seed_from_u64(0x11c9);
    let mut noisy = |u: &SVector<f64, 4>| {
        if noise > 0.0 {
            u + SVector::<f64, 4>::from_fn(|_, _| rng.random_range(-noise..noise))
        } else {
            *u
        }
    };
    let mut x = x0;
    let mut k = 0usize;
    let mut iterations = 0usize;
    let mut steps = 0usize;
    let mut jacobians = 0usize;
    c.bench_function(name, |b| {
        b.iter_custom(|n| {
            let mut total = Duration::ZERO;
            for _ in 0..n {
                if k.is_multiple_of(40) {
                    mpc.reset();
                    x = x0;
                    let first = mpc.step(Problem::without_prior(&quad, &cost), &x);
                    x = quad.step(&x, &first.mean);
                }
                k += 1;
                let t = Instant::now();
                let step = mpc.step(Problem::without_prior(&quad, &cost), black_box(&x));
                total += t.elapsed();
                iterations += step.stats.iterations;
                jacobians += step.stats.jacobian_evaluations;
                steps += 1;
                x = quad.step(&x, &noisy(&step.mean));
            }
            total
        })
    });
    eprintln!(
        "{name}: {:.2} iterations and {:.1} Jacobian evaluations per warm step on average, {} failures",
        iterations as f64 / steps.max(1) as f64,
        jacobians as f64 / steps.max(1) as f64,
        mpc.failures()
    );
}

fn bench_mpc(c: &mut Criterion) {
    let budget = MpcConfig::default().iterations_per_step;
    bench_mpc_with(c, "mpc/warm_step", budget, 0.0);
    bench_mpc_with(c, "mpc/warm_step_1iter", 1, 0.0);
    bench_mpc_with(c, "mpc/warm_step_noisy", budget, 2.0);
}

criterion_group!(benches, bench_solver, bench_mpc);
criterion_main!(benches);
