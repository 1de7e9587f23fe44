//! Online adaptation of PLATO's KL weight `λ`: the paper's rule for
//! choosing `λ` ("raise it until the teacher's task cost starts to rise"),
//! applied at every control step instead of once over tuning runs.
//!
//! At each step both MPC solves are available: the teacher's `π_λ` (task
//! cost plus `λ` times the KL to the learner) and the label's `π*` (task cost
//! alone), both planned from the same state. The relative rise of the
//! teacher plan's task cost over the label plan's,
//! `r = (J(π_λ) − J(π*)) / max(J(π*), 1)`, says what following the learner
//! costs right now. With a tolerated rise `δ` the weight moves in log space,
//!
//! ```text
//! log λ ← clamp(log λ + η · clamp((δ − r) / δ, −1, 1), log λ_min, log λ_max)
//! ```
//!
//! so `λ` grows while the learner's pull is cheap (the learner has earned
//! trust: the teacher then flies more like the learner, as DAgger does) and
//! shrinks within a few steps where it is expensive (near obstacles, or while
//! the learner is still poor), keeping training flights safe. The method's
//! own `λ` is the starting value, and the adapted value carries over across
//! iterations (it is reset only with the trainer).

use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_f64};

/// Settings of the online `λ` adaptation (off by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct LambdaAdaptation {
    /// Tolerated relative task-cost rise `δ` of the teacher's plan over the
    /// label's, in `[0, 10]`; 0 (default) keeps `λ` fixed.
    pub cost_rise: f64,
    /// Largest change of `log λ` per control step `η`, in `(0, 1]`.
    /// Default 0.01 (an e-fold change takes at least 100 steps, 3 s).
    pub rate: f64,
    /// Smallest `λ`, in `(0, 1e9]`. Default 1.
    pub lambda_min: f64,
    /// Largest `λ`, in `[lambda_min, 1e9]`. Default 1e4.
    pub lambda_max: f64,
}

impl Default for LambdaAdaptation {
    fn default() -> Self {
        Self {
            cost_rise: 0.0,
            rate: 0.01,
            lambda_min: 1.0,
            lambda_max: 1e4,
        }
    }
}

impl LambdaAdaptation {
    /// Adaptation with tolerated rise `cost_rise` and the default rate and
    /// bounds.
    pub fn with_cost_rise(cost_rise: f64) -> Self {
        Self {
            cost_rise,
            ..Self::default()
        }
    }

    /// Whether `λ` is adapted.
    pub fn enabled(&self) -> bool {
        self.cost_rise > 0.0
    }

    /// Checks every field, naming the first invalid one with its range.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "LambdaAdaptation::cost_rise",
            self.cost_rise,
            |v| (0.0..=10.0).contains(&v),
            "a relative rise in [0, 10]",
        )?;
        check_f64(
            "LambdaAdaptation::rate",
            self.rate,
            |v| v > 0.0 && v <= 1.0,
            "a log-step in (0, 1]",
        )?;
        check_f64(
            "LambdaAdaptation::lambda_min",
            self.lambda_min,
            |v| v > 0.0 && v <= 1e9,
            "a weight in (0, 1e9]",
        )?;
        let min = self.lambda_min;
        check_f64(
            "LambdaAdaptation::lambda_max",
            self.lambda_max,
            |v| v >= min && v <= 1e9,
            "a weight in [lambda_min, 1e9]",
        )
    }

    /// The weight after one step at `lambda` that observed the teacher's
    /// plan task cost `teacher_cost` and the label's `label_cost`; `lambda`
    /// unchanged if either cost is not finite.
    pub fn update(&self, lambda: f64, teacher_cost: f64, label_cost: f64) -> f64 {
        if !(self.enabled() && teacher_cost.is_finite() && label_cost.is_finite()) {
            return lambda;
        }
        let rise = (teacher_cost - label_cost) / label_cost.max(1.0);
        let step = self.rate * ((self.cost_rise - rise) / self.cost_rise).clamp(-1.0, 1.0);
        (lambda.max(self.lambda_min) * step.exp()).clamp(self.lambda_min, self.lambda_max)
    }
}
