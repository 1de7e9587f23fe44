//! Configuration of a training run (serde, validated).

use plato_dynamics::QuadrotorParams;
use plato_ilqg::{IlqgConfig, MpcConfig};
use plato_policy::{MlpConfig, TrainConfig};
use plato_world::{
    CameraConfig, ForestConfig, LaserConfig, ProprioceptiveNoise, SensorConfig, WorldConfig,
};
use serde::{Deserialize, Serialize};

use plato_algos::{
    AlgoError, DiagnosticsConfig, EvalProtocol, LoopConfig, TeacherConfig, check_f64, check_usize,
};

use crate::cost::TaskCostConfig;

/// What the learner observes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ObservationKind {
    /// The paper's observation: orientation (4), body linear velocity (3),
    /// body angular velocity (3) and a sensor (30 laser ranges or a 5 × 20
    /// camera image): 40 or 110 values (plus the command, if any).
    Sensor(SensorConfig),
    /// "Full state" for the oracle-SLAM comparison: the state (by default
    /// height above ground, lateral offset from the track's centre line,
    /// orientation, world linear velocity, body angular velocity) and a
    /// local 2-D distance map (see [`LocalMapConfig`]).
    FullState(LocalMapConfig),
}

/// The full-state observation (oracle, for the full-state experiment): the
/// state part ([`FullStateLayout`]) and a local 2-D distance map around
/// the vehicle, a `cells × cells` grid in the horizontal plane at the
/// vehicle's height, centred on the vehicle, with the distance (m) from each
/// cell centre to the nearest obstacle surface, clipped to `[−clip_m,
/// clip_m]`. The ground is not part of the map. Row-major: rows back to
/// front, columns right to left, along the heading (yaw) or along the world
/// axes ([`MapFrame`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalMapConfig {
    /// Cells per side, odd, in `1..=31`. Default 7.
    pub cells: usize,
    /// Cell spacing (m), in `(0, 10]`. Default 1.
    pub spacing_m: f64,
    /// Clipping distance (m), in `(0, 100]`. Default 3.
    pub clip_m: f64,
    /// The map's axes. Default [`MapFrame::Heading`].
    pub frame: MapFrame,
    /// The state part. Default [`FullStateLayout::TrackRelative`].
    pub state: FullStateLayout,
}

/// The axes of the full-state observation's local map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapFrame {
    /// Rows along the vehicle's heading (yaw), columns to its left.
    #[default]
    Heading,
    /// Rows along the world's +x, columns along +y (the map does not turn
    /// with the vehicle).
    World,
}

/// The state part of the full-state observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FullStateLayout {
    /// 12 values: height above the ground (m), lateral offset from the
    /// track's centre line (m), orientation quaternion (4, scalar first,
    /// `w ≥ 0`), world linear velocity (3, m/s), body angular velocity (3,
    /// rad/s).
    #[default]
    TrackRelative,
    /// The raw 13-entry state: world position (3, m; the along-track
    /// coordinate grows without bound), orientation quaternion (4, scalar
    /// first, `w ≥ 0`), world linear velocity (3, m/s), body angular
    /// velocity (3, rad/s).
    Raw,
}

impl FullStateLayout {
    /// Number of values.
    pub fn dim(self) -> usize {
        match self {
            FullStateLayout::TrackRelative => 12,
            FullStateLayout::Raw => 13,
        }
    }
}

impl Default for LocalMapConfig {
    fn default() -> Self {
        Self {
            cells: 7,
            spacing_m: 1.0,
            clip_m: 3.0,
            frame: MapFrame::Heading,
            state: FullStateLayout::TrackRelative,
        }
    }
}

impl LocalMapConfig {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("LocalMapConfig::cells", self.cells, 1, 31)?;
        if self.cells.is_multiple_of(2) {
            return Err(AlgoError::config(
                "LocalMapConfig::cells",
                self.cells,
                "an odd integer in 1..=31",
            ));
        }
        check_f64(
            "LocalMapConfig::spacing_m",
            self.spacing_m,
            |v| v > 0.0 && v <= 10.0,
            "a spacing in (0, 10] m",
        )?;
        check_f64(
            "LocalMapConfig::clip_m",
            self.clip_m,
            |v| v > 0.0 && v <= 100.0,
            "a distance in (0, 100] m",
        )
    }
}

