//! Validation and resolution of an experiment file into an [`Experiment`].

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use plato_quadrotor::{
    CommandConfig, NoiseConfig, ObservationKind, TaskCostConfig, TrainerConfig, WorldSwitch,
};
use plato_world::{
    CameraConfig, CanyonConfig, ForestConfig, LaserConfig, ProprioceptiveNoise, SensorConfig,
    WorldConfig,
};
use serde::Serialize;

use super::overlay::overlay;
use super::parse::{check_shapes, parse_toml};
use super::{
    Arm, Experiment, ExperimentConfig, MAX_METHODS, ObservationChoice, SeedSpec, SensorKind,
    WorldKind, fnv1a64,
};
use crate::error::{ExperimentError, check_f64, check_usize};

impl ExperimentConfig {
    /// Parses an experiment file's text. `source_name` (a path or a preset
    /// name) prefixes parse errors. Does not validate: see
    /// [`resolve`](Self::resolve), or use [`Experiment::from_toml_str`].
    ///
    /// # Errors
    /// [`ExperimentError::Parse`] for invalid TOML, unknown keys, missing
    /// fields or wrong types (the message names the key and its line).
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ExperimentError> {
        check_shapes(text, source_name)?;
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
                source: Some(Box::new(e)),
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
    /// centring); switching, by training iteration as the paper describes
    /// it ("the vehicle switches from the canyon to the forest halfway
    /// through training"): the canyon at 6 m/s for the first
    /// `iterations / 2` iterations, then the forest at 2 m/s (a
    /// [`WorldSwitch`]; each iteration's policy is evaluated in the world of
    /// that iteration). The paper's "and then switches back to the forest"
    /// is read as a slip of the pen for "stays in the forest": there is one
    /// switch. The distance-based `SwitchingConfig` world of plato-world
    /// (canyon, forest, canyon, ... along one track) is not used by this
    /// kind.
    pub fn trainer_config(&self) -> TrainerConfig {
        let (world, cost, switch) = match self.world {
            WorldKind::Forest => (
                WorldConfig::Forest(ForestConfig::default()),
                TaskCostConfig::forest(),
                None,
            ),
            WorldKind::Canyon => (
                WorldConfig::Canyon(CanyonConfig::default()),
                TaskCostConfig::canyon(),
                None,
            ),
            WorldKind::Switching => (
                WorldConfig::Canyon(CanyonConfig::default()),
                TaskCostConfig::canyon(),
                (self.iterations >= 2).then(|| WorldSwitch {
                    at_iteration: self.iterations / 2,
                    world: WorldConfig::Forest(ForestConfig::default()),
                    cost: TaskCostConfig::forest(),
                }),
            ),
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
            evaluation: plato_quadrotor::EvalConfig {
                flights: self.evaluation.flights,
                max_flight_time_s: self.evaluation.max_flight_time_s,
                ..defaults.evaluation
            },
            commands: self.commands.then(CommandConfig::default),
            switch,
            ..defaults
        }
    }

    /// Applies the `[trainer]` overrides to `base`.
    fn apply_overrides(&self, base: TrainerConfig) -> Result<TrainerConfig, ExperimentError> {
        apply_overrides(base, &self.trainer, "trainer")
    }
}

/// Applies the overrides `over` (a `[trainer]` table, at path `path` in the
/// file) to `base`.
fn apply_overrides(
    base: TrainerConfig,
    over: &toml::Table,
    path: &str,
) -> Result<TrainerConfig, ExperimentError> {
    {
        if over.is_empty() {
            return Ok(base);
        }
        let value = toml::Value::try_from(&base).map_err(|e| ExperimentError::Trainer {
            context: "trainer (serialising the defaults)".into(),
            message: e.to_string(),
            source: None,
        })?;
        let toml::Value::Table(mut table) = value else {
            return Err(ExperimentError::Trainer {
                context: "trainer".into(),
                message: "the trainer configuration did not serialise to a table".into(),
                source: None,
            });
        };
        overlay(&mut table, over, path)?;
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ExperimentError::Trainer {
                context: path.into(),
                message: e.message().to_string(),
                source: None,
            })
    }
}

impl ExperimentConfig {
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
            let mut trainer =
                apply_overrides(base.clone(), &spec.trainer, &format!("{field}.trainer"))?;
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
                source: Some(Box::new(e)),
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
