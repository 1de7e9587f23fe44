//! The experiment file's schema: worlds, sensors, observations,
//! evaluation, noise, methods and the file itself.

use std::fmt;
use std::path::PathBuf;

use plato_algos::{BetaSchedule, Method};
use plato_quadrotor::LocalMapConfig;
use serde::{Deserialize, Serialize};

use super::{MAX_LAMBDA, SeedSpec};
use crate::error::{ExperimentError, check_f64, check_usize};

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
    /// PLATO on MPC-GPS's episodic conditions (same start states, worlds
    /// and resets as `mpc_gps` with the same `conditions`). Needs `lambda`
    /// and `conditions`.
    PlatoEpisodic,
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
            MethodKind::PlatoEpisodic => "plato_episodic",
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
            MethodKind::Plato
                | MethodKind::Coaching
                | MethodKind::MpcGps
                | MethodKind::PlatoEpisodic
        );
        let uses_schedule = matches!(self.kind, MethodKind::Dagger | MethodKind::Coaching);
        let uses_conditions = matches!(self.kind, MethodKind::MpcGps | MethodKind::PlatoEpisodic);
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
            MethodKind::PlatoEpisodic => Method::PlatoEpisodic { lambda, conditions },
        };
        method.validate().map_err(|e| ExperimentError::Trainer {
            context: field.to_string(),
            message: e.to_string(),
            source: Some(Box::new(e)),
        })?;
        Ok(method)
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