/// Noise of the simulated flight (the paper adds Gaussian noise to controls
/// and observations without giving levels; these are this crate's choices).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Standard deviation (rad/s) of independent Gaussian noise added to each
    /// executed motor speed (after sampling the controller, before
    /// clamping). Default 5 rad/s (about 1 % of hover). In `[0, 1000]`.
    pub control_rad_s: f64,
    /// Noise on the learner's proprioceptive inputs. Defaults: 0.01 on each
    /// quaternion component, 0.05 m/s on each velocity component, 0.05 rad/s
    /// on each angular-velocity component. The sensor's own noise (laser
    /// range, camera intensity) is set in the sensor configuration.
    pub proprioceptive: ProprioceptiveNoise,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            control_rad_s: 5.0,
            proprioceptive: ProprioceptiveNoise {
                orientation: 0.01,
                linear_velocity: 0.05,
                angular_velocity: 0.05,
            },
        }
    }
}

impl NoiseConfig {
    /// No noise at all (for deterministic tests of the controllers).
    pub fn none() -> Self {
        Self {
            control_rad_s: 0.0,
            proprioceptive: ProprioceptiveNoise::default(),
        }
    }

    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "NoiseConfig::control_rad_s",
            self.control_rad_s,
            |v| (0.0..=1000.0).contains(&v),
            "a standard deviation in [0, 1000] rad/s",
        )?;
        let p = &self.proprioceptive;
        for (name, v) in [
            ("orientation", p.orientation),
            ("linear_velocity", p.linear_velocity),
            ("angular_velocity", p.angular_velocity),
        ] {
            check_f64(
                &format!("NoiseConfig::proprioceptive::{name}"),
                v,
                |x| (0.0..=100.0).contains(&x),
                "a standard deviation in [0, 100]",
            )?;
        }
        Ok(())
    }
}

/// How learned policies are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Flights per evaluated policy, in `1..=10000`. Default 20 (the paper).
    pub flights: usize,
    /// Cap on each flight (s), in `(0, 1e5]`. Default 60 s.
    pub max_flight_time_s: f64,
    /// Whether control and observation noise are applied during evaluation
    /// (as in training). Default true.
    pub noise: bool,
    /// If true (default), flight `k` uses the same world and noise streams
    /// at every iteration (derived from `(seed, k)`: common random numbers,
    /// so learning curves compare policies on identical flights); if false
    /// they are derived from `(seed, iteration, k)`.
    pub common_flights: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            flights: 20,
            max_flight_time_s: 60.0,
            noise: true,
            common_flights: true,
        }
    }
}

impl EvalConfig {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("EvalConfig::flights", self.flights, 1, 10_000)?;
        check_f64(
            "EvalConfig::max_flight_time_s",
            self.max_flight_time_s,
            |v| v > 0.0 && v <= 1e5,
            "a duration in (0, 1e5] s",
        )
    }
}

/// Where and how the vehicle is put back after a crash during training.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResetConfig {
    /// The vehicle restarts this far (m) along +x beyond the crash site, in
    /// `[0, 1000]`. Default 5 m.
    pub advance_m: f64,
    /// Clearance (m) from every obstacle and the ground required at the
    /// restart point (the search of `Scene::free_position`), in `(0, 100]`.
    /// Default 1 m.
    pub clearance_m: f64,
}

impl Default for ResetConfig {
    fn default() -> Self {
        Self {
            advance_m: 5.0,
            clearance_m: 1.0,
        }
    }
}

impl ResetConfig {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "ResetConfig::advance_m",
            self.advance_m,
            |v| (0.0..=1000.0).contains(&v),
            "a distance in [0, 1000] m",
        )?;
        check_f64(
            "ResetConfig::clearance_m",
            self.clearance_m,
            |v| v > 0.0 && v <= 100.0,
            "a clearance in (0, 100] m",
        )
    }
}

/// The region the vehicle must stay in: leaving it is a failure (a crash in
/// training, the end of an evaluation flight), like hitting an obstacle or
/// the ground. Without it a policy could escape the obstacles by climbing
/// over the 10 m trees or drifting out of the forest's band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlightEnvelope {
    /// Highest allowed height (m) of the vehicle's centre, in `(0, 1e4]`.
    /// Default 4 m.
    pub max_height_m: f64,
    /// Largest allowed lateral distance (m) from the track's centre line,
    /// in `(0, 1e4]`. Default 12 m (inside the forest's 15 m half-band).
    pub max_lateral_m: f64,
}

impl Default for FlightEnvelope {
    fn default() -> Self {
        Self {
            max_height_m: 4.0,
            max_lateral_m: 12.0,
        }
    }
}

