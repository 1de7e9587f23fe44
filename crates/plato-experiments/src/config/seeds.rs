//! Seeds of the training runs.

use std::collections::HashSet;
use std::fmt;

use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::MAX_SEEDS;
use crate::error::{ExperimentError, check_usize};

/// The training runs of every method: their seeds.
///
/// In TOML either a list, `seeds = [0, 1, 2]`, or a table,
/// `seeds = { count = 10, base = 0 }` (seeds `base, base + 1, …`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SeedSpec {
    /// Explicit seeds (distinct).
    List(Vec<u64>),
    /// `count` consecutive seeds from `base`.
    Range {
        /// Number of seeds, in `1..=10000`.
        count: usize,
        /// First seed.
        base: u64,
    },
}

impl SeedSpec {
    /// `count` seeds from 0.
    pub fn count(count: usize) -> Self {
        SeedSpec::Range { count, base: 0 }
    }

    /// The seeds, in order.
    ///
    /// # Errors
    /// [`ExperimentError::Invalid`] naming `seeds` if there are none, too
    /// many, duplicates, or the range overflows `u64`.
    pub fn seeds(&self) -> Result<Vec<u64>, ExperimentError> {
        match self {
            SeedSpec::List(v) => {
                check_usize("seeds (length)", v.len(), 1, MAX_SEEDS)?;
                let mut seen = HashSet::new();
                for (i, s) in v.iter().enumerate() {
                    if !seen.insert(*s) {
                        return Err(ExperimentError::invalid(
                            format!("seeds[{i}]"),
                            s,
                            "distinct seeds (this one appears earlier)",
                        ));
                    }
                }
                Ok(v.clone())
            }
            SeedSpec::Range { count, base } => {
                check_usize("seeds.count", *count, 1, MAX_SEEDS)?;
                if base.checked_add(*count as u64 - 1).is_none() {
                    return Err(ExperimentError::invalid(
                        "seeds.base",
                        base,
                        "a base such that base + count - 1 fits in 64 bits",
                    ));
                }
                Ok((0..*count as u64).map(|k| base + k).collect())
            }
        }
    }
}

impl Serialize for SeedSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        match self {
            SeedSpec::List(v) => v.serialize(s),
            SeedSpec::Range { count, base } => {
                let mut st = s.serialize_struct("SeedRange", 2)?;
                st.serialize_field("count", count)?;
                st.serialize_field("base", base)?;
                st.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for SeedSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SeedSpec;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a list of seeds like [0, 1, 2] or a table like { count = 10, base = 0 }",
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SeedSpec, A::Error> {
                let mut v = Vec::new();
                while let Some(s) = seq.next_element::<u64>()? {
                    v.push(s);
                }
                Ok(SeedSpec::List(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SeedSpec, A::Error> {
                let mut count = None;
                let mut base = None;
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "count" => count = Some(map.next_value::<usize>()?),
                        "base" => base = Some(map.next_value::<u64>()?),
                        other => {
                            return Err(de::Error::unknown_field(other, &["count", "base"]));
                        }
                    }
                }
                let count = count.ok_or_else(|| de::Error::missing_field("count"))?;
                Ok(SeedSpec::Range {
                    count,
                    base: base.unwrap_or(0),
                })
            }
        }
        d.deserialize_any(V)
    }
}
