//! The crate's error type.

use std::sync::Arc;

use thiserror::Error;

/// A wrapped error of another crate (shared, so [`AlgoError`] stays `Clone`).
pub type SourceError = Arc<dyn std::error::Error + Send + Sync + 'static>;

/// A plain message used as an error source.
#[derive(Debug, Clone, Error)]
#[error("{0}")]
pub struct Message(pub String);

/// Everything that can go wrong in `plato-algos`.
///
/// Configuration errors name the offending field (with its path, e.g.
/// `"LoopConfig::flight_time_s"`) and the allowed range, so that a mistake
/// in an experiment file can be fixed from the message alone. No public
/// function of this crate panics on bad input. The errors of the component
/// crates convert with `?` (into [`AlgoError::Component`]); a user's task
/// or learner reports its own with [`AlgoError::component`].
#[derive(Debug, Clone, Error)]
#[non_exhaustive]
pub enum AlgoError {
    /// A configuration value is outside its allowed range.
    #[error("invalid {field} = {value}: expected {expected}")]
    InvalidConfig {
        /// Path of the field, e.g. `"LoopConfig::iterations"`.
        field: String,
        /// The rejected value, formatted (a component's error message when
        /// that component rejected it).
        value: String,
        /// The allowed range, in words.
        expected: String,
        /// The component's error that rejected the value, if any.
        #[source]
        source: Option<SourceError>,
    },
    /// A component crate, or a user's task or learner, failed.
    #[error("{component}: {source}")]
    Component {
        /// Which crate or object failed (`"plato-world"`, `"plato-policy"`, ...).
        component: &'static str,
        /// Its error.
        #[source]
        source: SourceError,
    },
}

impl AlgoError {
    /// [`AlgoError::InvalidConfig`]: `field` (its path, e.g.
    /// `"MyTask::width_m"`) has the rejected `value`; `expected` says what is
    /// allowed.
    pub fn config(
        field: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        AlgoError::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
            source: None,
        }
    }

    /// [`AlgoError::InvalidConfig`] for a value that a component rejected
    /// with `err` (kept as the source).
    pub fn rejected(
        field: impl Into<String>,
        err: impl std::error::Error + Send + Sync + 'static,
        expected: impl Into<String>,
    ) -> Self {
        AlgoError::InvalidConfig {
            field: field.into(),
            value: err.to_string(),
            expected: expected.into(),
            source: Some(Arc::new(err)),
        }
    }

    /// [`AlgoError::Component`]: `component` failed with `err` (kept as the
    /// source).
    pub fn component(
        component: &'static str,
        err: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        AlgoError::Component {
            component,
            source: Arc::new(err),
        }
    }

    /// [`AlgoError::Component`] with a plain message.
    pub fn component_message(component: &'static str, message: impl Into<String>) -> Self {
        Self::component(component, Message(message.into()))
    }
}

/// Checks that a float configuration field is finite and satisfies `ok`.
///
/// # Errors
/// [`AlgoError::InvalidConfig`] naming `field`, its value and `expected`.
///
/// ```
/// use plato_algos::check_f64;
/// assert!(check_f64("MyTask::width_m", 2.0, |v| v > 0.0, "a width > 0 m").is_ok());
/// let e = check_f64("MyTask::width_m", -1.0, |v| v > 0.0, "a width > 0 m").unwrap_err();
/// assert!(e.to_string().contains("MyTask::width_m"));
/// ```
pub fn check_f64(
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

/// Checks that an integer configuration field lies in `lo..=hi`.
///
/// # Errors
/// [`AlgoError::InvalidConfig`] naming `field`, its value and the range.
pub fn check_usize(field: &str, value: usize, lo: usize, hi: usize) -> Result<(), AlgoError> {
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

impl From<plato_policy::PolicyError> for AlgoError {
    fn from(e: plato_policy::PolicyError) -> Self {
        AlgoError::component("plato-policy", e)
    }
}

impl From<plato_ilqg::IlqgError> for AlgoError {
    fn from(e: plato_ilqg::IlqgError) -> Self {
        AlgoError::component("plato-ilqg", e)
    }
}

impl From<plato_dynamics::DynamicsError> for AlgoError {
    fn from(e: plato_dynamics::DynamicsError) -> Self {
        AlgoError::component("plato-dynamics", e)
    }
}
