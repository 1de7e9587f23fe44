//! Integration tests of plato-policy.

/// Asserts that a value (typically a `Result`) matches a pattern, printing
/// the value if it does not. (`PolicyError` is not `PartialEq`: it wraps
/// `std::io::Error` and other sources.)
macro_rules! assert_matches {
    ($value:expr, $pattern:pat $(if $guard:expr)? $(,)?) => {{
        let value = $value;
        assert!(
            matches!(value, $pattern $(if $guard)?),
            "{value:?} does not match {}",
            stringify!($pattern)
        );
    }};
}

mod strategies;

mod batch_act;
mod dataset;
mod errors;
mod finiteness;
mod gradients;
mod io;
mod learning;
mod onnx;
mod onnx_files;
