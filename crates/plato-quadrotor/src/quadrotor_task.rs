//! The paper's quadrotor tasks (forest, canyon, switching; laser, camera,
//! full state; optional velocity commands) as one implementation of
//! [`Task`].

use nalgebra::{DMatrix, Vector3};
use plato_algos::{
    AlgoError, EpisodicTask, EvaluationFlights, Failure, Stream, Task, TaskRng, derive_seed,
};
use plato_dynamics::quadrotor::{self, State};
use plato_dynamics::{Dynamics, Quadrotor};
use plato_world::{ProprioceptiveNoise, Scene};

use crate::config::{ObservationKind, TrainerConfig};
use crate::cost::TaskCost;
use crate::flight::{CommandState, Control, SendScene, build_world, failure, safe_state_near};
use crate::observation::QuadrotorObservation;

/// The quadrotor in one of the paper's worlds, as a [`Task`]: the
/// 13-state [`Quadrotor`], the task cost [`TaskCost`] (its target velocity
/// from the track or the user command), the observation of
/// [`TrainerConfig::observation`], the failure test (collision, ground,
/// flight envelope, non-finite state) and the respawn `reset.advance_m`
/// further along the track, level, at cruise speed.
///
/// Worlds are seeded from the run's seed: the training flight's world from
/// stream [`Stream::WORLD`] (index 1 after a [`WorldSwitch`](crate::WorldSwitch)),
/// each MPC-GPS condition's from [`Stream::CONDITION_WORLD`], each
/// evaluation flight's from [`Stream::EVAL_WORLD`].
pub struct QuadrotorTask {
    /// The run's configuration.
    config: TrainerConfig,
    /// The configuration in force (differs from `config` after a switch).
    active: TrainerConfig,
    seed: u64,
    quad: Quadrotor,
    observation: QuadrotorObservation,
    scene: SendScene,
    command: Option<CommandState>,
    hover: Control,
}

impl std::fmt::Debug for QuadrotorTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QuadrotorTask")
            .field("seed", &self.seed)
            .field("world", &self.active.world)
            .finish_non_exhaustive()
    }
}

/// The observation kind with the sensor's own noise switched off.
pub(crate) fn noiseless(kind: &ObservationKind) -> ObservationKind {
    use plato_world::SensorConfig;
    match *kind {
        ObservationKind::Sensor(SensorConfig::Laser(mut c)) => {
            c.noise_sigma = 0.0;
            ObservationKind::Sensor(SensorConfig::Laser(c))
        }
        ObservationKind::Sensor(SensorConfig::Camera(mut c)) => {
            c.noise_sigma = 0.0;
            ObservationKind::Sensor(SensorConfig::Camera(c))
        }
        other => other,
    }
}

/// Seeds (world, noise) of evaluation flight `k` at `iteration`.
fn eval_seeds(config: &TrainerConfig, seed: u64, iteration: usize, k: usize) -> (u64, u64) {
    let it = if config.evaluation.common_flights {
        0
    } else {
        iteration as u64 + 1
    };
    (
        derive_seed(seed, Stream::EVAL_WORLD, it, k as u64),
        derive_seed(seed, Stream::EVAL_NOISE, it, k as u64),
    )
}

impl QuadrotorTask {
    /// The training task of a run: `config`'s world seeded from `seed`
    /// (stream `World`), the observation with its configured noise.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the first invalid field.
    pub fn new(config: TrainerConfig, seed: u64) -> Result<Self, AlgoError> {
        config.validate()?;
        let observation = QuadrotorObservation::new(
            &config.observation,
            command_dim(&config),
            config.noise.proprioceptive,
        )?;
        let scene = build_world(
            &config.world,
            derive_seed(seed, Stream::WORLD, 0, 0),
            sensor_range_m(&config),
        )?;
        Self::assemble(config.clone(), config, seed, observation, scene)
    }

    /// The task of evaluation flight `flight` after iteration `iteration`
    /// of the run `(config, seed)` (the configuration of that iteration, a
    /// fresh world section from stream `EvalWorld`; the sensor's own and
    /// the proprioceptive noise off unless `evaluation.noise`), and the
    /// seed of the flight's noise stream.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the first invalid field.
    pub fn evaluation(
        config: &TrainerConfig,
        seed: u64,
        iteration: usize,
        flight: usize,
    ) -> Result<(Self, u64), AlgoError> {
        config.validate()?;
        Self::evaluation_of_valid(config, seed, iteration, flight)
    }

