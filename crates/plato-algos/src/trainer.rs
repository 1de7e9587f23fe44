//! The training loop (Algorithm 1, reset-free) and MPC-GPS's episodic loop.

mod episodes;
mod step;

use episodes::{Condition, Offset, Rollout};

use std::time::Instant;

use nalgebra::Vector3;
use plato_dynamics::quadrotor::{self, State};
use plato_dynamics::{Dynamics, Quadrotor};
use plato_ilqg::{Ilqg, IlqgConfig, KlPrior, LinearGaussianPrior, Mpc, Recovery, gaussian_kl};
use plato_policy::{Dataset, GaussianMlp, Policy, TrainConfig};
use plato_world::Scene;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{AdaptiveSolve, TrainerConfig};
use crate::cost::TaskCost;
use crate::diagnostics::DiagnosticsState;
use crate::error::AlgoError;
use crate::evaluation::evaluate_policy;
use crate::flight::{
    CommandState, Control, Failure, SendScene, build_world, failure, normal4, safe_state_near,
};
use crate::lambda::RiseSignal;
use crate::method::{ActionSource, Method};
use crate::observation::Observer;
use crate::observer::{StepInfo, StepObserver};
use crate::record::IterationRecord;
use crate::seeds::{Stream, derive};
use crate::teacher::{
    Gauss, QuadMpc, adaptive_first_knot, adaptive_step, label_accepted, precision_of, sample,
};

/// Per-iteration counters.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    steps: usize,
    crashes: usize,
    envelope_exits: usize,
    learner_steps: usize,
    cost_sum: f64,
    kl_sum: f64,
    kl_count: usize,
    lambda_sum: f64,
    lambda_count: usize,
    failures: usize,
    /// PLATO label solves from the teacher's plan that were not accepted
    /// (no progress, not converged, or failed) and fell back to a cold
    /// expert solve.
    label_fallbacks: usize,
    /// Seconds in the teacher's (adaptive / augmented) MPC solves.
    teacher_s: f64,
    /// Seconds in the label solves.
    label_s: f64,
}

/// Runs `f` and adds its wall-clock duration to `acc` (seconds).
fn timed<T>(acc: &mut f64, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    *acc += t0.elapsed().as_secs_f64();
    out
}

/// The training flight (reset-free) or the current episode (MPC-GPS).
struct Flight {
    scene: SendScene,
    x: State,
    command: Option<CommandState>,
}

/// PLATO and its baselines, trained on one continuous, reset-free flight
/// (Algorithm 1 of the paper), or episodically for MPC-GPS.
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
///   MPC fell back to the nominal control ([`Recovery::Nominal`]) or whose
///   covariance is not positive definite is not labelled.
/// * The learner is queried only when needed (DAgger variants every step,
///   PLATO when `λ > 0` and the learner has been fitted); querying does not
///   consume randomness. Before the first fit the learner is treated as
///   uninformative (no KL terms), so iteration 0 of every method collects
///   supervised data with `π*`.
/// * `π_λ` ([`AdaptiveSolve`]): by default a second MPC with the learner as
///   an action prior on the first control (its own warm start); with
///   `label_from_teacher_plan` (default), PLATO's `π*` is then solved by a
///   separate iLQG from that teacher's plan of the same step
///   (`label_iterations` iterations); if that solve fails, the expert MPC
///   (own warm start, recovery ladder) is used and the failure counted.
///   With [`AdaptiveSolve::FirstKnot`], `π*` is solved by the expert MPC and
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
pub struct Trainer {
    config: TrainerConfig,
    /// The configuration of the current iteration (differs from `config`
    /// after a [`WorldSwitch`](crate::WorldSwitch)).
    active: TrainerConfig,
    method: Method,
    seed: u64,
    quad: Quadrotor,
    observer: Observer,
    policy: GaussianMlp<4>,
    dataset: Dataset<4>,
    fits: usize,
    iteration: usize,
    flight: Option<Flight>,
    expert: QuadMpc,
    teacher: QuadMpc,
    label_solver: Ilqg<13, 12, 4>,
    label_failures: usize,
    diagnostics: Option<DiagnosticsState>,
    /// PLATO's current KL weight (adapted online if configured).
    lambda_now: f64,
    /// Mean task cost per step of iteration 0's flight (the reference of
    /// [`RiseSignal::Executed`]).
    reference_cost: Option<f64>,
    rng_action: ChaCha8Rng,
    rng_obs: ChaCha8Rng,
    rng_mix: ChaCha8Rng,
    rng_cmd: ChaCha8Rng,
    obs: Vec<f64>,
    conditions: Vec<Condition>,
    hover: Control,
    last_loss: f64,
    /// Bookkeeping of the iteration in progress.
    current: Option<InProgress>,
}

