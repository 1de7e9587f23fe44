//! Experiment configuration: the TOML schema, its validation, and its
//! resolution into one `plato-algos` trainer configuration per method.
//!
//! See the [crate documentation](crate) for the schema with an example file.

use std::collections::HashSet;
use std::fmt;
use std::path::{Path, PathBuf};

use plato_algos::{
    BetaSchedule, CommandConfig, LocalMapConfig, Method, NoiseConfig, ObservationKind,
    TaskCostConfig, TrainerConfig,
};
use plato_world::{
    CameraConfig, CanyonConfig, ForestConfig, LaserConfig, ProprioceptiveNoise, SensorConfig,
    SwitchingConfig, WorldConfig,
};
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{ExperimentError, check_f64, check_usize};

/// Largest number of seeds (training runs per method).
pub const MAX_SEEDS: usize = 10_000;
/// Largest number of methods in one experiment.
pub const MAX_METHODS: usize = 64;
/// Largest KL weight `λ` (as `plato-algos`).
pub const MAX_LAMBDA: f64 = plato_algos::method::MAX_LAMBDA;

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

/// A method's kind (see [`Method`] for what each does).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MethodKind {
    /// Supervised learning: execute and label `π*`.
    Supervised,
    /// DAgger: execute the per-step mixture `β_i π* + (1 − β_i) π_θ`,
    /// label `π*`. Needs `schedule`.
    Dagger,
    /// DAgger with coaching: mixture executed, adaptive teacher `π_λ`
    /// labels. Needs `schedule` and `lambda`. Also accepted as
    /// `dagger_coaching`.
    #[serde(alias = "dagger_coaching")]
    Coaching,
    /// PLATO: execute `π_λ`, label `π*`. Needs `lambda`.
    Plato,
    /// MPC-GPS (episodic, deterministic resets). Needs `lambda` and
    /// `conditions`.
    MpcGps,
}

impl MethodKind {
    /// The TOML spelling.
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Supervised => "supervised",
            MethodKind::Dagger => "dagger",
            MethodKind::Coaching => "coaching",
            MethodKind::Plato => "plato",
            MethodKind::MpcGps => "mpc_gps",
        }
    }
}

/// DAgger mixing schedule (see [`BetaSchedule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleKind {
    /// `β` from 1 at the first iteration to 0 at the last.
    LinearFull,
    /// `β` from 1 to 0 at iteration `N/2`.
    LinearHalf,
    /// `β` from 1 to 0 at iteration `N/4`.
    LinearQuarter,
    /// `β = 1` at the first iteration, 0 afterwards ("1-0").
    OneZero,
}

impl From<ScheduleKind> for BetaSchedule {
    fn from(s: ScheduleKind) -> Self {
        match s {
            ScheduleKind::LinearFull => BetaSchedule::LinearFull,
            ScheduleKind::LinearHalf => BetaSchedule::LinearHalf,
            ScheduleKind::LinearQuarter => BetaSchedule::LinearQuarter,
            ScheduleKind::OneZero => BetaSchedule::OneZero,
        }
    }
}

/// One `[[methods]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodSpec {
    /// The method.
    pub kind: MethodKind,
    /// KL weight `λ` (dimensionless), in `[0, 1e9]`: required by `plato`,
    /// `coaching` and `mpc_gps`, not allowed otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// Mixing schedule: required by `dagger` and `coaching`, not allowed
    /// otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<ScheduleKind>,
    /// MPC-GPS start conditions (episodes per iteration), in `1..=64`:
    /// required by `mpc_gps`, not allowed otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conditions: Option<usize>,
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
}

impl MethodSpec {
    /// A method without parameters set (fill them with the builder methods).
    pub fn new(kind: MethodKind) -> Self {
        MethodSpec {
            kind,
            lambda: None,
            schedule: None,
            conditions: None,
            observation: None,
            label: None,
        }
    }

    /// Sets `lambda`.
    pub fn with_lambda(mut self, lambda: f64) -> Self {
        self.lambda = Some(lambda);
        self
    }

    /// Sets `schedule`.
    pub fn with_schedule(mut self, schedule: ScheduleKind) -> Self {
        self.schedule = Some(schedule);
        self
    }

