//! Errors of this crate.

/// Invalid input to a model: a parameter out of range or a non-finite value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A parameter is outside its allowed range (or not finite).
    #[error("invalid parameter `{field}` = {value}: {allowed}")]
    InvalidParameter {
        /// Name of the offending field.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Human-readable statement of the allowed range.
        allowed: &'static str,
    },
    /// A state component is not finite or a quaternion cannot be normalised.
    #[error("invalid state: {reason}")]
    InvalidState {
        /// What is wrong with it.
        reason: &'static str,
    },
}

/// Checks that `value` is finite and positive (`strict`) or non-negative.
pub(crate) fn check_sign(
    field: &'static str,
    value: f64,
    strict: bool,
) -> Result<(), DynamicsError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            field,
            value,
            allowed: if strict {
                "finite and > 0"
            } else {
                "finite and >= 0"
            },
        })
    }
}

/// Checks a control period: in (0, 1] seconds.
pub(crate) fn check_dt(dt: f64) -> Result<(), DynamicsError> {
    if dt > 0.0 && dt <= 1.0 {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            field: "dt",
            value: dt,
            allowed: "in (0, 1] seconds",
        })
    }
}
