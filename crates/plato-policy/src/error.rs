//! The crate's error type.

use std::path::PathBuf;

use thiserror::Error;

/// The error underneath a [`PolicyError::Format`]: a JSON syntax or field
/// type error (`serde_json::Error`), or the [`PolicyError`] that a value
/// read from the file failed validation with.
pub type FormatSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Everything that can go wrong in `plato-policy`.
///
/// Every variant names the offending field or quantity and, where there is
/// one, the allowed range, so that a configuration mistake can be fixed from
/// the message alone. No public function of this crate panics on bad input;
/// it returns one of these instead.
///
/// Errors from other layers (the operating system's [`std::io::Error`],
/// `serde_json`'s parse errors, a nested validation error) are kept as the
/// [`source`](std::error::Error::source) of the variant that wraps them.
/// Their message is also repeated at the end of this error's own message,
/// because callers in this workspace print errors with `Display` only.
///
/// New variants may be added in minor versions, so matches need a wildcard
/// arm.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// A configuration value is outside its allowed range.
    #[error("invalid {field} = {value}: expected {expected}")]
    InvalidConfig {
        /// Name of the field, e.g. `"TrainConfig::learning_rate"` or `"MlpConfig::hidden[1]"`.
        field: String,
        /// The rejected value, formatted.
        value: String,
        /// The allowed range, in words.
        expected: &'static str,
    },
    /// A vector or matrix has the wrong length or shape.
    #[error("{what}: expected dimension {expected}, found {found}")]
    DimensionMismatch {
        /// What was being checked, e.g. `"observation"`.
        what: &'static str,
        /// The required dimension.
        expected: usize,
        /// The dimension that was passed.
        found: usize,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// What was being checked, e.g. `"observation"` or `"target mean"`.
        what: &'static str,
        /// Index of the first non-finite entry (column-major for matrices).
        index: usize,
    },
    /// A precision matrix pushed into a [`Dataset`](crate::Dataset) is not
    /// symmetric positive semi-definite.
    #[error("invalid precision matrix: {reason}")]
    InvalidPrecision {
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A dataset with no samples was given where samples are needed.
    #[error("the dataset is empty")]
    EmptyDataset,
    /// Every precision in the dataset is zero (after output scaling), so the
    /// weighted loss carries no information.
    #[error("the average precision of the dataset has zero trace: nothing to learn")]
    DegeneratePrecision,
    /// A covariance is not positive definite, so it has no precision.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
    },
    /// Training produced a non-finite loss or parameter (learning rate too
    /// large for the data, usually).
    #[error("training diverged at epoch {epoch}: non-finite loss or parameters")]
    Diverged {
        /// The epoch (0-based) in which it happened.
        epoch: usize,
    },
    /// Reading or writing a model file failed.
    #[error("i/o error on {}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A model file or JSON string is not a valid serialised model.
    #[error("corrupt model data: {message}{}", source_suffix(.source.as_deref()))]
    Format {
        /// What is wrong, naming the field (e.g. ``field `version` ``).
        message: String,
        /// The underlying JSON or validation error, if there is one.
        #[source]
        source: Option<FormatSource>,
    },
    /// A model file was written by an unsupported format version.
    #[error("unsupported model format version {found} (this build reads version {supported})")]
    UnsupportedVersion {
        /// Version found in the file.
        found: u64,
        /// The version this build reads and writes.
        supported: u64,
    },
}

/// `": <message of source>"`, or nothing without a source.
fn source_suffix(source: Option<&(dyn std::error::Error + Send + Sync + 'static)>) -> String {
    source.map(|e| format!(": {e}")).unwrap_or_default()
}
