//! The `[trainer]` overlay: overrides merged into the trainer
//! configuration's serde layout.

use crate::error::ExperimentError;

/// Trainer keys set by the experiment's own fields (not overridable in
/// `[trainer]`).
const OWNED: &[(&str, &str)] = &[
    (
        "trainer.iterations",
        "set it with the top-level `iterations`",
    ),
    (
        "trainer.flight_time_s",
        "set it with the top-level `flight_time_s`",
    ),
    (
        "trainer.evaluation.flights",
        "set it with `evaluation.flights`",
    ),
    (
        "trainer.evaluation.max_flight_time_s",
        "set it with `evaluation.max_flight_time_s`",
    ),
    ("trainer.noise", "set it with the `[noise]` table"),
    (
        "trainer.observation",
        "set it with `sensor`, `observation`, `local_map` and `noise.sensor`",
    ),
];

/// Optional tables of the trainer configuration, absent from its serialised
/// default (`None`): an override may add them whole; their own keys are
/// then checked when the trainer configuration is deserialised. The
/// ceiling belongs to a task cost: the run's, and the one after a world
/// switch (`trainer.switch.cost`, present when the world is "switching").
const OPTIONAL_TABLES: [&str; 2] = ["trainer.cost.ceiling", "trainer.switch.cost.ceiling"];

/// Merges `over` into `base` key by key; every key of `over` must exist in
/// `base` with a value of the same type (an integer is accepted where a
/// float is expected).
pub(super) fn overlay(
    base: &mut toml::Table,
    over: &toml::Table,
    path: &str,
) -> Result<(), ExperimentError> {
    for (key, value) in over {
        let p = format!("{path}.{key}");
        // `trainer.…` or a method's `methods[i].trainer.…`.
        let owned = p.find("trainer.").map(|at| &p[at..]);
        if let Some((_, hint)) = OWNED.iter().find(|(o, _)| Some(*o) == owned) {
            return Err(ExperimentError::UnknownKey {
                field: p,
                expected: format!("not overridable in [trainer]: {hint}"),
            });
        }
        let allowed = || {
            let keys: Vec<&str> = base.keys().map(String::as_str).collect();
            if keys.is_empty() {
                "no keys at this level".to_string()
            } else {
                format!("one of {}", keys.join(", "))
            }
        };
        let expected = allowed();
        if !base.contains_key(key)
            && value.is_table()
            && OPTIONAL_TABLES.iter().any(|o| Some(*o) == owned)
        {
            base.insert(key.clone(), value.clone());
            continue;
        }
        let Some(slot) = base.get_mut(key) else {
            return Err(ExperimentError::UnknownKey { field: p, expected });
        };
        match (slot, value) {
            (toml::Value::Table(b), toml::Value::Table(o)) => overlay(b, o, &p)?,
            (toml::Value::Table(_), other) => {
                return Err(ExperimentError::invalid(
                    p,
                    other,
                    format!("a table with keys {expected}"),
                ));
            }
            (slot @ toml::Value::Float(_), toml::Value::Integer(i)) => {
                *slot = toml::Value::Float(*i as f64);
            }
            (slot, v) if slot.same_type(v) => *slot = v.clone(),
            (slot, v) => {
                return Err(ExperimentError::invalid(
                    p,
                    v,
                    format!("a {} (like the default {slot})", slot.type_str()),
                ));
            }
        }
    }
    Ok(())
}
