//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong in `plato-algos`.
///
/// Configuration errors name the offending field (with its path, e.g.
/// `"TrainerConfig::flight_time_s"`) and the allowed range, so that a mistake
/// in an experiment file can be fixed from the message alone. No public
/// function of this crate panics on bad input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AlgoError {
    /// A configuration value is outside its allowed range.
    #[error("invalid {field} = {value}: expected {expected}")]
    InvalidConfig {
        /// Path of the field, e.g. `"TaskCostConfig::d_safe_m"`.
        field: String,
        /// The rejected value, formatted.
        value: String,
        /// The allowed range, in words.
        expected: String,
    },
    /// A component crate rejected its configuration or failed.
    #[error("{component}: {message}")]
    Component {
        /// Which crate or object failed (`"plato-world"`, `"plato-policy"`, ...).
        component: &'static str,
        /// Its error message.
        message: String,
    },
    /// The world could not provide a collision-free start or reset position.
    #[error(
        "no free position found near x = {x_m} m (height {height_m} m, clearance {clearance_m} m)"
    )]
    NoFreePosition {
        /// Along-track coordinate that was searched, in metres.
        x_m: f64,
        /// Requested height, in metres.
        height_m: f64,
        /// Requested clearance, in metres.
        clearance_m: f64,
    },
}

impl AlgoError {
    /// Shorthand for [`AlgoError::InvalidConfig`].
    pub(crate) fn config(
        field: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        AlgoError::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// Wraps a component error.
    pub(crate) fn component(component: &'static str, err: impl std::fmt::Display) -> Self {
        AlgoError::Component {
            component,
            message: err.to_string(),
        }
    }
}

/// Checks that a float field is finite and satisfies `ok`.
pub(crate) fn check_f64(
    field: &str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<(), AlgoError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(AlgoError::config(field, value, expected))
    }
}

/// Checks that an integer field lies in `lo..=hi`.
pub(crate) fn check_usize(
    field: &str,
    value: usize,
    lo: usize,
    hi: usize,
) -> Result<(), AlgoError> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(AlgoError::config(
            field,
            value,
            format!("an integer in {lo}..={hi}"),
        ))
    }
}
