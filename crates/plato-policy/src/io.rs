//! Save and load a [`GaussianMlp`] as JSON.

use std::path::Path;

use nalgebra::{SMatrix, SVector};
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::config::{MAX_OBSERVATION_DIM, MlpConfig};
use crate::error::PolicyError;
use crate::layout::layer_layout;
use crate::mlp::GaussianMlp;
use crate::normalisation::Normalisation;

/// The `format` tag written into every model file.
pub const FORMAT_NAME: &str = "plato-policy/gaussian-mlp";
/// The model file format version this build writes and reads.
pub const FORMAT_VERSION: u64 = 1;

/// The on-disk layout (serialised as a JSON object with these field names).
#[derive(Serialize)]
struct ModelFile {
    format: String,
    version: u64,
    action_dim: usize,
    observation_dim: usize,
    config: MlpConfig,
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
    PolicyError::Format {
        message: msg.into(),
        source: None,
    }
}

/// A [`PolicyError::Format`] caused by `source`.
fn corrupt_because(
    msg: impl Into<String>,
    source: impl std::error::Error + Send + Sync + 'static,
) -> PolicyError {
    PolicyError::Format {
        message: msg.into(),
        source: Some(Box::new(source)),
    }
}

fn all_finite(what: &str, v: &[f64]) -> Result<(), PolicyError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(corrupt(format!("field `{what}[{i}]` is not finite"))),
    }
}

/// Every scale must be a normal positive number (at least
/// `f64::MIN_POSITIVE`), so that its reciprocal is finite.
fn all_normal_positive(what: &str, v: &[f64]) -> Result<(), PolicyError> {
    match v.iter().position(|x| !(x.is_normal() && *x > 0.0)) {
        None => Ok(()),
        Some(i) => Err(corrupt(format!(
            "field `{what}[{i}]` = {:e}: expected a finite scale >= {:e} (positive, not subnormal)",
            v[i],
            f64::MIN_POSITIVE
        ))),
    }
}

/// Removes field `name` from `map` and deserialises it; errors name the field.
fn take<T: DeserializeOwned>(map: &mut Map<String, Value>, name: &str) -> Result<T, PolicyError> {
    let value = map
        .remove(name)
        .ok_or_else(|| corrupt(format!("missing field `{name}`")))?;
    serde_json::from_value(value).map_err(|e| corrupt_because(format!("field `{name}`"), e))
}

impl ModelFile {
    /// Reads the fields one by one so that every error names its field.
    /// The `format` and `version` fields have already been removed and checked.
    fn from_map(
        format: String,
        version: u64,
        mut map: Map<String, Value>,
    ) -> Result<Self, PolicyError> {
        let file = Self {
            format,
            version,
            action_dim: take(&mut map, "action_dim")?,
            observation_dim: take(&mut map, "observation_dim")?,
            config: take(&mut map, "config")?,
            normalised: take(&mut map, "normalised")?,
            input_mean: take(&mut map, "input_mean")?,
            input_std: take(&mut map, "input_std")?,
            output_mean: take(&mut map, "output_mean")?,
            output_std: take(&mut map, "output_std")?,
            precision_scale: take(&mut map, "precision_scale")?,
            covariance: take(&mut map, "covariance")?,
            parameters: take(&mut map, "parameters")?,
        };
        match map.keys().next() {
            Some(extra) => Err(corrupt(format!("unknown field `{extra}`"))),
            None => Ok(file),
        }
    }

    /// Checks the dimensions, finiteness and scales of the fields read.
    fn validate<const NU: usize>(&self) -> Result<(), PolicyError> {
        if self.observation_dim == 0 || self.observation_dim > MAX_OBSERVATION_DIM {
            return Err(corrupt(format!(
                "field `observation_dim` = {}: expected 1..=1048576",
                self.observation_dim
            )));
        }
        self.config
            .validate()
            .map_err(|e| corrupt_because("field `config`", e))?;
        let d = self.observation_dim;
        for (what, v, len) in [
            ("input_mean", &self.input_mean, d),
            ("input_std", &self.input_std, d),
            ("output_mean", &self.output_mean, NU),
            ("output_std", &self.output_std, NU),
            ("covariance", &self.covariance, NU * NU),
        ] {
            if v.len() != len {
                return Err(corrupt(format!(
                    "field `{what}` has length {}, expected {len}",
                    v.len()
                )));
            }
            all_finite(what, v)?;
        }
        all_normal_positive("input_std", &self.input_std)?;
        all_normal_positive("output_std", &self.output_std)?;
        if !(self.precision_scale.is_finite() && self.precision_scale > 0.0) {
            return Err(corrupt(format!(
                "field `precision_scale` = {:e}: expected a finite value > 0",
                self.precision_scale
            )));
        }
        Ok(())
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
    /// or extra fields, inconsistent sizes, non-finite numbers, or a scale
    /// (`input_std`, `output_std`) that is not a normal positive number (zero
    /// and subnormal scales are refused because their reciprocal overflows);
    /// the message names the field (e.g. ``field `version`: invalid value``);
    /// [`PolicyError::UnsupportedVersion`] for another version;
    /// [`PolicyError::DimensionMismatch`] if the file's action dimension is
    /// not `NU`.
    pub fn from_json(json: &str) -> Result<Self, PolicyError> {
        let value: Value =
            serde_json::from_str(json).map_err(|e| corrupt_because("not JSON", e))?;
        let Value::Object(mut map) = value else {
            return Err(corrupt("not a model file: expected a JSON object"));
        };
        let format: String = take(&mut map, "format")?;
        if format != FORMAT_NAME {
            return Err(corrupt(format!(
                "field `format` is {format:?}, expected {FORMAT_NAME:?}"
            )));
        }
        let version: u64 = take(&mut map, "version")?;
        if version != FORMAT_VERSION {
            return Err(PolicyError::UnsupportedVersion {
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        let f = ModelFile::from_map(format, version, map)?;
        if f.action_dim != NU {
            return Err(PolicyError::DimensionMismatch {
                what: "model file action_dim (NU)",
                expected: NU,
                found: f.action_dim,
            });
        }
        f.validate::<NU>()?;
        let d = f.observation_dim;
        let mut sizes = Vec::with_capacity(f.config.hidden.len() + 2);
        sizes.push(d);
        sizes.extend_from_slice(&f.config.hidden);
        sizes.push(NU);
        let (offsets, n_params) = layer_layout(&sizes);
        if f.parameters.len() != n_params {
            return Err(corrupt(format!(
                "field `parameters` has length {}, expected {n_params} for this architecture",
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
            .map_err(|e| corrupt_because("field `covariance`", e))?;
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
        std::fs::write(path, self.to_json()).map_err(|source| PolicyError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a model written by [`save`](Self::save).
    ///
    /// # Errors
    /// [`PolicyError::Io`], or as [`from_json`](Self::from_json).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let path = path.as_ref();
        let s = std::fs::read_to_string(path).map_err(|source| PolicyError::Io {
            path: path.to_path_buf(),
            source,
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