/// The iteration in progress (steps taken so far through [`Trainer::step`]).
#[derive(Debug, Clone, Copy)]
struct InProgress {
    started: Instant,
    steps: usize,
    failures_before: usize,
    tally: Tally,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("method", &self.method)
            .field("seed", &self.seed)
            .field("iteration", &self.iteration)
            .field("dataset_size", &self.dataset.len())
            .finish_non_exhaustive()
    }
}

impl Trainer {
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
        let quad = Quadrotor::new(config.quadrotor)
            .map_err(|e| AlgoError::config("TrainerConfig::quadrotor", e, "valid parameters"))?;
        let command_dim = if config.commands.is_some() { 2 } else { 0 };
        let observer = Observer::new(
            &config.observation,
            command_dim,
            config.noise.proprioceptive,
        )?;
        let dim = observer.dim();
        let mut mlp = config.policy.clone();
        mlp.seed = derive(seed, Stream::NetworkInit, 0, 0);
        let policy = GaussianMlp::new(dim, mlp)
            .map_err(|e| AlgoError::config("TrainerConfig::policy", e, "a valid MlpConfig"))?;
        let dataset = Dataset::new(dim).map_err(|e| AlgoError::component("plato-policy", e))?;
        let t = &config.teacher;
        let mk_mpc = || {
            Mpc::new(t.horizon, t.mpc)
                .map_err(|e| AlgoError::config("TeacherConfig::mpc", e, "a valid MpcConfig"))
        };
        let label_config = IlqgConfig {
            max_iterations: t.label_iterations,
            ..t.mpc.solver
        };
        let label_solver = Ilqg::new(t.horizon, label_config)
            .map_err(|e| AlgoError::config("TeacherConfig::mpc", e, "a valid IlqgConfig"))?;
        let conditions = match method {
            Method::MpcGps { conditions, .. } | Method::PlatoEpisodic { conditions, .. } => (0
                ..conditions)
                .map(|c| Condition {
                    world_seed: derive(seed, Stream::GpsWorld, c as u64, 0),
                    previous: Rollout::default(),
                })
                .collect(),
            _ => Vec::new(),
        };
        let hover = quad.hover_control();
        let mut trainer = Trainer {
            expert: mk_mpc()?,
            teacher: mk_mpc()?,
            label_solver,
            label_failures: 0,
            lambda_now: method.lambda(),
            reference_cost: None,
            diagnostics: if config.diagnostics.enabled() {
                Some(DiagnosticsState::new(config.diagnostics, t.horizon, t.mpc)?)
            } else {
                None
            },
            quad,
            observer,
            policy,
            dataset,
            fits: 0,
            iteration: 0,
            flight: None,
            rng_action: ChaCha8Rng::seed_from_u64(derive(seed, Stream::Action, 0, 0)),
            rng_obs: ChaCha8Rng::seed_from_u64(derive(seed, Stream::ObservationNoise, 0, 0)),
            rng_mix: ChaCha8Rng::seed_from_u64(derive(seed, Stream::Mixture, 0, 0)),
            rng_cmd: ChaCha8Rng::seed_from_u64(derive(seed, Stream::Command, 0, 0)),
            obs: vec![0.0; dim],
            conditions,
            hover,
            last_loss: 0.0,
            current: None,
            active: config.clone(),
            config,
            method,
            seed,
        };
        if !method.is_episodic() {
            let scene = build_world(&trainer.config.world, derive(seed, Stream::World, 0, 0))?;
            trainer.flight = Some(trainer.new_flight(scene)?);
        }
        Ok(trainer)
    }

    /// Starts a flight in `scene` at the track's start.
    fn new_flight(&mut self, mut scene: SendScene) -> Result<Flight, AlgoError> {
        let command = self
            .config
            .commands
            .map(|c| CommandState::sample(&c, &mut self.rng_cmd));
        let x = safe_state_near(
            scene.as_ref(),
            0.0,
            &self.active,
            command.as_ref().map(|c| &c.value),
        )?;
        scene.advance(&quadrotor::position(&x));
        self.expert.reset();
        self.teacher.reset();
        Ok(Flight { scene, x, command })
    }

    /// The configuration.
    pub fn config(&self) -> &TrainerConfig {
        &self.config
    }

    /// The method.
    pub fn method(&self) -> &Method {
        &self.method
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Index of the next iteration to run (iterations done so far).
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// The learner `π_θ`.
    pub fn policy(&self) -> &GaussianMlp<4> {
        &self.policy
    }

    /// The aggregated dataset `D`.
    pub fn dataset(&self) -> &Dataset<4> {
        &self.dataset
    }

    /// Current true state of the training flight (`None` for MPC-GPS
    /// between episodes).
    pub fn state(&self) -> Option<&State> {
        self.flight.as_ref().map(|f| &f.x)
    }

    /// Observation length of the learner.
    pub fn observation_dim(&self) -> usize {
        self.obs.len()
    }

    /// Runs all remaining iterations and returns their records.
    ///
    /// # Errors
    /// As [`run_iteration`](Self::run_iteration).
    pub fn run(
        &mut self,
        observer: &mut dyn StepObserver,
    ) -> Result<Vec<IterationRecord>, AlgoError> {
        let mut out = Vec::with_capacity(self.config.iterations.saturating_sub(self.iteration));
        while self.iteration < self.config.iterations {
            out.push(self.run_iteration(observer)?);
        }
        Ok(out)
    }

    /// Control steps of one iteration (`flight_time_s / dt`, rounded).
    pub fn steps_per_iteration(&self) -> usize {
        self.steps_per(self.config.flight_time_s)
    }

    /// Enters the world of iteration `i` (a [`WorldSwitch`](crate::WorldSwitch)
    /// starts a new flight in its world, seeded from the run's seed).
    fn enter_world(&mut self, i: usize) -> Result<(), AlgoError> {
        let Some(switch) = self.config.switch else {
            return Ok(());
        };
        if i < switch.at_iteration || self.active.world == switch.world {
            return Ok(());
        }
        self.active = self.config.for_iteration(i).into_owned();
        if !self.method.is_episodic() {
            let world = derive(self.seed, Stream::World, 1, 0);
            let scene = build_world(&self.active.world, world)?;
            self.flight = Some(self.new_flight(scene)?);
        }
        Ok(())
    }

    fn begin_iteration(&mut self) -> InProgress {
        match self.current {
            Some(c) => c,
            None => {
                let c = InProgress {
                    started: Instant::now(),
                    steps: 0,
                    failures_before: self.expert.failures()
                        + self.teacher.failures()
                        + self.label_failures,
                    tally: Tally::default(),
                };
                self.current = Some(c);
                c
            }
        }
    }

    /// One control step of the reset-free training flight, counted in the
    /// current iteration (which [`run_iteration`](Self::run_iteration)
    /// then completes: it flies the remaining steps, fits and evaluates).
    /// Returns whether the step ended in a crash (the vehicle has then been
    /// reset). Steps beyond [`steps_per_iteration`](Self::steps_per_iteration)
    /// simply extend the current iteration.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] for [`Method::MpcGps`] (episodic: use
    /// [`run_iteration`](Self::run_iteration)); [`AlgoError::NoFreePosition`]
    /// if no reset position exists.
    pub fn step(&mut self, observer: &mut dyn StepObserver) -> Result<bool, AlgoError> {
        if self.method.is_episodic() {
            return Err(AlgoError::config(
                "Method",
                self.method.name(),
                "a reset-free method (MPC-GPS trains in episodes: use run_iteration)",
            ));
        }
        let i = self.iteration;
        self.enter_world(i)?;
        let mut c = self.begin_iteration();
        let beta = self.method.beta(i, self.config.iterations);
        let crashed = self.training_step(i, c.steps, beta, None, observer, &mut c.tally)?;
        c.steps += 1;
        self.current = Some(c);
        Ok(crashed)
    }

    /// Runs one iteration: the (rest of the) training flight or the MPC-GPS
    /// episodes, the fit of the learner on the aggregated dataset, and the
    /// evaluation of the new learner. Iterations past `config.iterations`
    /// keep the last `β`.
    ///
    /// # Errors
    /// [`AlgoError::NoFreePosition`] if no reset position exists;
    /// [`AlgoError::Component`] if the learner's fit fails (e.g. diverges).
    pub fn run_iteration(
        &mut self,
        observer: &mut dyn StepObserver,
    ) -> Result<IterationRecord, AlgoError> {
        let i = self.iteration;
        let beta = self.method.beta(i, self.config.iterations);
        self.enter_world(i)?;
        let mut c = self.begin_iteration();
        if let Some(d) = self.diagnostics.as_mut()
            && self.fits > 0
        {
            d.sample_own_flights(&self.policy, &self.active, self.seed, i, &self.quad)?;
        }
        if self.method.is_episodic() {
            self.run_episodes(i, observer, &mut c.tally)?;
        } else {
            let steps = self.steps_per_iteration();
            while c.steps < steps {
                self.training_step(i, c.steps, beta, None, observer, &mut c.tally)?;
                c.steps += 1;
            }
        }
        self.current = None;
        let mut tally = c.tally;
        tally.failures = self.expert.failures() + self.teacher.failures() + self.label_failures
            - c.failures_before;
        self.adapt_lambda(i, tally.cost_sum / tally.steps.max(1) as f64);
        let fit_started = Instant::now();
        let loss = self.fit(i)?;
        let wall_fit_s = fit_started.elapsed().as_secs_f64();
        let eval_started = Instant::now();
        let eval = evaluate_policy(&self.policy, &self.config, self.seed, i)?;
        let wall_eval_s = eval_started.elapsed().as_secs_f64();
        self.iteration += 1;
        let wall_time_s = c.started.elapsed().as_secs_f64();
        let n = tally.steps.max(1) as f64;
        Ok(IterationRecord {
            method: self.method.name(),
            seed: self.seed,
            iteration: i,
            beta,
            training_crashes: tally.crashes,
            training_envelope_exits: tally.envelope_exits,
            training_steps: tally.steps,
            learner_fraction: tally.learner_steps as f64 / n,
            mean_task_cost: tally.cost_sum / n,
            mttf_s: eval.mttf_s,
            mttf_std_s: eval.mttf_std_s,
            eval_flight_times_s: eval.flight_times_s,
            eval_distances_m: eval.distances_m,
            eval_completed: eval.completed,
            dataset_size: self.dataset.len(),
            mean_teacher_kl: if tally.kl_count > 0 {
                tally.kl_sum / tally.kl_count as f64
            } else {
                0.0
            },
            mean_lambda: if tally.lambda_count > 0 {
                tally.lambda_sum / tally.lambda_count as f64
            } else {
                0.0
            },
            mpc_failures: tally.failures,
            label_fallbacks: tally.label_fallbacks,
            diagnostics: self
                .diagnostics
                .as_mut()
                .map(|d| std::mem::take(&mut d.tally).report()),
            training_loss: loss,
            wall_time_s,
            wall_teacher_mpc_s: tally.teacher_s,
            wall_label_mpc_s: tally.label_s,
            wall_fit_s,
            wall_eval_s,
            wall_other_s: (wall_time_s
                - tally.teacher_s
                - tally.label_s
                - wall_fit_s
                - wall_eval_s)
                .max(0.0),
        })
    }

    /// [`RiseSignal::Executed`]: after iteration `i` with mean task cost
    /// per step `cost`, move PLATO's `λ` (iteration 0 sets the reference).
    fn adapt_lambda(&mut self, i: usize, cost: f64) {
        let adaptation = self.config.teacher.lambda_adaptation;
        if !(adaptation.enabled()
            && adaptation.signal == RiseSignal::Executed
            && matches!(self.method, Method::Plato { .. }))
        {
            return;
        }
        match self.reference_cost {
            None if i == 0 => self.reference_cost = Some(cost),
            Some(reference) => {
                self.lambda_now = adaptation.update(self.lambda_now, cost, reference);
            }
            None => {}
        }
    }

    fn steps_per(&self, seconds: f64) -> usize {
        ((seconds / self.quad.dt()).round() as usize).max(1)
    }

    /// Fits the learner on the aggregated dataset (warm-started).
    fn fit(&mut self, iteration: usize) -> Result<f64, AlgoError> {
        if self.dataset.is_empty() {
            return Ok(self.last_loss);
        }
        let cfg = TrainConfig {
            seed: derive(self.seed, Stream::Shuffle, iteration as u64, 0),
            ..self.config.training.clone()
        };
        let report = self
            .policy
            .fit(&self.dataset, &cfg)
            .map_err(|e| AlgoError::component("plato-policy", e))?;
        self.fits += 1;
        self.last_loss = if report.final_loss.is_finite() {
            report.final_loss
        } else {
            self.last_loss
        };
        Ok(self.last_loss)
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
