//! Errors of plato-world.

use thiserror::Error;

/// Errors reported by configuration constructors, sensors and observation
/// builders.
///
/// Every variant names the offending field or slice, its value and what is
/// allowed. New variants may be added (`#[non_exhaustive]`). No variant
/// wraps another error: there is no underlying cause to keep as a source.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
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
    /// A sensor's rays reach beyond the region in which the geometry sees
    /// every obstacle ([`crate::Geometry::coverage`]; for a streamed world,
    /// its window): the reading would silently miss obstacles. Advance the
    /// world to the sensor's position ([`crate::Track::advance`]), shorten
    /// the range or lengthen the window (`StreamingConfig::behind` /
    /// `ahead`, see [`crate::StreamingConfig::check_sensor_range`]).
    #[error(
        "`{field}` = {value} m reaches beyond the region the geometry covers \
         (a streamed world's window, see `StreamingConfig`) from this pose: \
         the allowed range here is [0, {allowed}] m"
    )]
    BeyondCoverage {
        /// The sensor's range field, e.g. `"LaserConfig::range"`.
        field: &'static str,
        /// The sensor's range (m).
        value: f64,
        /// Largest range (m) whose rays stay in the covered region from this
        /// pose (0 when the sensor itself is outside it).
        allowed: f64,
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
