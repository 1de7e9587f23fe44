//! Parsing TOML text with short error messages.

use crate::error::ExperimentError;

/// Parses TOML text into `T`, reporting `source_name` and toml's message.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    source_name: &str,
) -> Result<T, ExperimentError> {
    toml::from_str(text).map_err(|e| ExperimentError::Parse {
        source_name: source_name.to_string(),
        message: e.to_string().trim_end().to_string(),
    })
}
