//! Errors of this crate.

/// Everything that can go wrong when configuring or running the solver.
///
/// The enum is small and `Copy`; every variant says where the problem is
/// (field name and allowed range, knot index, stage of the algorithm). No
/// variant wraps another error (every failure is detected here), so
/// [`source`](std::error::Error::source) is always `None`. The enum is
/// `#[non_exhaustive]`: matches outside this crate need a wildcard arm, so
/// that variants can be added without breaking them.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IlqgError {
    /// A configuration field or argument is outside its allowed range (or not
    /// finite).
    #[error("invalid `{field}` = {value}: allowed {allowed}")]
    InvalidParameter {
        /// Name of the offending field or argument.
        field: &'static str,
        /// The value given (converted to `f64`).
        value: f64,
        /// Human-readable statement of the allowed range.
        allowed: &'static str,
    },
    /// A slice argument has the wrong number of elements.
    #[error("`{field}` has {got} elements, expected {expected}")]
    LengthMismatch {
        /// Name of the offending argument.
        field: &'static str,
        /// Number of elements required.
        expected: usize,
        /// Number of elements given.
        got: usize,
    },
    /// A matrix that must be symmetric positive definite is not (its
    /// Cholesky factorisation failed) or has non-finite entries.
    #[error("`{field}` is not a finite symmetric positive-definite matrix")]
    NotPositiveDefinite {
        /// Name of the offending matrix.
        field: &'static str,
    },
    /// The initial state has a non-finite component.
    #[error("the initial state has a non-finite component")]
    NonFiniteInitialState,
    /// A rollout or cost evaluation produced a non-finite value.
    #[error("non-finite value in the {stage} at knot {knot}")]
    NonFinite {
        /// Where it was detected: `"initial rollout"`, `"backward pass"`, ...
        stage: &'static str,
        /// Knot index in `0..=horizon` (the horizon itself means the terminal
        /// cost).
        knot: usize,
    },
    /// The backward pass could not factor `Quu` even with the largest
    /// allowed regularisation.
    #[error(
        "backward pass failed at knot {knot}: Quu not positive definite with regularisation {regularisation}"
    )]
    BackwardPassFailed {
        /// Knot where the factorisation failed last.
        knot: usize,
        /// Regularisation reached.
        regularisation: f64,
    },
}

/// Shorthand for checking that a float lies in a range, with the error naming
/// the field.
pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), IlqgError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(IlqgError::InvalidParameter {
            field,
            value,
            allowed,
        })
    }
}
