//! Errors of plato-world.

use thiserror::Error;

/// Errors reported by configuration constructors and observation builders.
///
/// Every variant names the offending field, its value and the allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WorldError {
    /// A configuration field is outside its allowed range (or not finite).
    #[error("invalid `{field}` = {value}: allowed range is {allowed}")]
    InvalidParameter {
        /// Name of the field, e.g. `"ForestConfig::radius"`.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Human-readable allowed range, e.g. `"(0, inf) m"`.
        allowed: String,
    },
    /// A slice passed to a builder has the wrong length.
    #[error("`{what}` has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which slice, e.g. `"observation"`.
        what: &'static str,
        /// Length received.
        got: usize,
        /// Length expected.
        expected: usize,
    },
}

/// Checks that `value` is finite and inside `[lo, hi]` (bounds inclusive
/// unless the corresponding `open_*` flag is set).
pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    open_lo: bool,
    allowed: &str,
) -> Result<(), WorldError> {
    let ok_lo = if open_lo { value > lo } else { value >= lo };
    if value.is_finite() && ok_lo && value <= hi {
        Ok(())
    } else {
        Err(WorldError::InvalidParameter {
            field,
            value,
            allowed: allowed.to_string(),
        })
    }
}

/// `value` must be finite and non-negative.
pub(crate) fn check_non_negative(
    field: &'static str,
    value: f64,
    allowed: &str,
) -> Result<(), WorldError> {
    check_range(field, value, 0.0, f64::MAX, false, allowed)
}
