//! Input whitening, output scaling and the precision scale of the loss,
//! computed from the data of the first fit and then frozen.

use nalgebra::SVector;

use crate::dataset::Dataset;
use crate::error::PolicyError;

/// A standard deviation at or below `ZERO_STD_RELATIVE · max(1, |mean|)` is
/// treated as zero: that dimension gets scale 1 (centred, not scaled).
pub const ZERO_STD_RELATIVE: f64 = 1e-8;

/// Input whitening, output scaling and precision scale, frozen at the first fit.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Normalisation<const NU: usize> {
    pub fitted: bool,
    pub input_mean: Vec<f64>,
    pub input_std: Vec<f64>,
    /// `1 / input_std`, derived.
    pub input_inv_std: Vec<f64>,
    pub output_mean: SVector<f64, NU>,
    pub output_std: SVector<f64, NU>,
    /// `c`: mean of `tr(S P S) / NU` over the first fit's data.
    pub precision_scale: f64,
}

impl<const NU: usize> Normalisation<NU> {
    /// The identity (not fitted): zero means, unit scales, `c = 1`.
    pub fn identity(observation_dim: usize) -> Self {
        Self {
            fitted: false,
            input_mean: vec![0.0; observation_dim],
            input_std: vec![1.0; observation_dim],
            input_inv_std: vec![1.0; observation_dim],
            output_mean: SVector::zeros(),
            output_std: SVector::repeat(1.0),
            precision_scale: 1.0,
        }
    }

    /// The statistics of `data` (non-empty): per-dimension population mean
    /// and standard deviation of the observations and of the target means,
    /// and the precision scale `c = (1/N) Σ tr(S P_i S) / NU`.
    ///
    /// # Errors
    /// [`PolicyError::DegeneratePrecision`] if `c` is not positive.
    pub fn from_data(data: &Dataset<NU>) -> Result<Self, PolicyError> {
        let d = data.observation_dim();
        let (mean, std) = column_statistics(data.observations_flat(), d);
        let (out_mean, out_std) = column_statistics(data.means_flat(), NU);
        let out_mean = SVector::<f64, NU>::from_column_slice(&out_mean);
        let out_std = SVector::<f64, NU>::from_column_slice(&out_std);
        let mut c = 0.0;
        for p in data.precisions_flat().chunks_exact(NU * NU) {
            for k in 0..NU {
                c += out_std[k] * out_std[k] * p[k * NU + k];
            }
        }
        c /= data.len() as f64 * NU as f64;
        if !(c.is_finite() && c > 0.0) {
            return Err(PolicyError::DegeneratePrecision);
        }
        Ok(Self {
            fitted: true,
            input_inv_std: std.iter().map(|s| 1.0 / s).collect(),
            input_mean: mean,
            input_std: std,
            output_mean: out_mean,
            output_std: out_std,
            precision_scale: c,
        })
    }
}

/// Per-column mean and effective standard deviation of the rows of length
/// `width` stored one after the other in `rows` (at least one row).
fn column_statistics(rows: &[f64], width: usize) -> (Vec<f64>, Vec<f64>) {
    let n = (rows.len() / width) as f64;
    let mut mean = vec![0.0; width];
    for r in rows.chunks_exact(width) {
        for (m, v) in mean.iter_mut().zip(r) {
            *m += v;
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = vec![0.0; width];
    for r in rows.chunks_exact(width) {
        for ((s, v), m) in var.iter_mut().zip(r).zip(&mean) {
            *s += (v - m) * (v - m);
        }
    }
    let std = var
        .iter()
        .zip(&mean)
        .map(|(s, m)| effective_std((s / n).sqrt(), *m))
        .collect();
    (mean, std)
}

/// The scale of a dimension: its standard deviation, or 1 where that is not
/// finite or at most [`ZERO_STD_RELATIVE`]` · max(1, |mean|)`.
fn effective_std(std: f64, mean: f64) -> f64 {
    if std.is_finite() && std > ZERO_STD_RELATIVE * mean.abs().max(1.0) {
        std
    } else {
        1.0
    }
}
