//! A quick, criterion-free timing of the quadrotor problem of
//! `benches/ilqg.rs` (13 states, 4 motor speeds, T = 33, dt = 0.03 s, from
//! rest at the origin to hover at (1, 0, 1) m), for alternating runs of two
//! builds on a shared, noisy machine:
//!
//! * `iteration`: one solver iteration, as the mean over batches of 4 cold
//!   solves from the hover guess (only `Session::iterate` is timed);
//! * `warm_step`: one warm-started MPC step (default budget) in closed loop,
//!   the mean over batches of 80 steps, with an untimed reset and cold
//!   re-plan every 40 steps (as `mpc/warm_step`).
//!
//! Prints the median and the smallest batch mean in µs:
//!
//! ```text
//! cargo run --release -p plato-ilqg --example quadrotor_timing -- 2.0
//! ```
//!
//! (the argument is the seconds spent on each figure).

use std::time::{Duration, Instant};

use nalgebra::{SVector, Vector3};
use plato_dynamics::quadrotor::{State, state_at_rest};
use plato_dynamics::{Dynamics, Quadrotor, QuadrotorParams};
use plato_ilqg::{Ilqg, IlqgConfig, Mpc, MpcConfig, Problem, QuadraticCost};

type QuadCost = QuadraticCost<Quadrotor, 13, 12, 4>;

const T: usize = 33;

/// The point-to-point cost of the benches.
fn cost(quad: &Quadrotor) -> QuadCost {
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
    let goal = state_at_rest(&Vector3::new(1.0, 0.0, 1.0));
    QuadraticCost::diagonal(
        quad.clone(),
        goal,
        quad.hover_control(),
        q,
        SVector::repeat(1e-5),
        qf,
    )
    .expect("valid weights")
}

/// Median and minimum.
fn summary(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0])
}

/// Batch means of one iteration (µs) for `secs` seconds.
fn iteration_means(quad: &Quadrotor, cost: &QuadCost, x0: &State, secs: f64) -> Vec<f64> {
    let hover = vec![quad.hover_control(); T];
    let mut solver = Ilqg::<13, 12, 4>::new(T, IlqgConfig::default()).expect("solver");
    let problem = Problem::without_prior(quad, cost);
    let mut means = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        let (mut total, mut n) = (Duration::ZERO, 0u32);
        for _ in 0..4 {
            let mut session = solver.start(problem, x0, Some(&hover)).expect("start");
            loop {
                let t = Instant::now();
                let report = session.iterate().expect("iterate");
                total += t.elapsed();
                n += 1;
                std::hint::black_box(report.cost);
                if report.termination.is_some() {
                    break;
                }
            }
        }
        means.push(total.as_secs_f64() * 1e6 / f64::from(n));
    }
    means
}

/// Batch means of one closed-loop warm MPC step (µs) for `secs` seconds.
fn warm_step_means(quad: &Quadrotor, cost: &QuadCost, x0: &State, secs: f64) -> Vec<f64> {
    let mut mpc = Mpc::<13, 12, 4>::new(T, MpcConfig::default()).expect("mpc");
    let problem = Problem::without_prior(quad, cost);
    let (mut x, mut k) = (*x0, 0usize);
    let mut means = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        let mut total = Duration::ZERO;
        for _ in 0..80 {
            if k.is_multiple_of(40) {
                mpc.reset();
                x = *x0;
                let first = mpc.step(problem, &x);
                x = quad.step(&x, &first.mean);
            }
            k += 1;
            let t = Instant::now();
            let step = mpc.step(problem, std::hint::black_box(&x));
            total += t.elapsed();
            x = quad.step(&x, &step.mean);
        }
        means.push(total.as_secs_f64() * 1e6 / 80.0);
    }
    means
}

fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let quad = Quadrotor::new(QuadrotorParams::default()).expect("default parameters");
    let cost = cost(&quad);
    let x0 = state_at_rest(&Vector3::zeros());
    let (im, imin) = summary(iteration_means(&quad, &cost, &x0, secs));
    let (wm, wmin) = summary(warm_step_means(&quad, &cost, &x0, secs));
    println!("iteration median {im:.1} min {imin:.1} warm_step median {wm:.1} min {wmin:.1} (µs)");
}
