//! Time-varying linear-Gaussian controller.

use nalgebra::{Cholesky, SMatrix, SVector};
use plato_dynamics::Dynamics;

use crate::error::IlqgError;
use crate::prior::LinearGaussianPrior;
use crate::solution::Solution;

/// `u_t ~ N(ū_t + K_t (x ⊖ x̄_t), Σ_t)` for `t = 0 .. T−1`: the
/// controller of a [`Solution`], detached from the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearGaussianController<const NX: usize, const NDX: usize, const NU: usize> {
    states: Vec<SVector<f64, NX>>,
    controls: Vec<SVector<f64, NU>>,
    gains: Vec<SMatrix<f64, NU, NDX>>,
    covariances: Vec<SMatrix<f64, NU, NU>>,
    factors: Vec<SMatrix<f64, NU, NU>>,
}

fn lower_factor<const NU: usize>(cov: &SMatrix<f64, NU, NU>) -> SMatrix<f64, NU, NU> {
    Cholesky::new(*cov)
        .map(|c| c.l())
        .filter(|l| l.iter().all(|v| v.is_finite()))
        .unwrap_or_else(SMatrix::zeros)
}

impl<const NX: usize, const NDX: usize, const NU: usize> LinearGaussianController<NX, NDX, NU> {
    /// Builds the controller from nominal states `x̄_t`, controls `ū_t`,
    /// gains `K_t` and covariances `Σ_t` (equal lengths; `states` may have
    /// one extra element, which is ignored; at least one knot). All entries
    /// must be finite.
    pub fn new(
        states: Vec<SVector<f64, NX>>,
        controls: Vec<SVector<f64, NU>>,
        gains: Vec<SMatrix<f64, NU, NDX>>,
        covariances: Vec<SMatrix<f64, NU, NU>>,
    ) -> Result<Self, IlqgError> {
        let n = controls.len();
        if n == 0 {
            return Err(IlqgError::InvalidParameter {
                field: "controls",
                value: 0.0,
                allowed: "at least one knot",
            });
        }
        let mut states = states;
        if states.len() == n + 1 {
            states.pop();
        }
        for (field, len) in [
            ("states", states.len()),
            ("gains", gains.len()),
            ("covariances", covariances.len()),
        ] {
            if len != n {
                return Err(IlqgError::LengthMismatch {
                    field,
                    expected: n,
                    got: len,
                });
            }
        }
        let finite = states.iter().all(|v| v.iter().all(|x| x.is_finite()))
            && controls.iter().all(|v| v.iter().all(|x| x.is_finite()))
            && gains.iter().all(|v| v.iter().all(|x| x.is_finite()))
            && covariances.iter().all(|v| v.iter().all(|x| x.is_finite()));
        if !finite {
            return Err(IlqgError::InvalidParameter {
                field: "controller",
                value: f64::NAN,
                allowed: "finite entries",
            });
        }
        let factors = covariances.iter().map(lower_factor).collect();
        Ok(Self {
            states,
            controls,
            gains,
            covariances,
            factors,
        })
    }

    /// Copy of a solution's controller.
    pub fn from_solution(solution: &Solution<NX, NDX, NU>) -> Self {
        let n = solution.controls.len();
        Self {
            states: solution.states[..n].to_vec(),
            controls: solution.controls.clone(),
            gains: solution.gains.clone(),
            covariances: solution.covariances.clone(),
            factors: solution.covariances.iter().map(lower_factor).collect(),
        }
    }

    /// Number of knots `T`.
    pub fn len(&self) -> usize {
        self.controls.len()
    }

    /// Whether the controller has no knot.
    pub fn is_empty(&self) -> bool {
        self.controls.is_empty()
    }

    fn knot(&self, t: usize) -> usize {
        t.min(self.controls.len().saturating_sub(1))
    }

    /// Mean `ū_t + K_t (x ⊖ x̄_t)` (not clamped into the control box; `t`
    /// past the end uses the last knot).
    pub fn mean<D>(&self, dynamics: &D, t: usize, x: &SVector<f64, NX>) -> SVector<f64, NU>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let t = self.knot(t);
        self.mean_from_deviation(t, &dynamics.difference(&self.states[t], x))
    }

    /// Mean `ū_t + K_t dx` for a tangent deviation `dx = x ⊖ x̄_t`.
    pub fn mean_from_deviation(&self, t: usize, dx: &SVector<f64, NDX>) -> SVector<f64, NU> {
        let t = self.knot(t);
        self.controls[t] + self.gains[t] * dx
    }

    /// Sample `mean + L_t z` with `L_t L_tᵀ = Σ_t`, given a standard-normal
    /// vector `z` (so that the caller owns the random number generator).
    pub fn sample<D>(
        &self,
        dynamics: &D,
        t: usize,
        x: &SVector<f64, NX>,
        z: &SVector<f64, NU>,
    ) -> SVector<f64, NU>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let t = self.knot(t);
        self.mean(dynamics, t, x) + self.factors[t] * z
    }

    /// Nominal state `x̄_t`.
    pub fn state(&self, t: usize) -> &SVector<f64, NX> {
        &self.states[self.knot(t)]
    }

    /// Nominal control `ū_t`.
    pub fn control(&self, t: usize) -> &SVector<f64, NU> {
        &self.controls[self.knot(t)]
    }

    /// Gain `K_t`.
    pub fn gain(&self, t: usize) -> &SMatrix<f64, NU, NDX> {
        &self.gains[self.knot(t)]
    }

    /// Covariance `Σ_t`.
    pub fn covariance(&self, t: usize) -> &SMatrix<f64, NU, NU> {
        &self.covariances[self.knot(t)]
    }

    /// The same policy as a [`LinearGaussianPrior`] (`k_t = ū_t`,
    /// `x_ref,t = x̄_t`); fails if a covariance is not positive definite.
    pub fn to_prior(&self) -> Result<LinearGaussianPrior<NX, NDX, NU>, IlqgError> {
        LinearGaussianPrior::new(
            self.controls.clone(),
            self.gains.clone(),
            self.states.clone(),
            self.covariances.clone(),
        )
    }
}

// Here rather than in `solution.rs`, so that the solution does not depend on
// its controller (the controller is built from a solution).
impl<const NX: usize, const NDX: usize, const NU: usize> Solution<NX, NDX, NU> {
    /// A copy of the plan as a [`LinearGaussianController`].
    pub fn controller(&self) -> LinearGaussianController<NX, NDX, NU> {
        LinearGaussianController::from_solution(self)
    }
}