    /// Converts to a [`Method`], checking that exactly the parameters the
    /// kind needs are present and in range. `field` is the entry's path
    /// (`methods[2]`), used in errors.
    ///
    /// # Errors
    /// [`ExperimentError::Missing`] or [`ExperimentError::Invalid`] naming
    /// `methods[i].<parameter>`.
    pub fn to_method(&self, field: &str) -> Result<Method, ExperimentError> {
        let kind = self.kind.name();
        let needs = |name: &str, what: &str| {
            ExperimentError::missing(
                format!("{field}.{name}"),
                format!("kind \"{kind}\" needs {name} ({what})"),
            )
        };
        let refuse = |name: &str, value: &dyn fmt::Display| {
            ExperimentError::invalid(
                format!("{field}.{name}"),
                value,
                format!("no {name} for kind \"{kind}\""),
            )
        };
        let lambda_range = "a KL weight in [0, 1e9]";
        let uses_lambda = matches!(
            self.kind,
            MethodKind::Plato | MethodKind::Coaching | MethodKind::MpcGps
        );
        let uses_schedule = matches!(self.kind, MethodKind::Dagger | MethodKind::Coaching);
        let uses_conditions = self.kind == MethodKind::MpcGps;
        let lambda = match (uses_lambda, self.lambda) {
            (true, Some(l)) => {
                check_f64(
                    &format!("{field}.lambda"),
                    l,
                    |v| (0.0..=MAX_LAMBDA).contains(&v),
                    lambda_range,
                )?;
                l
            }
            (true, None) => return Err(needs("lambda", lambda_range)),
            (false, Some(l)) => return Err(refuse("lambda", &l)),
            (false, None) => 0.0,
        };
        let schedules = "one of \"linear_full\", \"linear_half\", \"linear_quarter\", \"one_zero\"";
        let schedule = match (uses_schedule, self.schedule) {
            (true, Some(s)) => BetaSchedule::from(s),
            (true, None) => return Err(needs("schedule", schedules)),
            (false, Some(s)) => return Err(refuse("schedule", &format!("{s:?}"))),
            (false, None) => BetaSchedule::OneZero,
        };
        let conditions = match (uses_conditions, self.conditions) {
            (true, Some(c)) => {
                check_usize(&format!("{field}.conditions"), c, 1, 64)?;
                c
            }
            (true, None) => return Err(needs("conditions", "an integer in 1..=64")),
            (false, Some(c)) => return Err(refuse("conditions", &c)),
            (false, None) => 0,
        };
        let method = match self.kind {
            MethodKind::Supervised => Method::Supervised,
            MethodKind::Dagger => Method::Dagger { schedule },
            MethodKind::Coaching => Method::DaggerCoaching { schedule, lambda },
            MethodKind::Plato => Method::Plato { lambda },
            MethodKind::MpcGps => Method::MpcGps { lambda, conditions },
        };
        method.validate().map_err(|e| ExperimentError::Trainer {
            context: field.to_string(),
            message: e.to_string(),
        })?;
        Ok(method)
    }
}

/// An experiment file (TOML), as written.
///
/// [`ExperimentConfig::resolve`] validates it and builds an [`Experiment`].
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
    /// Overrides of any other `plato-algos` [`TrainerConfig`] field, in its
    /// serde layout (e.g. `[trainer.teacher] horizon = 15`,
    /// `[trainer.training] epochs = 10`, `[trainer.world.Forest]
    /// mean_spacing = 3.0`). Keys must exist in the trainer configuration;
    /// the fields set above (iterations, flight time, evaluation flights and
    /// cap, noise, observation) cannot be overridden here.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub trainer: toml::Table,
}

/// One method of an experiment, fully resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Arm {
    /// Unique name (records, tables, plots).
    pub label: String,
    /// The method.
    pub method: Method,
    /// Its trainer configuration (validated).
    pub trainer: TrainerConfig,
}

/// A validated experiment: methods with their trainer configurations, seeds
/// and output folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The file it came from.
    pub config: ExperimentConfig,
    /// The methods, in file order.
    pub arms: Vec<Arm>,
    /// The seeds, in file order.
    pub seeds: Vec<u64>,
    /// The output folder.
    pub output: PathBuf,
}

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