impl FlightEnvelope {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "FlightEnvelope::max_height_m",
            self.max_height_m,
            |v| v > 0.0 && v <= 1e4,
            "a height in (0, 1e4] m",
        )?;
        check_f64(
            "FlightEnvelope::max_lateral_m",
            self.max_lateral_m,
            |v| v > 0.0 && v <= 1e4,
            "a distance in (0, 1e4] m",
        )
    }
}

/// User velocity commands (the paper's "velocity commands in forest"):
/// the target velocity `v* = (forward, sideways, 0)` (world frame, m/s) is a
/// command drawn uniformly from `forward ∈ [forward_min, forward_max]`,
/// `sideways ∈ [−sideways_max, sideways_max]`, appended to the learner's
/// observation (2 values) and resampled whenever the vehicle's horizontal
/// velocity is within `reached_tolerance_m_s` of it, or after
/// `max_hold_s` seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommandConfig {
    /// Smallest forward command (m/s). Default 1. In `[0, 50]`.
    pub forward_min_m_s: f64,
    /// Largest forward command (m/s). Default 2.5. In `[forward_min, 50]`.
    pub forward_max_m_s: f64,
    /// Largest sideways command magnitude (m/s). Default 1. In `[0, 50]`.
    pub sideways_max_m_s: f64,
    /// A command is reached when `|v_xy − command| <` this (m/s). Default
    /// 0.2. In `(0, 10]`.
    pub reached_tolerance_m_s: f64,
    /// A command is resampled after this long even if not reached (s).
    /// Default 5. In `(0, 1e4]`.
    pub max_hold_s: f64,
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            forward_min_m_s: 1.0,
            forward_max_m_s: 2.5,
            sideways_max_m_s: 1.0,
            reached_tolerance_m_s: 0.2,
            max_hold_s: 5.0,
        }
    }
}

impl CommandConfig {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "CommandConfig::forward_min_m_s",
            self.forward_min_m_s,
            |v| (0.0..=50.0).contains(&v),
            "a speed in [0, 50] m/s",
        )?;
        check_f64(
            "CommandConfig::forward_max_m_s",
            self.forward_max_m_s,
            |v| v >= self.forward_min_m_s && v <= 50.0,
            "a speed in [forward_min_m_s, 50] m/s",
        )?;
        check_f64(
            "CommandConfig::sideways_max_m_s",
            self.sideways_max_m_s,
            |v| (0.0..=50.0).contains(&v),
            "a speed in [0, 50] m/s",
        )?;
        check_f64(
            "CommandConfig::reached_tolerance_m_s",
            self.reached_tolerance_m_s,
            |v| v > 0.0 && v <= 10.0,
            "a tolerance in (0, 10] m/s",
        )?;
        check_f64(
            "CommandConfig::max_hold_s",
            self.max_hold_s,
            |v| v > 0.0 && v <= 1e4,
            "a duration in (0, 1e4] s",
        )
    }
}

/// Validates a world configuration, reporting a failure under `field`.
fn validate_world(world: &WorldConfig, field: &str) -> Result<(), AlgoError> {
    let checked = match world {
        WorldConfig::Forest(c) => c.validate(),
        WorldConfig::Canyon(c) => c.validate(),
        WorldConfig::Switching(c) => c.validate(),
    };
    checked.map_err(|e| AlgoError::rejected(field, e, "a valid WorldConfig"))
}

/// Default Adam-step budget of each refit ([`TrainConfig::step_budget`]):
/// 4000 minibatch steps (at most 100 epochs). Chosen on tuning seeds
/// against the former 100 full epochs per iteration: final MTTF and
/// training crashes within their 95 % intervals at a quarter of the wall
/// time (docs/RESULTS.md, docs/experiments/fit_schedule/).
pub const DEFAULT_FIT_STEP_BUDGET: usize = 4000;

/// The MPC teachers of the quadrotor tasks: 12 knots (0.36 s at dt = 0.03
/// s: with the default obstacle weight the MPC flies the forest without
/// crashes from 10 knots on, and each knot costs time), one warm-started
/// iLQG iteration per step, 30 after a (re)start, temperature `α = 5`.
pub fn quadrotor_teacher() -> TeacherConfig {
    TeacherConfig {
        horizon: 12,
        mpc: MpcConfig {
            solver: IlqgConfig {
                temperature: 5.0,
                ..IlqgConfig::default()
            },
            iterations_per_step: 1,
            first_step_iterations: 30,
            ..MpcConfig::default()
        },
        ..TeacherConfig::default()
    }
}

