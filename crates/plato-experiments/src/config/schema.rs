//! The experiment file's schema: worlds, sensors, observations,
//! evaluation, noise, methods and the file itself.

use std::path::PathBuf;

use plato_algos::Method;
use plato_quadrotor::LocalMapConfig;
use serde::{Deserialize, Serialize};

use super::SeedSpec;
use crate::error::ExperimentError;

/// The world the vehicle trains and is evaluated in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldKind {
    /// Vertical cylinders of radius 0.5 m, mean spacing 2.5 m; target 2 m/s
    /// along +x.
    Forest,
    /// A winding canyon 4 m wide; target 6 m/s along its centre line.
    Canyon,
    /// Canyon, forest, canyon, … sections of 100 m in one flight; target
    /// 2 m/s along the centre line (see [`ExperimentConfig::trainer_config`]).
    Switching,
}

impl WorldKind {
    /// `forest`, `canyon` or `switching`.
    pub fn name(self) -> &'static str {
        match self {
            WorldKind::Forest => "forest",
            WorldKind::Canyon => "canyon",
            WorldKind::Switching => "switching",
        }
    }
}

/// The sensor of the observation-based policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// 30 beams over a 180° fan, 5 m range: observation of 40 values.
    Laser,
    /// 5 × 20 grayscale image, 100° field of view: observation of 110 values.
    Camera,
}

impl SensorKind {
    /// `laser` or `camera`.
    pub fn name(self) -> &'static str {
        match self {
            SensorKind::Laser => "laser",
            SensorKind::Camera => "camera",
        }
    }
}

/// What the learned policy observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationChoice {
    /// The paper's observation: orientation, velocities and the sensor.
    #[default]
    Sensor,
    /// The "full state" comparison: height, lateral offset, orientation,
    /// velocities and an oracle local 2-D distance map (see
    /// [`LocalMapConfig`]).
    FullState,
}

impl ObservationChoice {
    /// `sensor` or `full_state`.
    pub fn name(self) -> &'static str {
        match self {
            ObservationChoice::Sensor => "sensor",
            ObservationChoice::FullState => "full_state",
        }
    }
}

/// Evaluation of every trained policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationSpec {
    /// Flights of the learned policy alone per iteration and seed, in
    /// `1..=10000` (the paper: 20).
    pub flights: usize,
    /// Cap on each flight (s), in `(0, 1e5]`: a flight that survives this
    /// long counts as this long.
    pub max_flight_time_s: f64,
}

/// Gaussian noise on controls and observations (the paper adds both without
/// giving levels). Standard deviations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// On each executed motor speed (rad/s), in `[0, 1000]`.
    pub control_rad_s: f64,
    /// On each quaternion component of the observation (unitless), in `[0, 100]`.
    pub orientation: f64,
    /// On each body linear velocity component (m/s), in `[0, 100]`.
    pub linear_velocity_m_s: f64,
    /// On each body angular velocity component (rad/s), in `[0, 100]`.
    pub angular_velocity_rad_s: f64,
    /// On each sensor value: laser range (m) or camera intensity (in `[0, 1]`
    /// units), in `[0, 100]`.
    pub sensor: f64,
}

/// One `[[methods]]` entry: a [`Method`] in its serde form (its `kind` and
/// parameters, e.g. `kind = "plato"`, `lambda = 10.0`; see [`Method`] for
/// every kind), and optionally this arm's observation and label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodSpec {
    /// The method's keys (`kind` and its parameters), read by
    /// [`to_method`](MethodSpec::to_method).
    #[serde(flatten)]
    pub method: toml::Table,
    /// Overrides the experiment's `observation` for this method (the
    /// full-state comparison flies the same method with both).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observation: Option<ObservationChoice>,
    /// Name in records, tables and plots; default [`Method::name`] (e.g.
    /// `plato(lambda=1)`), with `[full_state]` appended when `observation`
    /// is overridden to the full state. 1 to 100 characters, no control
    /// characters; distinct across methods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Overrides of this arm's trainer configuration, applied after the
    /// experiment's `[trainer]` ones (`[methods.trainer.teacher]
    /// horizon = 20`); the same keys and restrictions.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub trainer: toml::Table,
}

/// The `kind`s a method may have, for error messages.
const KINDS: &str = "supervised, dagger, coaching, plato, mpc_gps, plato_episodic or dart (see plato_algos::Method)";

impl MethodSpec {
    /// The entry of `method` (no observation override, the default label).
    pub fn from_method(method: &Method) -> Self {
        let method = match toml::Value::try_from(method) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        MethodSpec {
            method,
            observation: None,
            label: None,
            trainer: toml::Table::new(),
        }
    }

