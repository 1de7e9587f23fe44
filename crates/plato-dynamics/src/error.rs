//! Errors of this crate.

/// Invalid input to a model: a parameter out of range or a non-finite value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