    /// The observation length of `config`'s learner.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] for an invalid observation.
    pub(crate) fn observation_dim_of(config: &TrainerConfig) -> Result<usize, AlgoError> {
        let o = QuadrotorObservation::new(
            &config.observation,
            command_dim(config),
            config.noise.proprioceptive,
        )?;
        Ok(o.dim())
    }

    pub(crate) fn evaluation_of_valid(
        config: &TrainerConfig,
        seed: u64,
        iteration: usize,
        flight: usize,
    ) -> Result<(Self, u64), AlgoError> {
        let config = config.for_iteration(iteration).into_owned();
        let observation = if config.evaluation.noise {
            QuadrotorObservation::new(
                &config.observation,
                command_dim(&config),
                config.noise.proprioceptive,
            )?
        } else {
            QuadrotorObservation::new(
                &noiseless(&config.observation),
                command_dim(&config),
                ProprioceptiveNoise::default(),
            )?
        };
        let (world_seed, noise_seed) = eval_seeds(&config, seed, iteration, flight);
        let scene = build_world(&config.world, world_seed, sensor_range_m(&config))?;
        let task = Self::assemble(config.clone(), config, seed, observation, scene)?;
        Ok((task, noise_seed))
    }

    fn assemble(
        config: TrainerConfig,
        active: TrainerConfig,
        seed: u64,
        observation: QuadrotorObservation,
        scene: SendScene,
    ) -> Result<Self, AlgoError> {
        let quad = Quadrotor::new(config.quadrotor)
            .map_err(|e| AlgoError::rejected("TrainerConfig::quadrotor", e, "valid parameters"))?;
        let hover = quad.hover_control();
        Ok(QuadrotorTask {
            config,
            active,
            seed,
            quad,
            observation,
            scene,
            command: None,
            hover,
        })
    }

    /// The run's configuration.
    pub fn config(&self) -> &TrainerConfig {
        &self.config
    }

    /// The configuration in force at the current iteration (the run's, or
    /// after a [`WorldSwitch`](crate::WorldSwitch) its world and cost).
    pub fn active_config(&self) -> &TrainerConfig {
        &self.active
    }

    /// The current world.
    pub fn scene(&self) -> &dyn Scene {
        self.scene.as_ref()
    }

    /// The current world, by value.
    pub fn into_scene(self) -> Box<dyn Scene + Send + Sync> {
        self.scene
    }

    /// The current user velocity command `(forward, sideways)` in m/s, if
    /// commands are configured.
    pub fn command(&self) -> Option<[f64; 2]> {
        self.command.map(|c| [c.value.x, c.value.y])
    }
}

/// The range of the configured sensor (m; 0 for the full-state
/// observation, whose map reads the obstacle list, not rays).
fn sensor_range_m(config: &TrainerConfig) -> f64 {
    use plato_world::SensorConfig;
    match &config.observation {
        ObservationKind::Sensor(SensorConfig::Laser(c)) => c.range,
        ObservationKind::Sensor(SensorConfig::Camera(c)) => c.range,
        ObservationKind::FullState(_) => 0.0,
    }
}

/// Number of command values appended to the observation.
fn command_dim(config: &TrainerConfig) -> usize {
    if config.commands.is_some() { 2 } else { 0 }
}

impl Task<13, 12, 4> for QuadrotorTask {
    type Dynamics = Quadrotor;
    type StepCost<'a> = TaskCost<'a>;

    fn dynamics(&self) -> &Quadrotor {
        &self.quad
    }

    fn observation_dim(&self) -> usize {
        self.observation.dim()
    }

    fn start(&mut self, rng: &mut TaskRng) -> Result<State, AlgoError> {
        self.command = self.active.commands.map(|c| CommandState::sample(&c, rng));
        let x = safe_state_near(
            self.scene.as_ref(),
            0.0,
            &self.active,
            self.command.as_ref().map(|c| &c.value),
        )?;
        self.scene.advance(&quadrotor::position(&x));
        Ok(x)
    }

