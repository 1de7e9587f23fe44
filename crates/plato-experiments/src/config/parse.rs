//! Parsing TOML text with short error messages and shape checks.
//!
//! * **Short errors.** `toml`'s messages echo the offending source line
//!   with a caret under the column. A pathological line (say `a = [[[…]]]`
//!   100,000 deep) would be echoed whole, so every line of a parse message
//!   is cut to [`MAX_ECHO_CHARS`] characters, saying how many were left
//!   out. Deep nesting itself is bounded by `toml`'s parser, which stops
//!   with "cannot recurse further; max recursion depth met" (no stack
//!   overflow).
//! * **Shapes.** serde's derived structs also accept a sequence of their
//!   fields in declaration order, so `evaluation = [1, 2]` would silently
//!   mean `flights = 1, max_flight_time_s = 2`. Before the typed parse the
//!   keys that hold tables (`evaluation`, `noise`, `local_map`, `trainer`,
//!   each `methods` entry) are checked to be tables; otherwise the error
//!   names the key, its line, the expected type and what was found.

use toml::de::{DeTable, DeValue};

use crate::error::ExperimentError;

/// Longest echoed line in a parse error, in characters.
pub const MAX_ECHO_CHARS: usize = 200;

/// Cuts every line of `message` to [`MAX_ECHO_CHARS`] characters.
pub(crate) fn shorten(message: &str) -> String {
    message
        .trim_end()
        .lines()
        .map(|line| {
            let n = line.chars().count();
            if n <= MAX_ECHO_CHARS {
                line.to_string()
            } else {
                let kept: String = line.chars().take(MAX_ECHO_CHARS).collect();
                format!("{kept}… ({} more characters)", n - MAX_ECHO_CHARS)
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A parse error of `source_name` with a shortened message.
fn parse_error(source_name: &str, message: &str) -> ExperimentError {
    ExperimentError::Parse {
        source_name: source_name.to_string(),
        message: shorten(message),
    }
}

/// Parses TOML text into `T`, reporting `source_name` and toml's message
/// (shortened, see the [module documentation](self)).
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    source_name: &str,
) -> Result<T, ExperimentError> {
    toml::from_str(text).map_err(|e| parse_error(source_name, &e.to_string()))
}

/// The keys of an experiment file that hold tables, with what they hold.
const TABLE_KEYS: &[(&str, &str)] = &[
    (
        "evaluation",
        "`[evaluation]` with keys flights, max_flight_time_s",
    ),
    (
        "noise",
        "`[noise]` with keys control_rad_s, orientation, linear_velocity_m_s, \
         angular_velocity_rad_s, sensor",
    ),
    (
        "local_map",
        "`[local_map]` with keys cells, spacing_m, clip_m",
    ),
    (
        "trainer",
        "`[trainer]` with overrides of the trainer configuration",
    ),
];

/// What `v` is, in words.
fn kind_of(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

/// A wrong-type error for `key`, whose value spans `span` of `text`.
fn wrong_type(
    source_name: &str,
    text: &str,
    key: &str,
    expected: &str,
    found: &DeValue<'_>,
    span: std::ops::Range<usize>,
) -> ExperimentError {
    let start = span.start.min(text.len());
    let line = text.as_bytes()[..start]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1;
    let source = text.get(span).unwrap_or("");
    let source: String = source.chars().take(60).collect();
    parse_error(
        source_name,
        &format!(
            "line {line}: wrong type for key `{key}`: expected a table ({expected}), found {} `{}`",
            kind_of(found),
            source.replace('\n', " ")
        ),
    )
}

/// Checks that the table-valued keys of an experiment file are tables (see
/// the [module documentation](self)). Syntax errors are reported here too
/// (shortened).
pub(crate) fn check_shapes(text: &str, source_name: &str) -> Result<(), ExperimentError> {
    let doc = DeTable::parse(text).map_err(|e| parse_error(source_name, &e.to_string()))?;
    let doc = doc.get_ref();
    for (key, expected) in TABLE_KEYS {
        if let Some(v) = doc.get(*key)
            && !matches!(v.get_ref(), DeValue::Table(_))
        {
            return Err(wrong_type(
                source_name,
                text,
                key,
                expected,
                v.get_ref(),
                v.span(),
            ));
        }
    }
    if let Some(v) = doc.get("methods")
        && let DeValue::Array(entries) = v.get_ref()
    {
        for (i, e) in entries.iter().enumerate() {
            if !matches!(e.get_ref(), DeValue::Table(_)) {
                return Err(wrong_type(
                    source_name,
                    text,
                    &format!("methods[{i}]"),
                    "a `[[methods]]` entry with keys kind, lambda, schedule, conditions, \
                     scale, observation, label",
                    e.get_ref(),
                    e.span(),
                ));
            }
        }
    }
    Ok(())
}