/// Merges `over` into `base` key by key; every key of `over` must exist in
/// `base` with a value of the same type (an integer is accepted where a
/// float is expected).
fn overlay(base: &mut toml::Table, over: &toml::Table, path: &str) -> Result<(), ExperimentError> {
    for (key, value) in over {
        let p = format!("{path}.{key}");
        if let Some((_, hint)) = OWNED.iter().find(|(o, _)| *o == p) {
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

impl ExperimentConfig {
    /// Parses an experiment file's text. `source_name` (a path or a preset
    /// name) prefixes parse errors. Does not validate: see
    /// [`resolve`](Self::resolve), or use [`Experiment::from_toml_str`].
    ///
    /// # Errors
    /// [`ExperimentError::Parse`] for invalid TOML, unknown keys, missing
    /// fields or wrong types (the message names the key and its line).
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ExperimentError> {
        parse_toml(text, source_name)
    }

    /// Reads and parses an experiment file.
    ///
    /// # Errors
    /// [`ExperimentError::Io`], or as [`from_toml_str`](Self::from_toml_str).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ExperimentError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The file as TOML text (round-trips through
    /// [`from_toml_str`](Self::from_toml_str)).
    ///
    /// # Errors
    /// [`ExperimentError::Parse`] if a value cannot be written as TOML (a
    /// seed above `i64::MAX`).
    pub fn to_toml_string(&self) -> Result<String, ExperimentError> {
        toml::to_string(self).map_err(|e| ExperimentError::Parse {
            source_name: self.name.clone(),
            message: e.to_string(),
        })
    }

    /// Checks the fields that do not depend on `plato-algos`.
    fn validate_own(&self) -> Result<(), ExperimentError> {
        let name_ok = |s: &str| {
            let n = s.chars().count();
            (1..=100).contains(&n) && !s.chars().any(char::is_control)
        };
        if !name_ok(&self.name) {
            return Err(ExperimentError::invalid(
                "name",
                format!("{:?}", self.name),
                "1 to 100 characters without control characters",
            ));
        }
        if let Some(out) = &self.output
            && out.as_os_str().is_empty()
        {
            return Err(ExperimentError::invalid(
                "output",
                "\"\"",
                "a folder path (or leave it out for results/<name>)",
            ));
        }
        check_usize("iterations", self.iterations, 1, 10_000)?;
        check_f64(
            "flight_time_s",
            self.flight_time_s,
            |v| v > 0.0 && v <= 1e6,
            "a duration in (0, 1e6] s",
        )?;
        self.seeds.seeds()?;
        check_usize("evaluation.flights", self.evaluation.flights, 1, 10_000)?;
        check_f64(
            "evaluation.max_flight_time_s",
            self.evaluation.max_flight_time_s,
            |v| v > 0.0 && v <= 1e5,
            "a duration in (0, 1e5] s",
        )?;
        let n = &self.noise;
        check_f64(
            "noise.control_rad_s",
            n.control_rad_s,
            |v| (0.0..=1000.0).contains(&v),
            "a standard deviation in [0, 1000] rad/s",
        )?;
        for (field, v, unit) in [
            ("noise.orientation", n.orientation, ""),
            ("noise.linear_velocity_m_s", n.linear_velocity_m_s, " m/s"),
            (
                "noise.angular_velocity_rad_s",
                n.angular_velocity_rad_s,
                " rad/s",
            ),
            ("noise.sensor", n.sensor, ""),
        ] {
            check_f64(
                field,
                v,
                |x| (0.0..=100.0).contains(&x),
                &format!("a standard deviation in [0, 100]{unit}"),
            )?;
        }
        if let Some(m) = &self.local_map {
            m.validate().map_err(|e| ExperimentError::Trainer {
                context: "local_map".into(),
                message: e.to_string(),
            })?;
        }
        check_usize("methods (count)", self.methods.len(), 1, MAX_METHODS)?;
        Ok(())
    }

    /// The observation for `choice` with this file's sensor and noise.
    fn observation_kind(&self, choice: ObservationChoice) -> ObservationKind {
        match choice {
            ObservationChoice::Sensor => ObservationKind::Sensor(match self.sensor {
                SensorKind::Laser => SensorConfig::Laser(LaserConfig {
                    noise_sigma: self.noise.sensor,
                    ..LaserConfig::default()
                }),
                SensorKind::Camera => SensorConfig::Camera(CameraConfig {
                    noise_sigma: self.noise.sensor,
                    ..CameraConfig::default()
                }),
            }),
            ObservationChoice::FullState => {
                ObservationKind::FullState(self.local_map.unwrap_or_default())
            }
        }
    }

    /// The trainer configuration shared by all methods, before `[trainer]`
    /// overrides and per-method observations: `plato-algos` defaults with
    /// this file's world, task, observation, noise, iterations, flight time
    /// and evaluation.
    ///
    /// Task per world: forest [`TaskCostConfig::forest`] (2 m/s along +x);
    /// canyon [`TaskCostConfig::canyon`] (6 m/s along the centre line, with
    /// centring); switching: the forest's 2 m/s (safe in both sections)
    /// along the centre line with the canyon's centring (this crate's
    /// choice; the paper gives no target for the switching world).
    pub fn trainer_config(&self) -> TrainerConfig {
        let (world, cost) = match self.world {
            WorldKind::Forest => (
                WorldConfig::Forest(ForestConfig::default()),
                TaskCostConfig::forest(),
            ),
            WorldKind::Canyon => (
                WorldConfig::Canyon(CanyonConfig::default()),
                TaskCostConfig::canyon(),
            ),
            WorldKind::Switching => {
                let canyon = TaskCostConfig::canyon();
                (
                    WorldConfig::Switching(SwitchingConfig::default()),
                    TaskCostConfig {
                        follow_track: true,
                        centring_gain_per_s: canyon.centring_gain_per_s,
                        max_centring_speed_m_s: canyon.max_centring_speed_m_s,
                        ..TaskCostConfig::forest()
                    },
                )
            }
        };
        let defaults = TrainerConfig::default();
        TrainerConfig {
            iterations: self.iterations,
            flight_time_s: self.flight_time_s,
            world,
            observation: self.observation_kind(self.observation),
            cost,
            noise: NoiseConfig {
                control_rad_s: self.noise.control_rad_s,
                proprioceptive: ProprioceptiveNoise {
                    orientation: self.noise.orientation,
                    linear_velocity: self.noise.linear_velocity_m_s,
                    angular_velocity: self.noise.angular_velocity_rad_s,
                },
            },
            evaluation: plato_algos::EvalConfig {
                flights: self.evaluation.flights,
                max_flight_time_s: self.evaluation.max_flight_time_s,
                ..defaults.evaluation
            },
            commands: self.commands.then(CommandConfig::default),
            ..defaults
        }
    }

    /// Applies the `[trainer]` overrides to `base`.
    fn apply_overrides(&self, base: TrainerConfig) -> Result<TrainerConfig, ExperimentError> {
        if self.trainer.is_empty() {
            return Ok(base);
        }
        let value = toml::Value::try_from(&base).map_err(|e| ExperimentError::Trainer {
            context: "trainer (serialising the defaults)".into(),
            message: e.to_string(),
        })?;
        let toml::Value::Table(mut table) = value else {
            return Err(ExperimentError::Trainer {
                context: "trainer".into(),
                message: "the trainer configuration did not serialise to a table".into(),
            });
        };
        overlay(&mut table, &self.trainer, "trainer")?;
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ExperimentError::Trainer {
                context: "trainer".into(),
                message: e.message().to_string(),
            })
    }

    /// Validates the file and resolves it into an [`Experiment`]: one
    /// [`Arm`] (label, method, trainer configuration) per `[[methods]]`
    /// entry, the seeds and the output folder.
    ///
    /// # Errors
    /// The first problem found, naming its field: [`ExperimentError::Invalid`],
    /// [`ExperimentError::Missing`], [`ExperimentError::UnknownKey`] (in
    /// `[trainer]`), or [`ExperimentError::Trainer`] if `plato-algos` rejects
    /// the resolved configuration.
    pub fn resolve(&self) -> Result<Experiment, ExperimentError> {
        self.validate_own()?;
        let seeds = self.seeds.seeds()?;
        let base = self.apply_overrides(self.trainer_config())?;
        let mut arms: Vec<Arm> = Vec::with_capacity(self.methods.len());
        let mut labels: HashSet<String> = HashSet::new();
        for (i, spec) in self.methods.iter().enumerate() {
            let field = format!("methods[{i}]");
            let method = spec.to_method(&field)?;
            let mut trainer = base.clone();
            let overridden = spec.observation.filter(|o| *o != self.observation);
            if let Some(choice) = spec.observation {
                trainer.observation = self.observation_kind(choice);
            }
            let label = match &spec.label {
                Some(l) => {
                    let n = l.chars().count();
                    if !(1..=100).contains(&n) || l.chars().any(char::is_control) {
                        return Err(ExperimentError::invalid(
                            format!("{field}.label"),
                            format!("{l:?}"),
                            "1 to 100 characters without control characters",
                        ));
                    }
                    l.clone()
                }
                None => match overridden {
                    Some(o) => format!("{}[{}]", method.name(), o.name()),
                    None => method.name(),
                },
            };
            if !labels.insert(label.clone()) {
                return Err(ExperimentError::invalid(
                    format!("{field}.label"),
                    format!("{label:?}"),
                    "a label distinct from the other methods' (set `label` to tell them apart)",
                ));
            }
            trainer.validate().map_err(|e| ExperimentError::Trainer {
                context: format!("{field} ({label})"),
                message: e.to_string(),
            })?;
            arms.push(Arm {
                label,
                method,
                trainer,
            });
        }
        let output = self
            .output
            .clone()
            .unwrap_or_else(|| Path::new("results").join(&self.name));
        Ok(Experiment {
            config: self.clone(),
            arms,
            seeds,
            output,
        })
    }
}

impl Experiment {
    /// Parses and resolves an experiment file's text.
    ///
    /// # Errors
    /// As [`ExperimentConfig::from_toml_str`] and [`ExperimentConfig::resolve`].
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ExperimentError> {
        ExperimentConfig::from_toml_str(text, source_name)?.resolve()
    }

    /// Reads, parses and resolves an experiment file.
    ///
    /// # Errors
    /// As [`ExperimentConfig::from_file`] and [`ExperimentConfig::resolve`].
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ExperimentError> {
        ExperimentConfig::from_file(path)?.resolve()
    }

    /// Number of jobs (methods × seeds).
    pub fn job_count(&self) -> usize {
        self.arms.len() * self.seeds.len()
    }

    /// Training iterations per job.
    pub fn iterations(&self) -> usize {
        self.config.iterations
    }

    /// The arm with this label.
    pub fn arm(&self, label: &str) -> Option<&Arm> {
        self.arms.iter().find(|a| a.label == label)
    }

    /// Hash (16 hex digits, FNV-1a 64) of everything that determines the
    /// results: every arm's label, method and full trainer configuration,
    /// and the seeds. The name, description and output folder do not
    /// enter. Stored in the output folder so that resuming with another
    /// configuration is refused.
    pub fn config_hash(&self) -> String {
        #[derive(Serialize)]
        struct Key<'a> {
            arms: &'a [Arm],
            seeds: &'a [u64],
        }
        let json = serde_json::to_string(&Key {
            arms: &self.arms,
            seeds: &self.seeds,
        })
        .unwrap_or_default();
        format!("{:016x}", fnv1a64(json.as_bytes()))
    }

    /// Replaces the seeds by `count` seeds from 0 (the `--seeds N` flag).
    ///
    /// # Errors
    /// [`ExperimentError::Invalid`] naming `seeds.count` if `count` is not in
    /// `1..=10000`.
    pub fn with_seed_count(mut self, count: usize) -> Result<Self, ExperimentError> {
        let spec = SeedSpec::count(count);
        self.seeds = spec.seeds()?;
        self.config.seeds = spec;
        Ok(self)
    }

    /// Replaces the output folder.
    pub fn with_output(mut self, output: impl Into<PathBuf>) -> Self {
        self.output = output.into();
        self.config.output = Some(self.output.clone());
        self
    }
}

/// FNV-1a, 64 bits (stable across platforms and Rust versions).
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
