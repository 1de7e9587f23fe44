//! The evaluation protocol of learned policies ([`EvalProtocol`]): how many
//! flights, their cap and their control noise.

use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_f64, check_usize};

/// How learned policies are evaluated after every iteration: `flights`
/// flights of the policy alone (its mean action plus `control_noise`), each
/// until the first failure or the cap `max_flight_time_s`; the mean flight
/// time is the mean time to failure (MTTF), a restricted mean when flights
/// reach the cap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalProtocol {
    /// Flights per evaluation, in `1..=10000`. Default 20 (the paper's).
    pub flights: usize,
    /// Cap of each flight (s), in `(0, 1e5]`. Default 60 s.
    pub max_flight_time_s: f64,
    /// Standard deviation of the noise added to each executed control entry
    /// (control units), `≥ 0`. Default 0.
    pub control_noise: f64,
}

impl Default for EvalProtocol {
    fn default() -> Self {
        Self {
            flights: 20,
            max_flight_time_s: 60.0,
            control_noise: 0.0,
        }
    }
}

impl EvalProtocol {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("EvalProtocol::flights", self.flights, 1, 10_000)?;
        check_f64(
            "EvalProtocol::max_flight_time_s",
            self.max_flight_time_s,
            |v| v > 0.0 && v <= 1e5,
            "a duration in (0, 1e5] s",
        )?;
        check_f64(
            "EvalProtocol::control_noise",
            self.control_noise,
            |v| v >= 0.0,
            "a standard deviation >= 0",
        )
    }

    /// Control steps of one capped flight at control period `dt` (s),
    /// rounded, at least 1.
    pub fn cap_steps(&self, dt: f64) -> usize {
        ((self.max_flight_time_s / dt).round() as usize).max(1)
    }
}