    fn prepare(&mut self, x: &State) {
        self.scene.advance(&quadrotor::position(x));
    }

    fn cost(&self, x: &State) -> TaskCost<'_> {
        let scene = self.scene.as_ref();
        let target = match &self.command {
            Some(c) => Vector3::new(c.value.x, c.value.y, 0.0),
            None => self
                .active
                .cost
                .target_velocity(scene, &quadrotor::position(x)),
        };
        TaskCost::from_valid(scene, self.active.cost, self.hover, target)
    }

    fn observe(&self, x: &State, rng: &mut TaskRng, out: &mut [f64]) -> Result<(), AlgoError> {
        let command = self.command();
        let command: &[f64] = match &command {
            Some(c) => c,
            None => &[],
        };
        self.observation
            .build(self.scene.as_ref(), x, command, rng, out)
    }

    fn failure(&self, x: &State) -> Option<Failure> {
        failure(self.scene.as_ref(), x, &self.active)
    }

    fn respawn(&mut self, last: &State, _rng: &mut TaskRng) -> Result<State, AlgoError> {
        let p = quadrotor::position(last);
        let from = if p.x.is_finite() { p.x } else { 0.0 };
        let command = self.command.map(|c| c.value);
        let x = safe_state_near(
            self.scene.as_ref(),
            from + self.active.reset.advance_m,
            &self.active,
            command.as_ref(),
        )?;
        self.scene.advance(&quadrotor::position(&x));
        Ok(x)
    }

    fn after_step(&mut self, x: &State, rng: &mut TaskRng) {
        if let (Some(c), Some(cc)) = (self.command.as_mut(), self.active.commands.as_ref()) {
            c.update(cc, &quadrotor::velocity(x), self.quad.dt(), rng);
        }
    }

    /// Enters the world of a [`WorldSwitch`](crate::WorldSwitch) at its
    /// iteration (seeded from the run's seed, stream `World`, index 1).
    fn enter_iteration(&mut self, iteration: usize) -> Result<bool, AlgoError> {
        let Some(switch) = self.config.switch else {
            return Ok(false);
        };
        if iteration < switch.at_iteration || self.active.world == switch.world {
            return Ok(false);
        }
        self.active = self.config.for_iteration(iteration).into_owned();
        let world = derive_seed(self.seed, Stream::WORLD, 1, 0);
        self.scene = build_world(&self.active.world, world, sensor_range_m(&self.active))?;
        Ok(true)
    }

    fn progress_m(&self, x: &State) -> f64 {
        quadrotor::position(x).x
    }

    fn as_episodic(&mut self) -> Option<&mut dyn EpisodicTask<13, 12, 4>> {
        Some(self)
    }
}

impl EvaluationFlights<13, 12, 4> for QuadrotorTask {
    fn evaluation_flight(&self, iteration: usize, flight: usize) -> Result<(Self, u64), AlgoError> {
        Self::evaluation_of_valid(&self.config, self.seed, iteration, flight)
    }
}

/// MPC-GPS's fixed start conditions: condition `c` is a fixed world seeded
/// from stream [`Stream::CONDITION_WORLD`]; every episode starts at its
/// track's start. The proprioceptive part of the observation is its
/// orientation and velocities.
impl EpisodicTask<13, 12, 4> for QuadrotorTask {
    fn enter_condition(&mut self, condition: usize) -> Result<(), AlgoError> {
        let seed = derive_seed(self.seed, Stream::CONDITION_WORLD, condition as u64, 0);
        self.scene = build_world(&self.active.world, seed, sensor_range_m(&self.active))?;
        Ok(())
    }

    fn proprioceptive_dim(&self) -> usize {
        self.observation.proprioceptive_dim()
    }

    fn proprioceptive_jacobian(&self, x: &State, out: &mut DMatrix<f64>) {
        let j = self.observation.state_jacobian(x);
        let rows = self.proprioceptive_dim().min(13).min(out.nrows());
        for r in 0..rows {
            for c in 0..out.ncols().min(12) {
                out[(r, c)] = j[(r, c)];
            }
        }
    }
}
