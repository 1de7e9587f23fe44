//! Swing-up of the torque-limited pendulum with plato-ilqg.
//!
//! The pendulum starts hanging at rest (θ = 0) and must reach the upright
//! equilibrium (θ = π) within 5 s (100 knots of 0.05 s) with at most 3 N m
//! of torque, less than `m g l`: it has to pump energy. The solver runs step
//! by step to print the objective of every iteration, then the plan is
//! replayed on the model.
//!
//! Run with `cargo run --example pendulum_swingup`.

use nalgebra::{SVector, Vector2};
use plato::dynamics::{Dynamics, Pendulum, PendulumParams};
use plato::ilqg::{Ilqg, IlqgConfig, Problem, QuadraticCost};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let pendulum = Pendulum::new(PendulumParams::default())?;
    let horizon = 100;
    let cost = QuadraticCost::diagonal(
        pendulum.clone(),
        Pendulum::upright(),          // reference state [π, 0]
        SVector::zeros(),             // reference torque, N m
        Vector2::new(0.1, 0.01),      // running weights on (θ, θ')
        SVector::<f64, 1>::new(0.01), // torque weight
        Vector2::new(100.0, 10.0),    // terminal weights
    )?;
    let mut solver = Ilqg::<2, 2, 1>::new(horizon, IlqgConfig::default())?;
    let x0 = Vector2::zeros();

    // No KL prior (λ = 0); the session keeps the problem for every iteration.
    let problem = Problem::without_prior(&pendulum, &cost);
    let mut session = solver.start(problem, &x0, None)?;
    let initial = session.solution().stats.initial_cost;
    println!("iteration   0: cost {initial:12.6}");
    let termination = loop {
        let report = session.iterate()?;
        let stats = &session.solution().stats;
        println!(
            "iteration {:3}: cost {:12.6}  step {:<9} regularisation {:.1e}",
            stats.iterations, report.cost, report.step, report.regularisation
        );
        if let Some(t) = report.termination {
            break t;
        }
    };
    let sol = session.finish();
    println!(
        "stopped: {termination:?} after {} iterations",
        sol.stats.iterations
    );

    // Replay the open-loop plan on the model.
    let mut x = x0;
    for u in &sol.controls {
        x = pendulum.step(&x, u);
    }
    let max_torque = sol.controls.iter().map(|u| u[0].abs()).fold(0.0, f64::max);
    println!(
        "final angle {:.4} rad (target π = {:.4}), rate {:.4} rad/s, largest torque {:.3} N m",
        x[0],
        std::f64::consts::PI,
        x[1],
        max_torque
    );
    println!(
        "first-control standard deviation of the max-entropy controller: {:.4} N m",
        sol.covariances[0][(0, 0)].sqrt()
    );
    if (x[0] - std::f64::consts::PI).abs() > 0.1 {
        return Err("the swing-up did not reach the top".into());
    }
    Ok(())
}
