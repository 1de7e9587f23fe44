//! The learned policy as the training methods see it: the [`Learner`]
//! trait (act as a Gaussian, fit on the weighted dataset with a warm
//! start), implemented by plato-policy's [`GaussianMlp`].

use nalgebra::DMatrix;
use plato_policy::{Dataset, GaussianAction, GaussianMlp, Policy, TrainConfig};

use crate::error::AlgoError;

/// A policy `π_θ(u | o)` that can be trained by supervised regression on
/// labelled observations `(o, μ_label, Σ_label⁻¹)` (the [`Dataset`]).
///
/// Acting is [`Policy::act`] (a Gaussian over the `NU` controls). The
/// training methods call [`fit`](Learner::fit) once per iteration on the
/// whole aggregated dataset; an implementation should warm-start from its
/// current parameters (as the paper's learner does).
pub trait Learner<const NU: usize>: Policy<NU> {
    /// Settings of one fit (epochs, learning rate, …).
    type FitConfig: Clone + std::fmt::Debug;

    /// Fits the policy on `data` with `config`, drawing its randomness
    /// (e.g. minibatch order) from `seed`; returns the final training loss
    /// (finite, or NaN if the learner does not report one).
    ///
    /// # Errors
    /// If the fit fails (the learner should then keep its old parameters).
    fn fit(
        &mut self,
        data: &Dataset<NU>,
        config: &Self::FitConfig,
        seed: u64,
    ) -> Result<f64, AlgoError>;

    /// The mean `μ_θ(o)` and its Jacobian `∂μ_θ/∂o`, written into
    /// `jacobian` (an `NU × observation_dim` matrix), for MPC-GPS's
    /// linearised learner. Default: an error (then MPC-GPS cannot train
    /// this learner).
    ///
    /// # Errors
    /// If the learner has no Jacobian, or `observation`/`jacobian` have the
    /// wrong length.
    fn mean_jacobian(
        &self,
        observation: &[f64],
        jacobian: &mut DMatrix<f64>,
    ) -> Result<GaussianAction<NU>, AlgoError> {
        let _ = (observation, jacobian);
        Err(AlgoError::config(
            "Learner::mean_jacobian",
            "unsupported",
            "a learner with a mean Jacobian (needed by MPC-GPS)",
        ))
    }
}

impl<const NU: usize> Learner<NU> for GaussianMlp<NU> {
    type FitConfig = TrainConfig;

    fn fit(
        &mut self,
        data: &Dataset<NU>,
        config: &TrainConfig,
        seed: u64,
    ) -> Result<f64, AlgoError> {
        let config = TrainConfig {
            seed,
            ..config.clone()
        };
        let report = GaussianMlp::fit(self, data, &config)?;
        Ok(report.final_loss)
    }

    fn mean_jacobian(
        &self,
        observation: &[f64],
        jacobian: &mut DMatrix<f64>,
    ) -> Result<GaussianAction<NU>, AlgoError> {
        if jacobian.shape() != (NU, observation.len()) {
            return Err(AlgoError::config(
                "Learner::mean_jacobian::jacobian",
                format!("{}x{}", jacobian.nrows(), jacobian.ncols()),
                format!("a {NU}x{} matrix", observation.len()),
            ));
        }
        Ok(self.mean_jacobian_to_slice(observation, jacobian.as_mut_slice())?)
    }
}
