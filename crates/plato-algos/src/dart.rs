//! DART (Laskey, Lee, Fox, Dragan & Goldberg, CoRL 2017), a baseline that
//! is not in the PLATO paper, written against the public
//! [`TrainingMethod`] trait only: the expert acts with injected Gaussian
//! noise, and the labels are the noise-free expert's. After every fit the
//! noise covariance is set to the covariance of the learner's error on the
//! aggregated data, `Σ = (1/N) Σ_i (μ_θ(o_i) − μ*_i)(μ_θ(o_i) − μ*_i)ᵀ`,
//! scaled by `scale` (DART's `α`), so the expert visits the states the
//! learner's mistakes would lead to. Before the first fit the expert acts
//! with its own covariance (supervised learning).

use nalgebra::SMatrix;
use plato_policy::{Dataset, GaussianAction, Policy};

use crate::error::{AlgoError, check_f64};
use crate::seeds::TaskRng;
use crate::training_method::{Choice, Controller, Controllers, StepContext, TrainingMethod};

/// DART: the expert with noise matched to the learner's error.
///
/// ```
/// use plato_algos::{Dart, TrainingMethod};
/// let dart = Dart::<2>::new(1.0);
/// assert_eq!(TrainingMethod::<2>::name(&dart), "dart(scale=1)");
/// assert!(dart.noise().is_none()); // until the first fit
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dart<const NU: usize> {
    /// Multiplier of the learner's error covariance (DART's `α`), in
    /// `[0, 1e6]`.
    pub scale: f64,
    /// The injected noise covariance (none before the first fit).
    noise: Option<SMatrix<f64, NU, NU>>,
}

impl<const NU: usize> Dart<NU> {
    /// DART with noise `scale` times the learner's error covariance.
    pub fn new(scale: f64) -> Self {
        Dart { scale, noise: None }
    }

    /// The injected noise covariance (control units squared), once the
    /// learner has been fitted.
    pub fn noise(&self) -> Option<&SMatrix<f64, NU, NU>> {
        self.noise.as_ref()
    }
}

impl<const NU: usize> TrainingMethod<NU> for Dart<NU> {
    fn name(&self) -> String {
        format!("dart(scale={})", self.scale)
    }

    fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "Method::Dart::scale",
            self.scale,
            |v| (0.0..=1e6).contains(&v),
            "a scale in [0, 1e6]",
        )
    }

    fn choose(
        &self,
        _step: &StepContext,
        controllers: &Controllers<NU>,
        _rng: &mut TaskRng,
    ) -> Result<Choice<NU>, AlgoError> {
        let expert = controllers
            .expert
            .ok_or_else(|| AlgoError::component_message("dart", "the expert was not solved"))?;
        let executed = match self.noise {
            Some(covariance) => Controller {
                action: GaussianAction {
                    mean: expert.action.mean,
                    covariance,
                },
                ..expert
            },
            None => expert,
        };
        Ok(Choice {
            executed,
            label: Some(expert),
        })
    }

    fn after_fit(&mut self, learner: &dyn Policy<NU>, data: &Dataset<NU>) -> Result<(), AlgoError> {
        let mut sum = SMatrix::<f64, NU, NU>::zeros();
        for i in 0..data.len() {
            let (Some(o), Some(target)) = (data.observation(i), data.target_mean(i)) else {
                continue;
            };
            let error = learner.act(o)?.mean - target;
            sum += error * error.transpose();
        }
        self.noise = (!data.is_empty()).then(|| sum * (self.scale / data.len() as f64));
        Ok(())
    }
}
