//! Configurations shared by the tests.

use plato_quadrotor::{EvalConfig, TrainerConfig};

/// A tiny run: 3 iterations of 2 s, a short fit (5 epochs), one 1 s
/// evaluation flight.
pub fn tiny() -> TrainerConfig {
    let mut c = TrainerConfig {
        iterations: 3,
        flight_time_s: 2.0,
        evaluation: EvalConfig {
            flights: 1,
            max_flight_time_s: 1.0,
            ..EvalConfig::default()
        },
        ..TrainerConfig::quick()
    };
    c.training.epochs = 5;
    c
}
