//! DAgger mixing schedules `β_i`.

use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_f64};

/// Schedule of the DAgger mixing weight `β_i ∈ [0, 1]`: the probability, at
/// every control step of training iteration `i`, of executing the expert's
/// action instead of the learner's.
///
/// Iterations are counted from 0 (`i = 0, …, N − 1` for `N` iterations).
/// The linear schedules interpolate from `β_0 = 1` to `β = 0` at the real
/// iteration index `e` and stay at 0 afterwards:
/// `β_i = max(0, 1 − i / e)`, with
///
/// | schedule | end `e` | e.g. `N = 8` |
/// |---|---|---|
/// | [`LinearFull`](BetaSchedule::LinearFull) | `N − 1` (the last iteration) | 1, 6/7, …, 1/7, 0 |
/// | [`LinearHalf`](BetaSchedule::LinearHalf) | `N / 2` | 1, .75, .5, .25, 0, 0, 0, 0 |
/// | [`LinearQuarter`](BetaSchedule::LinearQuarter) | `N / 4` | 1, .5, 0, … |
/// | [`OneZero`](BetaSchedule::OneZero) | — | 1, 0, 0, … (the paper's "1-0": `β_i = 1[i = first]`) |
///
/// If `e = 0` (for example `LinearFull` with `N = 1`) the schedule is 1-0.
/// [`Constant`](BetaSchedule::Constant) is not in the paper; it is used in
/// tests and ablations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BetaSchedule {
    /// 1 at the first iteration, linearly down to 0 at the last.
    LinearFull,
    /// 1 at the first iteration, linearly down to 0 at iteration `N / 2`.
    LinearHalf,
    /// 1 at the first iteration, linearly down to 0 at iteration `N / 4`.
    LinearQuarter,
    /// 1 at the first iteration, 0 afterwards (the paper's "1-0").
    OneZero,
    /// The same `β` at every iteration.
    Constant {
        /// The mixing weight, in `[0, 1]`.
        beta: f64,
    },
}

impl BetaSchedule {
    /// `β_i` for iteration `iteration` (0-based) of `iterations`; always in
    /// `[0, 1]`. Iterations beyond the planned number keep the last value.
    pub fn beta(&self, iteration: usize, iterations: usize) -> f64 {
        let n = iterations.max(1) as f64;
        let end = match *self {
            BetaSchedule::LinearFull => n - 1.0,
            BetaSchedule::LinearHalf => n / 2.0,
            BetaSchedule::LinearQuarter => n / 4.0,
            BetaSchedule::OneZero => 0.0,
            BetaSchedule::Constant { beta } => return beta.clamp(0.0, 1.0),
        };
        if end <= 0.0 {
            return if iteration == 0 { 1.0 } else { 0.0 };
        }
        (1.0 - iteration as f64 / end).clamp(0.0, 1.0)
    }

    /// Short name used in method names: `linear_full`, `linear_half`,
    /// `linear_quarter`, `one_zero`, `constant_<β>`.
    pub fn name(&self) -> String {
        match self {
            BetaSchedule::LinearFull => "linear_full".into(),
            BetaSchedule::LinearHalf => "linear_half".into(),
            BetaSchedule::LinearQuarter => "linear_quarter".into(),
            BetaSchedule::OneZero => "one_zero".into(),
            BetaSchedule::Constant { beta } => format!("constant_{beta}"),
        }
    }

    /// Checks the schedule's parameters.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] if a constant `β` is not in `[0, 1]`.
    pub fn validate(&self, field: &str) -> Result<(), AlgoError> {
        if let BetaSchedule::Constant { beta } = *self {
            check_f64(
                &format!("{field}::Constant::beta"),
                beta,
                |b| (0.0..=1.0).contains(&b),
                "a value in [0, 1]",
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_schedules_match_the_table() {
        let full: Vec<f64> = (0..8)
            .map(|i| BetaSchedule::LinearFull.beta(i, 8))
            .collect();
        assert_eq!(full[0], 1.0);
        assert!((full[1] - 6.0 / 7.0).abs() < 1e-15);
        assert_eq!(full[7], 0.0);
        let half: Vec<f64> = (0..8)
            .map(|i| BetaSchedule::LinearHalf.beta(i, 8))
            .collect();
        assert_eq!(half, vec![1.0, 0.75, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0]);
        let quarter: Vec<f64> = (0..8)
            .map(|i| BetaSchedule::LinearQuarter.beta(i, 8))
            .collect();
        assert_eq!(quarter, vec![1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let oz: Vec<f64> = (0..4).map(|i| BetaSchedule::OneZero.beta(i, 4)).collect();
        assert_eq!(oz, vec![1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn degenerate_lengths_fall_back_to_one_zero() {
        assert_eq!(BetaSchedule::LinearFull.beta(0, 1), 1.0);
        assert_eq!(BetaSchedule::LinearFull.beta(1, 1), 0.0);
        assert_eq!(BetaSchedule::LinearQuarter.beta(0, 0), 1.0);
        assert_eq!(BetaSchedule::LinearQuarter.beta(1, 2), 0.0);
    }

    #[test]
    fn every_schedule_stays_in_unit_interval_and_is_monotone() {
        for s in [
            BetaSchedule::LinearFull,
            BetaSchedule::LinearHalf,
            BetaSchedule::LinearQuarter,
            BetaSchedule::OneZero,
        ] {
            for n in 1..20 {
                let mut last = 1.0;
                for i in 0..n + 3 {
                    let b = s.beta(i, n);
                    assert!((0.0..=1.0).contains(&b));
                    assert!(b <= last, "{s:?} not monotone at {i}/{n}");
                    last = b;
                }
            }
        }
    }

    #[test]
    fn constant_is_validated() {
        assert!(BetaSchedule::Constant { beta: 0.3 }.validate("m").is_ok());
        let err = BetaSchedule::Constant { beta: 1.5 }
            .validate("m")
            .unwrap_err();
        assert!(err.to_string().contains("m::Constant::beta"));
    }
}
