//! Save and load a [`GaussianMlp`] as JSON.

use std::path::Path;

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::config::MAX_OBSERVATION_DIM;
use crate::mlp::{Normalisation, layer_layout};
use crate::{GaussianMlp, PolicyError};

/// The `format` tag written into every model file.
pub const FORMAT_NAME: &str = "plato-policy/gaussian-mlp";
/// The model file format version this build writes and reads.
pub const FORMAT_VERSION: u64 = 1;

#[derive(Deserialize)]
struct Header {
    format: String,
    version: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u64,
    action_dim: usize,
    observation_dim: usize,
    config: crate::MlpConfig,
    normalised: bool,
    input_mean: Vec<f64>,
    input_std: Vec<f64>,
    output_mean: Vec<f64>,
    output_std: Vec<f64>,
    precision_scale: f64,
    /// Column-major `NU × NU`.
    covariance: Vec<f64>,
    parameters: Vec<f64>,
}

fn corrupt(msg: impl Into<String>) -> PolicyError {
    PolicyError::Format(msg.into())
}

fn all_finite(what: &str, v: &[f64]) -> Result<(), PolicyError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(corrupt(format!("{what} has a non-finite entry")))
    }
}

impl<const NU: usize> GaussianMlp<NU> {
    /// Serialises the whole model (architecture, normalisation, weights,
    /// covariance) to a JSON string with a format name and version.
    /// Floating-point values round-trip exactly.
    pub fn to_json(&self) -> String {
        let file = ModelFile {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            action_dim: NU,
            observation_dim: self.observation_dim,
            config: self.config.clone(),
            normalised: self.norm.fitted,
            input_mean: self.norm.input_mean.clone(),
            input_std: self.norm.input_std.clone(),
            output_mean: self.norm.output_mean.as_slice().to_vec(),
            output_std: self.norm.output_std.as_slice().to_vec(),
            precision_scale: self.norm.precision_scale,
            covariance: self.covariance.as_slice().to_vec(),
            parameters: self.params.clone(),
        };
        // Serialising plain numbers, strings and vectors cannot fail, and all
        // floats are finite by the model's invariants.
        serde_json::to_string(&file).unwrap_or_default()
    }

    /// Parses a model written by [`to_json`](Self::to_json).
    ///
    /// # Errors
    /// [`PolicyError::Format`] for invalid JSON, a wrong format name, missing
    /// or extra fields, inconsistent sizes or non-finite numbers;
    /// [`PolicyError::UnsupportedVersion`] for another version;
    /// [`PolicyError::DimensionMismatch`] if the file's action dimension is
    /// not `NU`.
    pub fn from_json(json: &str) -> Result<Self, PolicyError> {
        let header: Header =
            serde_json::from_str(json).map_err(|e| corrupt(format!("not a model file: {e}")))?;
        if header.format != FORMAT_NAME {
            return Err(corrupt(format!(
                "format is {:?}, expected {FORMAT_NAME:?}",
                header.format
            )));
        }
        if header.version != FORMAT_VERSION {
            return Err(PolicyError::UnsupportedVersion {
                found: header.version,
                supported: FORMAT_VERSION,
            });
        }
        let f: ModelFile = serde_json::from_str(json).map_err(|e| corrupt(e.to_string()))?;
        if f.action_dim != NU {
            return Err(PolicyError::DimensionMismatch {
                what: "model file action_dim (NU)",
                expected: NU,
                found: f.action_dim,
            });
        }
        if f.observation_dim == 0 || f.observation_dim > MAX_OBSERVATION_DIM {
            return Err(corrupt(format!(
                "observation_dim {} outside 1..=1048576",
                f.observation_dim
            )));
        }
        f.config
            .validate()
            .map_err(|e| corrupt(format!("config: {e}")))?;
        let d = f.observation_dim;
        for (what, v, len) in [
            ("input_mean", &f.input_mean, d),
            ("input_std", &f.input_std, d),
            ("output_mean", &f.output_mean, NU),
            ("output_std", &f.output_std, NU),
            ("covariance", &f.covariance, NU * NU),
        ] {
            if v.len() != len {
                return Err(corrupt(format!(
                    "{what} has length {}, expected {len}",
                    v.len()
                )));
            }
            all_finite(what, v)?;
        }
        if f.input_std.iter().chain(&f.output_std).any(|s| *s <= 0.0) {
            return Err(corrupt("a normalisation scale is not positive"));
        }
        if !(f.precision_scale.is_finite() && f.precision_scale > 0.0) {
            return Err(corrupt("precision_scale is not positive and finite"));
        }
        let mut sizes = Vec::with_capacity(f.config.hidden.len() + 2);
        sizes.push(d);
        sizes.extend_from_slice(&f.config.hidden);
        sizes.push(NU);
        let (offsets, n_params) = layer_layout(&sizes);
        if f.parameters.len() != n_params {
            return Err(corrupt(format!(
                "parameters has length {}, expected {n_params} for this architecture",
                f.parameters.len()
            )));
        }
        all_finite("parameters", &f.parameters)?;
        let covariance = SMatrix::<f64, NU, NU>::from_column_slice(&f.covariance);
        let mut model = Self {
            config: f.config,
            observation_dim: d,
            sizes,
            offsets,
            params: f.parameters,
            norm: Normalisation {
                fitted: f.normalised,
                input_inv_std: f.input_std.iter().map(|s| 1.0 / s).collect(),
                input_mean: f.input_mean,
                input_std: f.input_std,
                output_mean: SVector::<f64, NU>::from_column_slice(&f.output_mean),
                output_std: SVector::<f64, NU>::from_column_slice(&f.output_std),
                precision_scale: f.precision_scale,
            },
            covariance: SMatrix::identity(),
        };
        model
            .set_covariance(covariance)
            .map_err(|_| corrupt("covariance is not symmetric positive definite"))?;
        Ok(model)
    }

    /// As [`from_json`](Self::from_json), additionally requiring the
    /// observation dimension to be `observation_dim`.
    ///
    /// # Errors
    /// As [`from_json`](Self::from_json), plus
    /// [`PolicyError::DimensionMismatch`] for another observation dimension.
    pub fn from_json_checked(json: &str, observation_dim: usize) -> Result<Self, PolicyError> {
        let m = Self::from_json(json)?;
        if m.observation_dim != observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "model file observation_dim",
                expected: observation_dim,
                found: m.observation_dim,
            });
        }
        Ok(m)
    }

    /// Writes [`to_json`](Self::to_json) to `path` (created or truncated).
    ///
    /// # Errors
    /// [`PolicyError::Io`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PolicyError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json()).map_err(|e| PolicyError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// Reads a model written by [`save`](Self::save).
    ///
    /// # Errors
    /// [`PolicyError::Io`], or as [`from_json`](Self::from_json).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let path = path.as_ref();
        let s = std::fs::read_to_string(path).map_err(|e| PolicyError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json(&s)
    }

    /// As [`load`](Self::load), additionally requiring the observation
    /// dimension to be `observation_dim`.
    ///
    /// # Errors
    /// As [`load`](Self::load) and [`from_json_checked`](Self::from_json_checked).
    pub fn load_checked(
        path: impl AsRef<Path>,
        observation_dim: usize,
    ) -> Result<Self, PolicyError> {
        let m = Self::load(path)?;
        if m.observation_dim != observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "model file observation_dim",
                expected: observation_dim,
                found: m.observation_dim,
            });
        }
        Ok(m)
    }
}
