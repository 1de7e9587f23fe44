//! The crate's error type.

use std::path::{Path, PathBuf};

use thiserror::Error;

/// Everything that can go wrong in `plato-experiments`.
///
/// Configuration errors name the offending field with its path in the
/// experiment file (e.g. `methods[2].lambda`, `evaluation.flights`,
/// `trainer.teacher.horizon`) and say what is allowed, so that a mistake can
/// be fixed from the message alone. No public function of this crate panics
/// on bad input.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The file is not valid TOML or does not match the schema (unknown key,
    /// missing field, wrong type). The message is `toml`'s, which gives the
    /// line, column and offending key.
    #[error("{source_name}: {message}")]
    Parse {
        /// Where the text came from (a path or `preset <name>`).
        source_name: String,
        /// The parser's message (line, column, key, what was expected).
        message: String,
    },
    /// A value is outside its allowed range or inconsistent with another.
    #[error("invalid {field} = {value}: expected {expected}")]
    Invalid {
        /// Path of the field in the experiment file, e.g. `methods[2].lambda`.
        field: String,
        /// The rejected value, formatted.
        value: String,
        /// What is allowed, in words.
        expected: String,
    },
    /// A field needed by another field's value is absent.
    #[error("missing {field}: {expected}")]
    Missing {
        /// Path of the missing field, e.g. `methods[0].schedule`.
        field: String,
        /// What should be there.
        expected: String,
    },
    /// The `[trainer]` override table names a key the trainer configuration
    /// does not have (or one that is set elsewhere in the file).
    #[error("unknown key {field}: {expected}")]
    UnknownKey {
        /// Path of the key, e.g. `trainer.teacher.horizn`.
        field: String,
        /// The allowed keys at that level, or where to set it instead.
        expected: String,
    },
    /// `plato-algos` rejected the resolved trainer configuration of a method.
    #[error("{context}: {message}")]
    Trainer {
        /// Which method (label) and phase, e.g. `methods[1] (plato(lambda=1))`.
        context: String,
        /// The `plato-algos` error message (names its own field).
        message: String,
        /// The `plato-algos` error, when it came from one.
        #[source]
        source: Option<Box<plato_algos::AlgoError>>,
    },
    /// No preset of that name.
    #[error("unknown preset `{name}`: expected one of {available}")]
    UnknownPreset {
        /// The requested name.
        name: String,
        /// The available names, comma-separated.
        available: String,
    },
    /// A file or folder could not be read or written.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// The output folder holds results of a different configuration.
    #[error(
        "{}: holds results of another configuration (stored hash {stored}, this configuration {current}); choose another output folder or run without resuming to overwrite",
        folder.display()
    )]
    ConfigMismatch {
        /// The output folder.
        folder: PathBuf,
        /// Hash stored in the folder.
        stored: String,
        /// Hash of the configuration being run.
        current: String,
    },
    /// A sharded run or a merge of shards found the output folder in a
    /// state it cannot use (see [`Shard`](crate::Shard) and
    /// [`merge`](crate::merge)).
    #[error("{}: {message}", folder.display())]
    Shard {
        /// The output folder.
        folder: PathBuf,
        /// What is wrong (missing jobs are listed as `(method, seed)`).
        message: String,
    },
    /// A stored record could not be read back.
    #[error("{}:{line}: {message}", path.display())]
    Records {
        /// The records file.
        path: PathBuf,
        /// Line number (from 1).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A plot could not be drawn.
    #[error("plot {name}: {message}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// The drawing backend's message.
        message: String,
    },
    /// A training job failed.
    #[error("job {label} seed {seed}: {source}")]
    Job {
        /// Method label.
        label: String,
        /// Seed of the job.
        seed: u64,
        /// The trainer's error.
        #[source]
        source: Box<plato_algos::AlgoError>,
    },
    /// Another run, merge or shard holds the output folder's lock (see
    /// [`run_with`](crate::run_with), "Locks"): this one was refused
    /// before touching any file.
    #[error("{}: {message}", folder.display())]
    Locked {
        /// The output folder.
        folder: PathBuf,
        /// What was refused and who holds the folder (role, pid, host,
        /// start time, command line).
        message: String,
    },
    /// A command-line argument is wrong (see [`USAGE`](crate::USAGE)).
    #[error("{0}")]
    Usage(String),
}

impl ExperimentError {
    /// Shorthand for [`ExperimentError::Invalid`].
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        ExperimentError::Invalid {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// Shorthand for [`ExperimentError::Missing`].
    pub(crate) fn missing(field: impl Into<String>, expected: impl Into<String>) -> Self {
        ExperimentError::Missing {
            field: field.into(),
            expected: expected.into(),
        }
    }

    /// Shorthand for [`ExperimentError::Io`].
    pub(crate) fn io(path: &Path, err: impl std::fmt::Display) -> Self {
        ExperimentError::Io {
            path: path.to_path_buf(),
            message: err.to_string(),
        }
    }
}

/// Checks that a float is finite and satisfies `ok`.
pub(crate) fn check_f64(
    field: &str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<(), ExperimentError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(ExperimentError::invalid(field, value, expected))
    }
}

/// Checks that an integer lies in `lo..=hi`.
pub(crate) fn check_usize(
    field: &str,
    value: usize,
    lo: usize,
    hi: usize,
) -> Result<(), ExperimentError> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ExperimentError::invalid(
            field,
            value,
            format!("an integer in {lo}..={hi}"),
        ))
    }
}