/// Everything about a training run except the method and the seed.
///
/// The defaults are the paper's forest (laser) experiment at full scale: 10
/// iterations of 2 minutes, 20 evaluation flights. [`TrainerConfig::quick`]
/// is a small setting for tests.
///
/// The seeds inside `world` (e.g. `ForestConfig::seed`), `policy`
/// (`MlpConfig::seed`) and `training` (`TrainConfig::seed`) are ignored: all
/// of them are derived from the run's seed (see [`Trainer`](crate::Trainer)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainerConfig {
    /// Training iterations `N`, in `1..=10000`. Default 10.
    pub iterations: usize,
    /// Simulated flight time per iteration (s), in `(0, 1e6]`. Default 120
    /// (the paper's 2 minutes).
    pub flight_time_s: f64,
    /// The world (its seed is replaced by derived ones).
    pub world: WorldConfig,
    /// What the learner observes.
    pub observation: ObservationKind,
    /// The MPC's task cost.
    pub cost: TaskCostConfig,
    /// The MPC teachers. Default [`quadrotor_teacher`].
    pub teacher: TeacherConfig,
    /// Control and observation noise.
    pub noise: NoiseConfig,
    /// If true (default, Algorithm 1), the executed action is a sample of
    /// the chosen Gaussian controller (`u ~ π`); if false its mean. Control
    /// noise is added in both cases.
    pub sample_actions: bool,
    /// The learner's architecture (seed ignored).
    pub policy: MlpConfig,
    /// The learner's training per iteration (seed ignored). Default: Adam
    /// with at most 100 epochs and [`DEFAULT_FIT_STEP_BUDGET`] steps.
    pub training: TrainConfig,
    /// Evaluation of the learned policies.
    pub evaluation: EvalConfig,
    /// Crash resets in training.
    pub reset: ResetConfig,
    /// Allowed flight region.
    pub envelope: FlightEnvelope,
    /// Optional user velocity commands appended to the observation.
    pub commands: Option<CommandConfig>,
    /// The vehicle.
    pub quadrotor: QuadrotorParams,
    /// Opt-in learning diagnostics (off by default; see
    /// [`DiagnosticsConfig`]).
    pub diagnostics: DiagnosticsConfig,
    /// A change of world and task partway through training (the paper's
    /// canyon-to-forest switching experiment); none by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch: Option<WorldSwitch>,
}

/// A change of world during training (Fig. 3c of the paper: "the vehicle
/// switches from the canyon to the forest halfway through training").
///
/// From iteration `at_iteration` on, the reset-free training flight goes on
/// in `world` with the task `cost` (the learner, its dataset and the
/// iteration count carry over; the vehicle starts a new flight at the new
/// world's start, its seed derived from the run's), and every later
/// iteration's policy is evaluated in that world, so each record evaluates
/// its policy in the world of its iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSwitch {
    /// First iteration flown and evaluated in the new world, in
    /// `1..=iterations − 1`.
    pub at_iteration: usize,
    /// The world from then on (its seed is replaced by a derived one).
    pub world: WorldConfig,
    /// The task from then on (e.g. [`TaskCostConfig::forest`]).
    pub cost: TaskCostConfig,
}

impl Default for TrainerConfig {
    fn default() -> Self {
        Self {
            iterations: 10,
            flight_time_s: 120.0,
            world: WorldConfig::Forest(ForestConfig::default()),
            observation: ObservationKind::Sensor(SensorConfig::Laser(LaserConfig {
                noise_sigma: 0.05,
                ..LaserConfig::default()
            })),
            cost: TaskCostConfig::forest(),
            teacher: quadrotor_teacher(),
            noise: NoiseConfig::default(),
            sample_actions: true,
            policy: MlpConfig::default(),
            training: TrainConfig {
                epochs: 100,
                step_budget: DEFAULT_FIT_STEP_BUDGET,
                ..TrainConfig::default()
            },
            evaluation: EvalConfig::default(),
            reset: ResetConfig::default(),
            envelope: FlightEnvelope::default(),
            commands: None,
            quadrotor: QuadrotorParams::default(),
            diagnostics: DiagnosticsConfig::default(),
            switch: None,
        }
    }
}