    /// The [`Method`] of this entry, validated. `field` is the entry's path
    /// (`methods[2]`), used in errors.
    ///
    /// # Errors
    /// [`ExperimentError::Missing`] or [`ExperimentError::Invalid`] naming
    /// `methods[i].<parameter>` and what is allowed.
    pub fn to_method(&self, field: &str) -> Result<Method, ExperimentError> {
        let kind = self
            .method
            .get("kind")
            .and_then(|k| k.as_str())
            .unwrap_or("?")
            .to_string();
        let method = Method::deserialize(toml::Value::Table(self.method.clone()))
            .map_err(|e| method_error(field, &kind, &e.to_string()))?;
        // serde ignores extra keys of a parameterless kind (`supervised`):
        // every key must be one the method writes back.
        let known = MethodSpec::from_method(&method).method;
        if let Some(extra) = self.method.keys().find(|k| !known.contains_key(*k)) {
            return Err(ExperimentError::invalid(
                format!("{field}.{extra}"),
                &self.method[extra],
                format!("no {extra} for kind \"{kind}\""),
            ));
        }
        method.validate().map_err(|e| {
            let name = match &e {
                plato_algos::AlgoError::InvalidConfig { field: f, .. } => {
                    f.rsplit("::").next().unwrap_or(f).to_string()
                }
                _ => String::new(),
            };
            ExperimentError::Trainer {
                context: format!("{field}.{name}"),
                message: e.to_string(),
                source: Some(Box::new(e)),
            }
        })?;
        Ok(method)
    }
}

/// An experiment error for a `[[methods]]` entry that does not read as a
/// [`Method`] (serde's message `message`), naming the parameter.
fn method_error(field: &str, kind: &str, message: &str) -> ExperimentError {
    let quoted = |prefix: &str| {
        message
            .split(prefix)
            .nth(1)
            .and_then(|rest| rest.split('`').next())
            .map(str::to_string)
    };
    if let Some(name) = quoted("missing field `") {
        return ExperimentError::missing(
            format!("{field}.{name}"),
            format!("kind \"{kind}\" needs {name} ({})", parameter_range(&name)),
        );
    }
    if let Some(name) = quoted("unknown field `") {
        return ExperimentError::invalid(
            format!("{field}.{name}"),
            &name,
            format!("no {name} for kind \"{kind}\" ({message})"),
        );
    }
    let unknown_kind = quoted("unknown variant `").is_some_and(|v| v == kind);
    if unknown_kind || message.contains("missing field `kind`") {
        return ExperimentError::invalid(format!("{field}.kind"), kind, format!("one of {KINDS}"));
    }
    ExperimentError::invalid(field.to_string(), kind, format!("a method ({message})"))
}

/// What a method parameter takes, in words.
fn parameter_range(name: &str) -> &'static str {
    match name {
        "lambda" => "a KL weight in [0, 1e9]",
        "schedule" => "one of \"linear_full\", \"linear_half\", \"linear_quarter\", \"one_zero\"",
        "conditions" => "an integer in 1..=64",
        "scale" => "a noise scale in [0, 1e6]",
        "kind" => KINDS,
        _ => "see plato_algos::Method",
    }
}

/// An experiment file (TOML), as written.
///
/// [`ExperimentConfig::resolve`] validates it and builds an [`Experiment`](super::Experiment).
/// Unknown keys and missing required fields are errors (`toml`'s message
/// names the key and its line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Name of the experiment (1 to 100 characters, no control characters).
    pub name: String,
    /// Free text (optional).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Output folder (optional); default `results/<name>` relative to the
    /// working directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<PathBuf>,
    /// The world.
    pub world: WorldKind,
    /// The sensor of observation-based policies.
    pub sensor: SensorKind,
    /// What the policies observe (default `sensor`); a method may override it.
    #[serde(default)]
    pub observation: ObservationChoice,
    /// Local map of the full-state observation (optional; `plato-algos`
    /// defaults: 7 × 7 cells of 1 m, clipped at 3 m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_map: Option<LocalMapConfig>,
    /// User velocity commands as an extra policy input (default false):
    /// forward 1 to 2.5 m/s, sideways ±1 m/s, resampled when reached.
    #[serde(default)]
    pub commands: bool,
    /// Training iterations per run, in `1..=10000`.
    pub iterations: usize,
    /// Simulated flight time per training iteration (s), in `(0, 1e6]` (the
    /// paper: 120).
    pub flight_time_s: f64,
    /// Seeds of the training runs (the same for every method).
    pub seeds: SeedSpec,
    /// Evaluation flights.
    pub evaluation: EvaluationSpec,
    /// Control and observation noise.
    pub noise: NoiseSpec,
    /// The methods compared (1 to 64).
    pub methods: Vec<MethodSpec>,
    /// Overrides of any other `plato-algos` [`TrainerConfig`](plato_quadrotor::TrainerConfig) field, in its
    /// serde layout (e.g. `[trainer.teacher] horizon = 15`,
    /// `[trainer.training] epochs = 10`, `[trainer.world.Forest]
    /// mean_spacing = 3.0`). Keys must exist in the trainer configuration;
    /// the fields set above (iterations, flight time, evaluation flights and
    /// cap, noise, observation) cannot be overridden here.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub trainer: toml::Table,
}
