//! Flat storage of supervised samples `(o, μ*, P*)`.

use nalgebra::{SMatrix, SVector};

use crate::error::PolicyError;

/// Relative tolerance of the symmetry test on pushed precisions.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;
/// Relative tolerance of the positive-semi-definiteness test: a precision is
/// accepted if `P + δ I` has a Cholesky factor, `δ = 1e-9 · max(tr P, 1e-300)`.
pub const PSD_TOLERANCE: f64 = 1e-9;

/// A training set for a [`GaussianMlp`](crate::GaussianMlp) with `NU` outputs.
///
/// Sample `i` is an observation `o_i` (length [`observation_dim`](Self::observation_dim)),
/// the teacher's mean control `μ*_i` (raw units, e.g. rad/s) and the
/// teacher's precision `P_i` (symmetric positive semi-definite, inverse raw
/// units squared, e.g. 1/(rad/s)²). The three are stored in three flat
/// `Vec<f64>`: observations row by row (`obs_dim` per sample), means (`NU`
/// per sample) and precisions (`NU²` per sample, column-major), so a million
/// samples of a 110-dim observation take about 1 GB and no per-sample
/// allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset<const NU: usize> {
    observation_dim: usize,
    observations: Vec<f64>,
    means: Vec<f64>,
    precisions: Vec<f64>,
}

/// One sample of a [`Dataset`], borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<'a, const NU: usize> {
    /// The observation.
    pub observation: &'a [f64],
    /// The target mean control (raw units).
    pub mean: SVector<f64, NU>,
    /// The target precision (inverse raw units squared).
    pub precision: SMatrix<f64, NU, NU>,
}

impl<const NU: usize> Dataset<NU> {
    /// An empty dataset for observations of length `observation_dim`.
    ///
    /// # Errors
    /// [`PolicyError::InvalidConfig`] if `observation_dim` is 0 or above
    /// 2²⁰, or `NU` is 0.
    pub fn new(observation_dim: usize) -> Result<Self, PolicyError> {
        Self::with_capacity(observation_dim, 0)
    }

    /// An empty dataset with room for `capacity` samples.
    ///
    /// # Errors
    /// As [`new`](Self::new).
    pub fn with_capacity(observation_dim: usize, capacity: usize) -> Result<Self, PolicyError> {
        crate::config::check_dimensions::<NU>(observation_dim)?;
        let mut d = Self {
            observation_dim,
            observations: Vec::new(),
            means: Vec::new(),
            precisions: Vec::new(),
        };
        d.reserve(capacity);
        Ok(d)
    }

    /// Reserves room for `additional` more samples.
    pub fn reserve(&mut self, additional: usize) {
        self.observations
            .reserve(additional.saturating_mul(self.observation_dim));
        self.means.reserve(additional.saturating_mul(NU));
        self.precisions.reserve(additional.saturating_mul(NU * NU));
    }