impl TrainerConfig {
    /// The settings of the generic training loop of this run (the fit's seed
    /// is derived from the run's by the trainer).
    pub fn loop_config(&self) -> LoopConfig<TrainConfig> {
        LoopConfig {
            iterations: self.iterations,
            flight_time_s: self.flight_time_s,
            teacher: self.teacher,
            sample_actions: self.sample_actions,
            control_noise: self.noise.control_rad_s,
            fit: self.training.clone(),
            diagnostics: self.diagnostics,
            evaluation: self.evaluation_protocol(),
        }
    }

    /// How this run's policies are evaluated: [`EvalConfig`]'s flights and
    /// cap, with the training's control noise if `evaluation.noise`.
    pub fn evaluation_protocol(&self) -> EvalProtocol {
        let e = &self.evaluation;
        EvalProtocol {
            flights: e.flights,
            max_flight_time_s: e.max_flight_time_s,
            control_noise: if e.noise {
                self.noise.control_rad_s
            } else {
                0.0
            },
        }
    }

    /// The configuration in force at `iteration`: this one, or, from a
    /// [`WorldSwitch`]'s iteration on, with its world and task.
    pub fn for_iteration(&self, iteration: usize) -> std::borrow::Cow<'_, TrainerConfig> {
        match &self.switch {
            Some(s) if iteration >= s.at_iteration => std::borrow::Cow::Owned(TrainerConfig {
                world: s.world,
                cost: s.cost,
                ..self.clone()
            }),
            _ => std::borrow::Cow::Borrowed(self),
        }
    }

    /// The forest with the laser (the default).
    pub fn forest_laser() -> Self {
        Self::default()
    }

    /// The forest with the 5 × 20 camera (intensity noise σ = 0.01).
    pub fn forest_camera() -> Self {
        Self {
            observation: ObservationKind::Sensor(SensorConfig::Camera(CameraConfig {
                noise_sigma: 0.01,
                ..CameraConfig::default()
            })),
            ..Self::default()
        }
    }

    /// A small, fast setting for tests: 4 iterations of 30 s, 8 evaluation
    /// flights capped at 15 s (a few seconds of computation per method and
    /// seed).
    pub fn quick() -> Self {
        Self {
            iterations: 4,
            flight_time_s: 30.0,
            evaluation: EvalConfig {
                flights: 8,
                max_flight_time_s: 15.0,
                ..EvalConfig::default()
            },
            ..Self::default()
        }
    }

    /// Checks every field, naming the first invalid one with its range.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("TrainerConfig::iterations", self.iterations, 1, 10_000)?;
        check_f64(
            "TrainerConfig::flight_time_s",
            self.flight_time_s,
            |v| v > 0.0 && v <= 1e6,
            "a duration in (0, 1e6] s",
        )?;
        validate_world(&self.world, "TrainerConfig::world")?;
        match &self.observation {
            ObservationKind::Sensor(s) => {
                s.build().map_err(|e| {
                    AlgoError::rejected("TrainerConfig::observation", e, "a valid SensorConfig")
                })?;
            }
            ObservationKind::FullState(m) => m.validate()?,
        }
        self.cost.validate()?;
        self.teacher.validate()?;
        self.noise.validate()?;
        self.policy
            .validate()
            .map_err(|e| AlgoError::rejected("TrainerConfig::policy", e, "a valid MlpConfig"))?;
        self.training.validate().map_err(|e| {
            AlgoError::rejected("TrainerConfig::training", e, "a valid TrainConfig")
        })?;
        self.evaluation.validate()?;
        self.reset.validate()?;
        self.envelope.validate()?;
        self.diagnostics.validate()?;
        if let Some(s) = &self.switch {
            check_usize(
                "WorldSwitch::at_iteration",
                s.at_iteration,
                1,
                self.iterations.saturating_sub(1).max(1),
            )?;
            validate_world(&s.world, "WorldSwitch::world")?;
            s.cost.validate()?;
        }
        if let Some(c) = &self.commands {
            c.validate()?;
        }
        self.quadrotor.validate().map_err(|e| {
            AlgoError::rejected("TrainerConfig::quadrotor", e, "valid QuadrotorParams")
        })?;
        if self.envelope.max_height_m <= self.cost.target_height_m {
            return Err(AlgoError::config(
                "FlightEnvelope::max_height_m",
                self.envelope.max_height_m,
                format!(
                    "a height above TaskCostConfig::target_height_m = {} m",
                    self.cost.target_height_m
                ),
            ));
        }
        Ok(())
    }
}
