//! The quadrotor trainer: plato-algos' [`TaskTrainer`] on [`QuadrotorTask`]
//! with the Gaussian MLP learner and a [`Method`], built from one
//! [`TrainerConfig`].

use plato_algos::{
    AlgoError, IterationRecord, Method, MethodUnit, StepObserver, Stream, TaskTrainer, derive_seed,
};
use plato_dynamics::quadrotor::State;
use plato_policy::{Dataset, GaussianMlp};

use crate::config::TrainerConfig;
use crate::quadrotor_task::QuadrotorTask;

/// The generic trainer this crate instantiates.
pub type QuadrotorTaskTrainer =
    TaskTrainer<QuadrotorTask, GaussianMlp<4>, MethodUnit<4>, 13, 12, 4>;

/// PLATO and its baselines on the paper's quadrotor tasks: the generic
/// [`TaskTrainer`] (see it for Algorithm 1 and the details of every method)
/// with [`QuadrotorTask`], the Gaussian MLP learner and a [`Method`],
/// trained on one continuous, reset-free flight, or episodically for
/// MPC-GPS.
///
/// The world is streamed around the vehicle before every step; after a
/// failure (collision, ground, flight envelope, non-finite state) the
/// vehicle restarts at a safe cruise state `reset.advance_m` further along
/// the track. Every random stream is derived from the run's seed (world,
/// network initialisation, minibatch shuffling, action and observation
/// noise, mixture draws, commands, evaluation).
///
/// The methods below are those of [`TaskTrainer`], compiled once here for
/// the quadrotor; [`inner`](Trainer::inner) reaches the rest.
#[derive(Debug)]
pub struct Trainer {
    inner: QuadrotorTaskTrainer,
    method: Method,
}

impl Trainer {
    /// A trainer for `method` with `config` from `seed`.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the first invalid field, or the
    /// world's error if it has no start position.
    pub fn new(config: TrainerConfig, method: Method, seed: u64) -> Result<Self, AlgoError> {
        config.validate()?;
        method.validate()?;
        let mut mlp = config.policy.clone();
        mlp.seed = derive_seed(seed, Stream::NETWORK_INIT, 0, 0);
        let loop_config = config.loop_config();
        let task = QuadrotorTask::new(config, seed)?;
        let observation_dim = plato_algos::Task::observation_dim(&task);
        let policy = GaussianMlp::new(observation_dim, mlp)
            .map_err(|e| AlgoError::rejected("TrainerConfig::policy", e, "a valid MlpConfig"))?;
        let inner = TaskTrainer::new(task, policy, method.unit(), loop_config, seed)?;
        Ok(Trainer { inner, method })
    }

    /// The run's configuration.
    pub fn config(&self) -> &TrainerConfig {
        self.inner.task().config()
    }

    /// The generic trainer.
    pub fn inner(&self) -> &QuadrotorTaskTrainer {
        &self.inner
    }

    /// The generic trainer, mutably.
    pub fn inner_mut(&mut self) -> &mut QuadrotorTaskTrainer {
        &mut self.inner
    }

    /// The method.
    pub fn method(&self) -> &Method {
        &self.method
    }

    /// The task.
    pub fn task(&self) -> &QuadrotorTask {
        self.inner.task()
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.inner.seed()
    }

    /// Index of the next iteration to run.
    pub fn iteration(&self) -> usize {
        self.inner.iteration()
    }

    /// The learner `π_θ`.
    pub fn policy(&self) -> &GaussianMlp<4> {
        self.inner.policy()
    }

    /// The aggregated dataset `D`.
    pub fn dataset(&self) -> &Dataset<4> {
        self.inner.dataset()
    }

    /// Current true state of the training flight (`None` for MPC-GPS
    /// between episodes).
    pub fn state(&self) -> Option<&State> {
        self.inner.state()
    }

    /// Control steps of one iteration.
    pub fn steps_per_iteration(&self) -> usize {
        self.inner.steps_per_iteration()
    }

    /// [`TaskTrainer::step`].
    ///
    /// # Errors
    /// As [`TaskTrainer::step`].
    pub fn step(&mut self, observer: &mut dyn StepObserver<13, 4>) -> Result<bool, AlgoError> {
        self.inner.step(observer)
    }

    /// [`TaskTrainer::run_iteration`].
    ///
    /// # Errors
    /// As [`TaskTrainer::run_iteration`].
    pub fn run_iteration(
        &mut self,
        observer: &mut dyn StepObserver<13, 4>,
    ) -> Result<IterationRecord, AlgoError> {
        self.inner.run_iteration(observer)
    }

    /// [`TaskTrainer::run`].
    ///
    /// # Errors
    /// As [`TaskTrainer::run_iteration`].
    pub fn run(
        &mut self,
        observer: &mut dyn StepObserver<13, 4>,
    ) -> Result<Vec<IterationRecord>, AlgoError> {
        self.inner.run(observer)
    }
}

/// Trains `method` with `config` from `seed` and returns one record per
/// iteration (shorthand for [`Trainer::new`] + [`Trainer::run`]).
///
/// # Errors
/// As [`Trainer::new`] and [`Trainer::run_iteration`].
pub fn train(
    config: TrainerConfig,
    method: Method,
    seed: u64,
) -> Result<Vec<IterationRecord>, AlgoError> {
    Trainer::new(config, method, seed)?.run(&mut ())
}
