//! The learner's output distribution and the [`Policy`] trait.

use nalgebra::{SMatrix, SVector};

use crate::error::PolicyError;

/// A Gaussian over the `NU` controls: `N(mean, covariance)`.
///
/// For the quadrotor the controls are the four motor angular velocities, so
/// `mean` is in rad/s and `covariance` in (rad/s)².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianAction<const NU: usize> {
    /// Mean control (raw units, e.g. rad/s).
    pub mean: SVector<f64, NU>,
    /// Covariance of the control (raw units squared, e.g. (rad/s)²).
    pub covariance: SMatrix<f64, NU, NU>,
}

impl<const NU: usize> GaussianAction<NU> {
    /// The precision `covariance⁻¹` (units 1/(rad/s)² for motor speeds),
    /// computed through a Cholesky factorisation.
    ///
    /// # Errors
    /// [`PolicyError::NotPositiveDefinite`] if the covariance is not
    /// (numerically) positive definite.
    pub fn precision(&self) -> Result<SMatrix<f64, NU, NU>, PolicyError> {
        let not_pd = || PolicyError::NotPositiveDefinite {
            what: "GaussianAction::covariance",
        };
        if self.covariance.iter().any(|v| !v.is_finite()) {
            return Err(not_pd());
        }
        let chol = self.covariance.cholesky().ok_or_else(not_pd)?;
        let p = chol.inverse();
        if p.iter().all(|v| v.is_finite()) {
            Ok(p)
        } else {
            Err(not_pd())
        }
    }
}

/// A stochastic policy: observation → Gaussian over `NU` controls.
///
/// Implementations must not allocate per call to [`act`](Policy::act) (after
/// any one-off warm-up) and must reject observations of the wrong length or
/// with non-finite entries with a [`PolicyError`].
pub trait Policy<const NU: usize> {
    /// Length of the observation vector this policy reads.
    fn observation_dim(&self) -> usize;

    /// The action distribution for one observation.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] if `observation.len() !=
    /// self.observation_dim()`, [`PolicyError::NonFinite`] if an entry is NaN
    /// or infinite (or the output overflows).
    fn act(&self, observation: &[f64]) -> Result<GaussianAction<NU>, PolicyError>;

    /// The action distributions for a batch of observations stored one
    /// after the other in `observations` (`actions.len()` of them, each
    /// [`observation_dim`](Policy::observation_dim) long): `actions[i]`
    /// becomes what [`act`](Policy::act) returns for observation `i`, bit
    /// for bit (an error of one observation does not stop the others).
    /// The default calls `act` once per observation; an implementation may
    /// evaluate them together (e.g. one sweep over a network's weights per
    /// layer) as long as every result stays that of `act`.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] if `observations.len() !=
    /// actions.len() * self.observation_dim()` (then `actions` is left
    /// unchanged).
    fn act_batch(
        &self,
        observations: &[f64],
        actions: &mut [Result<GaussianAction<NU>, PolicyError>],
    ) -> Result<(), PolicyError> {
        let d = self.observation_dim();
        if observations.len() != actions.len() * d {
            return Err(PolicyError::DimensionMismatch {
                what: "observations (batch: actions.len() * observation_dim)",
                expected: actions.len() * d,
                found: observations.len(),
            });
        }
        for (i, a) in actions.iter_mut().enumerate() {
            *a = self.act(&observations[i * d..(i + 1) * d]);
        }
        Ok(())
    }
}

impl<const NU: usize, P: Policy<NU> + ?Sized> Policy<NU> for &P {
    fn observation_dim(&self) -> usize {
        (**self).observation_dim()
    }

    fn act(&self, observation: &[f64]) -> Result<GaussianAction<NU>, PolicyError> {
        (**self).act(observation)
    }

    fn act_batch(
        &self,
        observations: &[f64],
        actions: &mut [Result<GaussianAction<NU>, PolicyError>],
    ) -> Result<(), PolicyError> {
        (**self).act_batch(observations, actions)
    }
}

impl<const NU: usize, P: Policy<NU> + ?Sized> Policy<NU> for Box<P> {
    fn observation_dim(&self) -> usize {
        (**self).observation_dim()
    }

    fn act(&self, observation: &[f64]) -> Result<GaussianAction<NU>, PolicyError> {
        (**self).act(observation)
    }

    fn act_batch(
        &self,
        observations: &[f64],
        actions: &mut [Result<GaussianAction<NU>, PolicyError>],
    ) -> Result<(), PolicyError> {
        (**self).act_batch(observations, actions)
    }
}
