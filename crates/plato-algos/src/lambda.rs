//! Online adaptation of PLATO's KL weight ([`LambdaAdaptation`]).

use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_f64};

/// Which task-cost rise drives the adaptation (see [`LambdaAdaptation`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RiseSignal {
    /// The executed flight's mean task cost per step of each iteration
    /// against iteration 0's; one update per iteration.
    #[default]
    Executed,
    /// The teacher plan's task cost against the label plan's at every
    /// control step.
    Plan,
}

/// Online adaptation of PLATO's KL weight `λ`: the paper's rule for
/// choosing `λ` ("raise it until the teacher's task cost starts to rise"),
/// applied during training instead of once over tuning runs.
///
/// A relative task-cost rise `r` says what following the learner costs. With
/// a tolerated rise `δ` the weight moves in log space,
///
/// ```text
/// log λ ← clamp(log λ + η · clamp((δ − r) / δ, −1, 1), log λ_min, log λ_max)
/// ```
///
/// so `λ` grows while the learner's pull is cheap (the learner has earned
/// trust: the teacher then flies more like the learner, as DAgger does) and
/// shrinks where it is expensive. The method's own `λ` is the starting
/// value. Two signals ([`RiseSignal`]):
///
/// * [`RiseSignal::Executed`] (default): after each iteration, the mean task
///   cost per step of the executed training flight against that of
///   iteration 0 (the expert's own flight, before any learner exists):
///   exactly the quantity of the paper's rule, one update per iteration.
/// * [`RiseSignal::Plan`]: at every control step, the teacher plan's task
///   cost `J(π_λ)` against the label plan's `J(π*)` from the same state,
///   `r = (J(π_λ) − J(π*)) / max(J(π*), 1)`. Measured on tuning seeds this
///   signal is weak (the KL term bends only the first control, the rest of
///   the plan re-optimises, so `r` stays small) and `λ` runs to its maximum:
///   the teacher then flies like DAgger 1-0 and crashes as often (see
///   docs/RESULTS.md). Kept for that comparison.
///
/// These are its settings (off by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct LambdaAdaptation {
    /// Tolerated relative task-cost rise `δ` of the teacher's plan over the
    /// label's, in `[0, 10]`; 0 (default) keeps `λ` fixed.
    pub cost_rise: f64,
    /// Largest change of `log λ` per update `η`, in `(0, 1]`. Default
    /// `ln 2` (at most a doubling or halving per iteration with
    /// [`RiseSignal::Executed`]; use about 0.01 per step with
    /// [`RiseSignal::Plan`]).
    pub rate: f64,
    /// Which rise drives the updates. Default [`RiseSignal::Executed`].
    pub signal: RiseSignal,
    /// Smallest `λ`, in `(0, 1e9]`. Default 1.
    pub lambda_min: f64,
    /// Largest `λ`, in `[lambda_min, 1e9]`. Default 1e4.
    pub lambda_max: f64,
}

impl Default for LambdaAdaptation {
    fn default() -> Self {
        Self {
            cost_rise: 0.0,
            rate: std::f64::consts::LN_2,
            signal: RiseSignal::Executed,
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

    /// The weight after one update at `lambda` that observed the task cost
    /// `cost` against the reference `reference` (teacher plan against label
    /// plan, or executed flight against iteration 0): rise
    /// `(cost − reference) / max(reference, 1)`. `lambda` unchanged if
    /// adaptation is off or either cost is not finite.
    pub fn update(&self, lambda: f64, cost: f64, reference: f64) -> f64 {
        if !(self.enabled() && cost.is_finite() && reference.is_finite()) {
            return lambda;
        }
        let rise = (cost - reference) / reference.max(1.0);
        let step = self.rate * ((self.cost_rise - rise) / self.cost_rise).clamp(-1.0, 1.0);
        (lambda.max(self.lambda_min) * step.exp()).clamp(self.lambda_min, self.lambda_max)
    }
}

/// The KL weight of a run's method as training goes on: the method's own
/// `λ`, moved by [`LambdaAdaptation`] when it is enabled and the method
/// adapts (every update of `λ` is made here).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AdaptiveLambda {
    config: LambdaAdaptation,
    adapts: bool,
    lambda: f64,
    /// Mean task cost per step of iteration 0's flight (the reference of
    /// [`RiseSignal::Executed`]).
    reference: Option<f64>,
}

impl AdaptiveLambda {
    /// Starts at the method's `lambda`; `adapts` is whether the method
    /// follows `config`.
    pub(crate) fn new(config: LambdaAdaptation, adapts: bool, lambda: f64) -> Self {
        Self {
            config,
            adapts,
            lambda,
            reference: None,
        }
    }

    /// The weight in force (the method's own if it does not adapt).
    pub(crate) fn current(&self, method_lambda: f64) -> f64 {
        if self.adapts {
            self.lambda
        } else {
            method_lambda
        }
    }

    fn follows(&self, signal: RiseSignal) -> bool {
        self.adapts && self.config.enabled() && self.config.signal == signal
    }

    /// [`RiseSignal::Plan`]: after a step solved with weight `lambda`, whose
    /// teacher plan had task cost `teacher_cost` and whose label plan
    /// `label_cost`.
    pub(crate) fn after_step(&mut self, lambda: f64, teacher_cost: f64, label_cost: f64) {
        if self.follows(RiseSignal::Plan) {
            self.lambda = self.config.update(lambda, teacher_cost, label_cost);
        }
    }

    /// Whether [`after_step`](Self::after_step) needs the plans' costs.
    pub(crate) fn wants_plan_costs(&self) -> bool {
        self.follows(RiseSignal::Plan)
    }

    /// [`RiseSignal::Executed`]: after iteration `iteration` whose executed
    /// flight had mean task cost `cost` per step (iteration 0 sets the
    /// reference).
    pub(crate) fn after_iteration(&mut self, iteration: usize, cost: f64) {
        if !self.follows(RiseSignal::Executed) {
            return;
        }
        match self.reference {
            None if iteration == 0 => self.reference = Some(cost),
            Some(reference) => self.lambda = self.config.update(self.lambda, cost, reference),
            None => {}
        }
    }
}
