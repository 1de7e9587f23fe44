//! Online adaptation of PLATO's KL weight ([`LambdaAdaptation`]).

use nalgebra::{Cholesky, SVector};
use plato_policy::GaussianAction;
use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_f64};
use crate::teacher::precision_of;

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
    /// At every control step, the largest `λ` whose teacher stays within a
    /// trust region around the expert: the teacher's first-control mean
    /// `μ_λ` (in iLQG's local quadratic model) is at most `cost_rise` nats
    /// from the expert's Gaussian, `½ (μ_λ − μ*)ᵀ Σ*⁻¹ (μ_λ − μ*) ≤
    /// cost_rise`, which is the Q-value rise `ΔQ / α` of following the
    /// learner.
    TrustRegion,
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
/// * [`RiseSignal::TrustRegion`]: at every control step, the paper's rule in
///   iLQG's local model of the expert's solve. The KL term moves the first
///   control's mean to `μ_λ = μ* + (Quu + λ P)⁻¹ λ P (μ_θ − μ*)` (`Quu = α
///   Σ*⁻¹` from the expert's covariance, `P = Σ_θ⁻¹` the learner's
///   precision), whose cost rise over the expert's is `ΔQ = ½ (μ_λ − μ*)ᵀ
///   Quu (μ_λ − μ*)`; `λ_t` is the largest `λ ∈ [lambda_min, lambda_max]`
///   with `ΔQ / α ≤ cost_rise` (bisection in `log λ`). Where the expert's
///   Q-function is steep (near an obstacle, through the dynamics' effect on
///   the next state's value) the teacher stays close to the expert; where
///   it is flat the teacher follows the learner, as DAgger does. The
///   method's own `λ` is not used; `rate` neither.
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
    /// Tolerated rise `δ`, in `[0, 1e4]`; 0 (default) keeps `λ` fixed. A
    /// relative task-cost rise for [`RiseSignal::Executed`] and
    /// [`RiseSignal::Plan`], nats (`ΔQ / α`) for [`RiseSignal::TrustRegion`].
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
            |v| (0.0..=1e4).contains(&v),
            "a rise in [0, 1e4] (relative, or nats for the trust region)",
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

    /// Whether `λ` is chosen per step by [`trust_region`](Self::trust_region)
    /// (the expert is then solved before the teacher).
    pub(crate) fn per_step(&self) -> bool {
        self.follows(RiseSignal::TrustRegion)
    }

    /// [`RiseSignal::TrustRegion`]: the weight of this step, from the
    /// expert's Gaussian `expert` (covariance `α Quu⁻¹`, `alpha` the
    /// temperature) and the learner's `learner`. `None` if a covariance is
    /// not positive definite or `alpha` is not positive.
    pub(crate) fn trust_region<const NU: usize>(
        &self,
        expert: &GaussianAction<NU>,
        learner: &GaussianAction<NU>,
        alpha: f64,
    ) -> Option<f64> {
        let c = &self.config;
        let bounds = (c.cost_rise, c.lambda_min, c.lambda_max);
        (alpha > 0.0)
            .then(|| trust_region_lambda(expert, learner, alpha, bounds))
            .flatten()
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

/// The largest `λ ∈ [lo, hi]` whose first-control teacher mean stays within
/// `bound` nats of the expert's Gaussian (see [`RiseSignal::TrustRegion`]),
/// for the temperature `alpha > 0`: with `A = Σ*⁻¹` (so `Quu = α A`),
/// `d(λ) = (A + (λ/α) P)⁻¹ (λ/α) P (μ_θ − μ*)` and `ΔQ / α = ½ dᵀ A d`.
/// `None` if a covariance is not positive definite.
pub(crate) fn trust_region_lambda<const NU: usize>(
    expert: &GaussianAction<NU>,
    learner: &GaussianAction<NU>,
    alpha: f64,
    (bound, lo, hi): (f64, f64, f64),
) -> Option<f64> {
    let a = precision_of(&expert.covariance)?;
    let p = precision_of(&learner.covariance)?;
    let delta: SVector<f64, NU> = learner.mean - expert.mean;
    // Nats of the teacher's mean from the expert's at weight `lambda`.
    let nats = |lambda: f64| -> Option<f64> {
        let w = lambda / alpha;
        let d = Cholesky::new(a + p * w)?.solve(&(p * delta * w));
        Some(0.5 * d.dot(&(a * d)))
    };
    if nats(hi)? <= bound {
        return Some(hi);
    }
    if nats(lo)? > bound {
        return Some(lo);
    }
    let (mut low, mut high) = (lo.max(1e-12).ln(), hi.ln());
    for _ in 0..40 {
        let mid = 0.5 * (low + high);
        if nats(mid.exp())? <= bound {
            low = mid;
        } else {
            high = mid;
        }
    }
    Some(low.exp())
}

#[cfg(test)]
mod tests {
    use nalgebra::{SMatrix, Vector2};

    use super::*;

    fn gaussian(mean: [f64; 2], var: [f64; 2]) -> GaussianAction<2> {
        GaussianAction {
            mean: Vector2::new(mean[0], mean[1]),
            covariance: SMatrix::from_diagonal(&Vector2::new(var[0], var[1])),
        }
    }

    /// Nats of the closed-form teacher's mean from the expert at `lambda`.
    fn nats(e: &GaussianAction<2>, l: &GaussianAction<2>, alpha: f64, lambda: f64) -> f64 {
        let a = e.covariance.try_inverse().unwrap();
        let quu = a * alpha;
        let p = l.covariance.try_inverse().unwrap() * lambda;
        let mu = (quu + p).try_inverse().unwrap() * (quu * e.mean + p * l.mean);
        let d = mu - e.mean;
        0.5 * d.dot(&(a * d))
    }

    #[test]
    fn the_trust_region_weight_puts_the_teacher_on_the_boundary() {
        let expert = gaussian([0.0, 0.0], [1.0, 4.0]);
        let learner = gaussian([3.0, -2.0], [2.0, 1.0]);
        let alpha = 5.0;
        // The learner is 4.5 + 0.5 = 5 nats from the expert: a bound above
        // that admits the largest weight, a bound of 0 the smallest.
        assert_eq!(
            trust_region_lambda(&expert, &learner, alpha, (6.0, 0.1, 1e4)),
            Some(1e4)
        );
        assert_eq!(
            trust_region_lambda(&expert, &learner, alpha, (0.0, 0.1, 1e4)),
            Some(0.1)
        );
        for bound in [0.05, 0.5, 2.0] {
            let lambda = trust_region_lambda(&expert, &learner, alpha, (bound, 0.1, 1e4)).unwrap();
            assert!((nats(&expert, &learner, alpha, lambda) - bound).abs() < 1e-6 * (1.0 + bound));
        }
        // A steeper expert (smaller covariance: the Q-function rises fast)
        // lets the teacher's mean move less far at the same cost rise.
        let steep = gaussian([0.0, 0.0], [0.1, 0.4]);
        let moved = |e: &GaussianAction<2>| {
            let lambda = trust_region_lambda(e, &learner, alpha, (0.5, 0.1, 1e4)).unwrap();
            let quu = e.covariance.try_inverse().unwrap() * alpha;
            let p = learner.covariance.try_inverse().unwrap() * lambda;
            ((quu + p).try_inverse().unwrap() * (quu * e.mean + p * learner.mean) - e.mean).norm()
        };
        assert!(moved(&steep) < moved(&expert));
        // Not positive definite: no weight.
        let bad = gaussian([0.0, 0.0], [-1.0, 1.0]);
        assert_eq!(
            trust_region_lambda(&bad, &learner, alpha, (0.5, 0.1, 1e4)),
            None
        );
    }
}
