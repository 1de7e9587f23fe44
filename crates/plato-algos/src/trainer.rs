//! The quadrotor trainer: [`TaskTrainer`] on [`QuadrotorTask`] with the
//! Gaussian MLP learner, built from one [`TrainerConfig`].

use plato_policy::GaussianMlp;

use crate::config::TrainerConfig;
use crate::error::AlgoError;
use crate::method::Method;
use crate::quadrotor_task::QuadrotorTask;
use crate::record::IterationRecord;
use crate::seeds::{Stream, derive};
use crate::task::Task;
use crate::task_trainer::{LoopConfig, TaskTrainer};

/// PLATO and its baselines for the paper's quadrotor tasks: the generic
/// [`TaskTrainer`] with [`QuadrotorTask`], the Gaussian MLP learner and a
/// [`Method`], trained on one continuous, reset-free flight (Algorithm 1 of
/// the paper), or episodically for MPC-GPS.
///
/// # Algorithm 1
///
/// ```text
/// D ← ∅; π_θ ← untrained network
/// for i = 0 … N−1:                              (iteration: flight_time_s of flight)
///     for t = 0 … T−1:                          (control steps of dt = 0.03 s)
///         o_t ← observation of x_t (noisy)
///         solve the controllers the method needs at x_t:
///             π*  = MPC(J)                      (no prior)
///             π_λ = MPC(J + λ KL(π ‖ π_θ(·|o_t)))  (ActionPrior on the first control)
///         u_t ← sample of the executed controller (method table) + control noise, clamped
///         D ← D ∪ {(o_t, μ_label(x_t), Σ_label⁻¹)}
///         x_{t+1} ← f(x_t, u_t)
///         on failure (collision, ground, envelope, non-finite): count a crash and put the
///         vehicle back at a safe cruise state reset.advance_m further along the track
///     π_θ ← fit(π_θ, D)                         (warm-started; covariance = mean precision⁻¹)
///     evaluate π_θ (EvalConfig) → IterationRecord i
/// ```
///
/// The flight continues across iterations (the vehicle's state is kept; only
/// the network training happens "between" steps). The MPC warm starts are
/// kept across steps and iterations and dropped at every crash reset.
///
/// # Details
///
/// * The world is streamed: [`Scene::advance`](plato_world::Track::advance) is called with the vehicle's
///   position before every step.
/// * Executed action: `u = μ + L z + σ_u n` (`L Lᵀ = Σ` of the executed
///   controller, `z, n ~ N(0, I)`), clamped into the motor box; with
///   `sample_actions = false` the `L z` term is dropped. Both `z` and `n` are
///   drawn at every step whatever the method, so all methods consume the
///   action stream identically (DAgger's mixture draws use their own
///   stream).
/// * Labels: `(o_t, μ, Σ⁻¹)` of the label controller. A step whose label
///   MPC fell back to the nominal control ([`Recovery::Nominal`](plato_ilqg::Recovery::Nominal)) or whose
///   covariance is not positive definite is not labelled.
/// * The learner is queried only when needed (DAgger variants every step,
///   PLATO when `λ > 0` and the learner has been fitted); querying does not
///   consume randomness. Before the first fit the learner is treated as
///   uninformative (no KL terms), so iteration 0 of every method collects
///   supervised data with `π*`.
/// * `π_λ` ([`AdaptiveSolve`](crate::AdaptiveSolve)): by default a second MPC with the learner as
///   an action prior on the first control (its own warm start); with
///   `label_from_teacher_plan` (default), PLATO's `π*` is then solved by a
///   separate iLQG from that teacher's plan of the same step
///   (`label_iterations` iterations); if that solve fails, the expert MPC
///   (own warm start, recovery ladder) is used and the failure counted.
///   With [`AdaptiveSolve::FirstKnot`](crate::AdaptiveSolve::FirstKnot), `π*` is solved by the expert MPC and
///   `π_λ` follows in closed form from its first-knot controller (one solve
///   per step; exact in iLQG's local quadratic model because the KL term
///   touches the first control only).
/// * MPC-GPS ([`Method::MpcGps`]): each iteration runs one episode per
///   condition `c` (a world seeded from `(seed, c)`, a fixed start state at
///   x = 0), each `flight_time_s / conditions` long, ending early at a
///   crash. At episode step `t` the MPC minimises
///   `J + λ Σ_k KL(π_k ‖ π̄_{t+k})` over the whole horizon, where
///   `π̄_s(u|x) = N(μ_θ(ō_s) + K_s (x ⊖ x̄_s), Σ_θ)` is the current learner
///   linearised around the previous iteration's rollout `(x̄_s, ō_s)` of the
///   same condition: `K_s = ∂μ_θ/∂o · ∂o/∂x` through the state-determined
///   part of the observation (orientation, velocities), the sensor part held
///   at its recorded value. That MPC's controller is both executed and the
///   label. Simplifications relative to Zhang et al. (2016): fixed `λ` (no
///   dual-variable adaptation), one rollout per condition per iteration, the
///   learner linearised analytically instead of fitted to samples, and the
///   sensor's dependence on the state ignored in `K_s`.
pub type Trainer = TaskTrainer<QuadrotorTask, GaussianMlp<4>, Method, 13, 12, 4>;

impl TaskTrainer<QuadrotorTask, GaussianMlp<4>, Method, 13, 12, 4> {
    /// A trainer for `method` with `config`, every random stream derived
    /// from `seed` (world, network initialisation, minibatch shuffling,
    /// action and observation noise, mixture draws, commands, evaluation).
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the first invalid field, or
    /// [`AlgoError::NoFreePosition`] if the world has no start position.
    pub fn new(config: TrainerConfig, method: Method, seed: u64) -> Result<Self, AlgoError> {
        config.validate()?;
        method.validate()?;
        let mut mlp = config.policy.clone();
        mlp.seed = derive(seed, Stream::NetworkInit, 0, 0);
        let loop_config = LoopConfig {
            iterations: config.iterations,
            flight_time_s: config.flight_time_s,
            teacher: config.teacher,
            sample_actions: config.sample_actions,
            control_noise: config.noise.control_rad_s,
            fit: config.training.clone(),
            diagnostics: config.diagnostics,
        };
        let task = QuadrotorTask::new(config, seed)?;
        let policy = GaussianMlp::new(task.observation_dim(), mlp)
            .map_err(|e| AlgoError::rejected("TrainerConfig::policy", e, "a valid MlpConfig"))?;
        TaskTrainer::with_task(task, policy, method, loop_config, seed)
    }

    /// The run's configuration.
    pub fn config(&self) -> &TrainerConfig {
        self.task().config()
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