    /// Appends a sample after validating it. The precision is stored
    /// symmetrised, `(P + Pᵀ)/2`.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] for a wrong observation length,
    /// [`PolicyError::NonFinite`] for NaN/∞ anywhere,
    /// [`PolicyError::InvalidPrecision`] if `P` is not symmetric (relative
    /// tolerance [`SYMMETRY_TOLERANCE`]) or has a negative eigenvalue beyond
    /// [`PSD_TOLERANCE`]. On error the dataset is unchanged.
    pub fn push(
        &mut self,
        observation: &[f64],
        mean: SVector<f64, NU>,
        precision: SMatrix<f64, NU, NU>,
    ) -> Result<(), PolicyError> {
        if observation.len() != self.observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "observation",
                expected: self.observation_dim,
                found: observation.len(),
            });
        }
        if let Some(index) = observation.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "observation",
                index,
            });
        }
        if let Some(index) = mean.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "target mean",
                index,
            });
        }
        let p = validate_precision(&precision)?;
        self.observations.extend_from_slice(observation);
        self.means.extend_from_slice(mean.as_slice());
        self.precisions.extend_from_slice(p.as_slice());
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.means.len() / NU.max(1)
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }

    /// Length of each observation.
    pub fn observation_dim(&self) -> usize {
        self.observation_dim
    }

    /// Removes every sample, keeping the capacity.
    pub fn clear(&mut self) {
        self.observations.clear();
        self.means.clear();
        self.precisions.clear();
    }

    /// Observation `i`, or `None` if out of range.
    pub fn observation(&self, i: usize) -> Option<&[f64]> {
        let d = self.observation_dim;
        self.observations.get(i * d..(i + 1) * d)
    }

    /// Target mean `i` (raw units), or `None` if out of range.
    pub fn target_mean(&self, i: usize) -> Option<SVector<f64, NU>> {
        self.means
            .get(i * NU..(i + 1) * NU)
            .map(SVector::<f64, NU>::from_column_slice)
    }

    /// Target precision `i` (inverse raw units squared), or `None` if out of range.
    pub fn precision(&self, i: usize) -> Option<SMatrix<f64, NU, NU>> {
        self.precisions
            .get(i * NU * NU..(i + 1) * NU * NU)
            .map(SMatrix::<f64, NU, NU>::from_column_slice)
    }

    /// Sample `i`, or `None` if out of range.
    pub fn get(&self, i: usize) -> Option<Sample<'_, NU>> {
        Some(Sample {
            observation: self.observation(i)?,
            mean: self.target_mean(i)?,
            precision: self.precision(i)?,
        })
    }

    /// Iterates over the samples in insertion order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = Sample<'_, NU>> + '_ {
        (0..self.len()).map(move |i| Sample {
            observation: &self.observations
                [i * self.observation_dim..(i + 1) * self.observation_dim],
            mean: SVector::<f64, NU>::from_column_slice(&self.means[i * NU..(i + 1) * NU]),
            precision: SMatrix::<f64, NU, NU>::from_column_slice(
                &self.precisions[i * NU * NU..(i + 1) * NU * NU],
            ),
        })
    }

    /// All observations, flat, `observation_dim` per sample.
    pub fn observations_flat(&self) -> &[f64] {
        &self.observations
    }

    /// All target means, flat, `NU` per sample.
    pub fn means_flat(&self) -> &[f64] {
        &self.means
    }

    /// All precisions, flat, `NU²` per sample, each column-major.
    pub fn precisions_flat(&self) -> &[f64] {
        &self.precisions
    }

    /// The average precision `(1/N) Σ P_i` (inverse raw units squared).
    ///
    /// # Errors
    /// [`PolicyError::EmptyDataset`] if there are no samples.
    pub fn mean_precision(&self) -> Result<SMatrix<f64, NU, NU>, PolicyError> {
        if self.is_empty() {
            return Err(PolicyError::EmptyDataset);
        }
        let mut acc = SMatrix::<f64, NU, NU>::zeros();
        for p in self.precisions.chunks_exact(NU * NU) {
            for (a, v) in acc.iter_mut().zip(p) {
                *a += v;
            }
        }
        Ok(acc / self.len() as f64)
    }
}

/// Symmetry and PSD checks; returns the symmetrised matrix.
fn validate_precision<const NU: usize>(
    p: &SMatrix<f64, NU, NU>,
) -> Result<SMatrix<f64, NU, NU>, PolicyError> {
    if let Some(index) = p.iter().position(|v| !v.is_finite()) {
        return Err(PolicyError::NonFinite {
            what: "precision",
            index,
        });
    }
    let scale = p.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-300);
    for i in 0..NU {
        for j in 0..i {
            if (p[(i, j)] - p[(j, i)]).abs() > SYMMETRY_TOLERANCE * scale {
                return Err(PolicyError::InvalidPrecision {
                    reason: "not symmetric",
                });
            }
        }
    }
    let sym = (p + p.transpose()) * 0.5;
    if (0..NU).any(|i| sym[(i, i)] < 0.0) {
        return Err(PolicyError::InvalidPrecision {
            reason: "negative diagonal entry (not positive semi-definite)",
        });
    }
    let delta = PSD_TOLERANCE * sym.trace().max(1e-300);
    let shifted = sym + SMatrix::<f64, NU, NU>::identity() * delta;
    if shifted.cholesky().is_none() {
        return Err(PolicyError::InvalidPrecision {
            reason: "negative eigenvalue (not positive semi-definite)",
        });
    }
    Ok(sym)
}
