//! The learner's closed-form covariance from the teachers' precisions.

use nalgebra::{DMatrix, SMatrix};

use crate::dataset::Dataset;
use crate::error::PolicyError;

/// Eigenvalues of the average precision below `COVARIANCE_EIGEN_FLOOR · λ_max`
/// are raised to that value before inverting (so a never-supervised control
/// direction gets a large but finite variance).
pub const COVARIANCE_EIGEN_FLOOR: f64 = 1e-9;

/// The learner's closed-form covariance `Σ_θ = P̄⁻¹`, `P̄ = (1/N) Σ_i P_i`
/// (raw units: the inverse of 1/(rad/s)² is (rad/s)²).
///
/// `P̄` is inverted through its symmetric eigendecomposition with every
/// eigenvalue raised to at least `COVARIANCE_EIGEN_FLOOR · λ_max` (1e-9 of
/// the largest), so a singular average (a control direction no sample
/// supervises) yields a large finite variance instead of a failure.
///
/// # Errors
/// [`PolicyError::EmptyDataset`], or [`PolicyError::DegeneratePrecision`] if
/// `P̄` has no positive eigenvalue.
pub fn covariance_from_precisions<const NU: usize>(
    data: &Dataset<NU>,
) -> Result<SMatrix<f64, NU, NU>, PolicyError> {
    let pbar = data.mean_precision()?;
    let dm = DMatrix::from_column_slice(NU, NU, pbar.as_slice());
    let eig = dm.symmetric_eigen();
    let lmax = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if !(lmax.is_finite() && lmax > 0.0) {
        return Err(PolicyError::DegeneratePrecision);
    }
    let floor = COVARIANCE_EIGEN_FLOOR * lmax;
    let mut cov = SMatrix::<f64, NU, NU>::zeros();
    for (k, &lam) in eig.eigenvalues.iter().enumerate() {
        let inv = 1.0 / lam.max(floor);
        let v = eig.eigenvectors.column(k);
        for j in 0..NU {
            for i in 0..NU {
                cov[(i, j)] += inv * v[i] * v[j];
            }
        }
    }
    // Exact symmetry.
    let cov = (cov + cov.transpose()) * 0.5;
    Ok(cov)
}
