//! The training loop of every method for any [`Task`] and [`Learner`]:
//! Algorithm 1 (reset-free) and MPC-GPS's episodic loop.

mod episodes;
mod step;

use std::time::Instant;

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_ilqg::{Ilqg, IlqgConfig, Mpc};
use plato_policy::Dataset;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::config::TeacherConfig;
use crate::diagnostics::{DiagnosticsConfig, DiagnosticsState};
use crate::error::{AlgoError, check_f64, check_usize};
use crate::lambda::RiseSignal;
use crate::learner::Learner;
use crate::methods::TrainingMethod;
use crate::observer::StepObserver;
use crate::policy_flight::{cap_steps, evaluate_flights};
use crate::record::IterationRecord;
use crate::seeds::{Stream, derive};
use crate::task::{Task, TaskRng};

use episodes::Rollout;

/// The settings of the training loop that do not depend on the robot.
///
/// `F` is the learner's fit configuration ([`Learner::FitConfig`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopConfig<F> {
    /// Training iterations `N`, in `1..=10000`.
    pub iterations: usize,
    /// Simulated time of the training flight per iteration (s), in
    /// `(0, 1e6]` (for episodic methods, split evenly over the conditions).
    pub flight_time_s: f64,
    /// The MPC teachers.
    pub teacher: TeacherConfig,
    /// If true (Algorithm 1), the executed action is a sample of the chosen
    /// Gaussian controller; if false its mean. Control noise is added in
    /// both cases.
    pub sample_actions: bool,
    /// Standard deviation of the Gaussian noise added to every executed
    /// control entry (in the control's units, e.g. rad/s), `≥ 0`.
    pub control_noise: f64,
    /// The learner's fit, once per iteration (its seed is derived from the
    /// run's).
    pub fit: F,
    /// Opt-in learning diagnostics.
    pub diagnostics: DiagnosticsConfig,
}

impl<F> LoopConfig<F> {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize("LoopConfig::iterations", self.iterations, 1, 10000)?;
        check_f64(
            "LoopConfig::flight_time_s",
            self.flight_time_s,
            |v| v > 0.0 && v <= 1e6,
            "a duration in (0, 1e6] s",
        )?;
        check_f64(
            "LoopConfig::control_noise",
            self.control_noise,
            |v| v >= 0.0,
            "a standard deviation >= 0",
        )?;
        self.teacher.validate()?;
        self.diagnostics.validate()
    }
}

/// Per-iteration counters.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Tally {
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
    /// and fell back to a cold expert solve.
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

/// The iteration in progress (steps taken so far through
/// [`TaskTrainer::step`]).
#[derive(Debug, Clone, Copy)]
struct InProgress {
    started: Instant,
    steps: usize,
    failures_before: usize,
    tally: Tally,
}

/// PLATO and its baselines for any robot: a [`Task`], a [`Learner`] and a
/// [`TrainingMethod`], trained on one continuous, reset-free flight
/// (Algorithm 1 of the paper) or, for an episodic method (MPC-GPS), in
/// episodes from fixed starts.
///
/// # Algorithm 1
///
/// ```text
/// D ← ∅; π_θ ← the learner as given (treated as uninformative until its first fit)
/// for i = 0 … N−1:                              (iteration: flight_time_s of flight)
///     for t = 0 … T−1:                          (control steps of the dynamics' dt)
///         o_t ← task.observe(x_t)               (noisy)
///         solve the controllers the method needs at x_t:
///             π*  = MPC(J)                      (the task cost, no prior)
///             π_λ = MPC(J + λ KL(π ‖ π_θ(·|o_t)))  (ActionPrior on the first control)
///         u_t ← sample of the method's actor + control noise, clamped
///         D ← D ∪ {(o_t, μ_label, Σ_label⁻¹)}   (the method's labeller)
///         x_{t+1} ← f(x_t, u_t); on a failure count it and go on from task.respawn
///     π_θ ← fit(π_θ, D)                         (warm-started)
///     evaluate π_θ (task.evaluate) → IterationRecord i
/// ```
///
/// The MPC warm starts are kept across steps and iterations and dropped at
/// every failure. Random streams (all ChaCha8, derived from the run's seed):
/// the executed actions' noise (`z` and the control noise `n`, both drawn at
/// every step whatever the method), the observation noise, DAgger's
/// mixture draws, and the task's own stream (starts, respawns, commands).
///
/// The quadrotor [`Trainer`](crate::Trainer) is this trainer with
/// [`QuadrotorTask`](crate::QuadrotorTask), [`GaussianMlp`](plato_policy::GaussianMlp)
/// and [`Method`](crate::Method); see it for the details of each method.
pub struct TaskTrainer<T, L, M, const NX: usize, const NDX: usize, const NU: usize>
where
    L: Learner<NU>,
{
    config: LoopConfig<L::FitConfig>,
    method: M,
    seed: u64,
    task: T,
    learner: L,
    dataset: Dataset<NU>,
    fits: usize,
    iteration: usize,
    /// The state of the training flight (`None` between episodes).
    x: Option<SVector<f64, NX>>,
    expert: Mpc<NX, NDX, NU>,
    teacher: Mpc<NX, NDX, NU>,
    label_solver: Ilqg<NX, NDX, NU>,
    label_failures: usize,
    diagnostics: Option<DiagnosticsState<NX, NDX, NU>>,
    /// PLATO's current KL weight (adapted online if configured).
    lambda_now: f64,
    /// Mean task cost per step of iteration 0's flight (the reference of
    /// [`RiseSignal::Executed`]).
    reference_cost: Option<f64>,
    rng_action: TaskRng,
    rng_obs: TaskRng,
    rng_mix: TaskRng,
    rng_task: TaskRng,
    obs: Vec<f64>,
    /// The previous episode of each condition (episodic methods).
    episodes: Vec<Rollout<NX>>,
    last_loss: f64,
    current: Option<InProgress>,
}

impl<T, L, M, const NX: usize, const NDX: usize, const NU: usize> std::fmt::Debug
    for TaskTrainer<T, L, M, NX, NDX, NU>
where
    L: Learner<NU>,
    M: TrainingMethod,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TaskTrainer")
            .field("method", &self.method.name())
            .field("seed", &self.seed)
            .field("iteration", &self.iteration)
            .field("dataset_size", &self.dataset.len())
            .finish_non_exhaustive()
    }
}

impl<T, L, M, const NX: usize, const NDX: usize, const NU: usize> TaskTrainer<T, L, M, NX, NDX, NU>
where
    T: Task<NX, NDX, NU> + Sync,
    L: Learner<NU> + Sync,
    M: TrainingMethod,
{
    /// A trainer of `learner` by `method` on `task` with `config`; the
    /// random streams of the loop (actions, observation noise, mixture,
    /// the task's stream, minibatch order) are derived from `seed`. A
    /// reset-free method starts its flight here ([`Task::start`]).
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the first invalid field (also
    /// for a learner whose observation length differs from the task's), or
    /// the task's error from [`Task::start`].
    pub fn with_task(
        task: T,
        learner: L,
        method: M,
        config: LoopConfig<L::FitConfig>,
        seed: u64,
    ) -> Result<Self, AlgoError> {
        config.validate()?;
        method.validate()?;
        let dim = task.observation_dim();
        if learner.observation_dim() != dim {
            return Err(AlgoError::config(
                "learner.observation_dim()",
                learner.observation_dim(),
                format!("{dim} (the task's observation_dim)"),
            ));
        }
        let dataset = Dataset::new(dim).map_err(crate::learner::policy_error)?;
        let t = &config.teacher;
        let mk_mpc = || {
            Mpc::new(t.horizon, t.mpc)
                .map_err(|e| AlgoError::rejected("TeacherConfig::mpc", e, "a valid MpcConfig"))
        };
        let label_config = IlqgConfig {
            max_iterations: t.label_iterations,
            ..t.mpc.solver
        };
        let label_solver = Ilqg::new(t.horizon, label_config)
            .map_err(|e| AlgoError::rejected("TeacherConfig::mpc", e, "a valid IlqgConfig"))?;
        let episodes = vec![Rollout::default(); method.conditions().unwrap_or(0)];
        let mut trainer = TaskTrainer {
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
            task,
            learner,
            dataset,
            fits: 0,
            iteration: 0,
            x: None,
            rng_action: TaskRng::seed_from_u64(derive(seed, Stream::Action, 0, 0)),
            rng_obs: TaskRng::seed_from_u64(derive(seed, Stream::ObservationNoise, 0, 0)),
            rng_mix: TaskRng::seed_from_u64(derive(seed, Stream::Mixture, 0, 0)),
            rng_task: TaskRng::seed_from_u64(derive(seed, Stream::Command, 0, 0)),
            obs: vec![0.0; dim],
            episodes,
            last_loss: 0.0,
            current: None,
            config,
            method,
            seed,
        };
        if trainer.method.conditions().is_none() {
            trainer.start_flight()?;
        }
        Ok(trainer)
    }

    /// Starts a flight of the task (the teachers' warm starts are dropped).
    fn start_flight(&mut self) -> Result<(), AlgoError> {
        self.x = Some(self.task.start(&mut self.rng_task)?);
        self.expert.reset();
        self.teacher.reset();
        Ok(())
    }

    /// The loop's configuration.
    pub fn loop_config(&self) -> &LoopConfig<L::FitConfig> {
        &self.config
    }

    /// The method.
    pub fn method(&self) -> &M {
        &self.method
    }

    /// The task.
    pub fn task(&self) -> &T {
        &self.task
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
    pub fn policy(&self) -> &L {
        &self.learner
    }

    /// The aggregated dataset `D`.
    pub fn dataset(&self) -> &Dataset<NU> {
        &self.dataset
    }

    /// Current true state of the training flight (`None` for an episodic
    /// method between episodes).
    pub fn state(&self) -> Option<&SVector<f64, NX>> {
        self.x.as_ref()
    }

    /// Observation length of the learner.
    pub fn observation_dim(&self) -> usize {
        self.obs.len()
    }

    /// Control steps of one iteration (`flight_time_s / dt`, rounded).
    pub fn steps_per_iteration(&self) -> usize {
        self.steps_per(self.config.flight_time_s)
    }

    fn steps_per(&self, seconds: f64) -> usize {
        ((seconds / self.task.dynamics().dt()).round() as usize).max(1)
    }

    /// Runs all remaining iterations and returns their records.
    ///
    /// # Errors
    /// As [`run_iteration`](Self::run_iteration).
    pub fn run(
        &mut self,
        observer: &mut dyn StepObserver<NX, NU>,
    ) -> Result<Vec<IterationRecord>, AlgoError> {
        let mut out = Vec::with_capacity(self.config.iterations.saturating_sub(self.iteration));
        while self.iteration < self.config.iterations {
            out.push(self.run_iteration(observer)?);
        }
        Ok(out)
    }

    /// Lets the task enter iteration `i` (a new flight if it changed).
    fn enter_iteration(&mut self, i: usize) -> Result<(), AlgoError> {
        if self.task.enter_iteration(i)? && self.method.conditions().is_none() {
            self.start_flight()?;
        }
        Ok(())
    }

    fn mpc_failures(&self) -> usize {
        self.expert.failures() + self.teacher.failures() + self.label_failures
    }

    fn begin_iteration(&mut self) -> InProgress {
        match self.current {
            Some(c) => c,
            None => {
                let c = InProgress {
                    started: Instant::now(),
                    steps: 0,
                    failures_before: self.mpc_failures(),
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
    /// Returns whether the step ended in a failure (the flight then goes on
    /// from [`Task::respawn`]). Steps beyond
    /// [`steps_per_iteration`](Self::steps_per_iteration) extend the
    /// current iteration.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] for an episodic method (use
    /// [`run_iteration`](Self::run_iteration)); the task's errors.
    pub fn step(&mut self, observer: &mut dyn StepObserver<NX, NU>) -> Result<bool, AlgoError> {
        if self.method.conditions().is_some() {
            return Err(AlgoError::config(
                "Method",
                self.method.name(),
                "a reset-free method (MPC-GPS trains in episodes: use run_iteration)",
            ));
        }
        let i = self.iteration;
        self.enter_iteration(i)?;
        let mut c = self.begin_iteration();
        let beta = self.method.beta(i, self.config.iterations);
        let crashed = self.training_step(i, c.steps, beta, None, observer, &mut c.tally)?;
        c.steps += 1;
        self.current = Some(c);
        Ok(crashed)
    }

    /// Runs one iteration: the (rest of the) training flight or the
    /// episodes, the fit of the learner on the aggregated dataset, and the
    /// evaluation of the new learner ([`evaluate_flights`]). Iterations past
    /// `iterations` keep the last `β`.
    ///
    /// # Errors
    /// The task's errors; [`AlgoError::Component`] if the learner's fit
    /// fails (e.g. diverges).
    pub fn run_iteration(
        &mut self,
        observer: &mut dyn StepObserver<NX, NU>,
    ) -> Result<IterationRecord, AlgoError> {
        let i = self.iteration;
        let beta = self.method.beta(i, self.config.iterations);
        self.enter_iteration(i)?;
        let mut c = self.begin_iteration();
        if let Some(d) = self.diagnostics.as_mut()
            && self.fits > 0
        {
            let protocol = self.task.evaluation_protocol();
            let cap = cap_steps(protocol.max_flight_time_s, self.task.dynamics().dt());
            d.sample_own_flights(&self.learner, &self.task, i, cap, protocol.control_noise)?;
        }
        if self.method.conditions().is_some() {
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
        tally.failures = self.mpc_failures() - c.failures_before;
        self.adapt_lambda(i, tally.cost_sum / tally.steps.max(1) as f64);
        let fit_started = Instant::now();
        let loss = self.fit(i)?;
        let wall_fit_s = fit_started.elapsed().as_secs_f64();
        let eval_started = Instant::now();
        let eval = evaluate_flights(&self.task, &self.learner, i)?;
        let wall_eval_s = eval_started.elapsed().as_secs_f64();
        self.iteration += 1;
        let wall_time_s = c.started.elapsed().as_secs_f64();
        let n = tally.steps.max(1) as f64;
        let mean = |sum: f64, count: usize| {
            if count > 0 { sum / count as f64 } else { 0.0 }
        };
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
            mean_teacher_kl: mean(tally.kl_sum, tally.kl_count),
            mean_lambda: mean(tally.lambda_sum, tally.lambda_count),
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
            && self.method.adapts_lambda())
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

    /// Fits the learner on the aggregated dataset (warm-started).
    fn fit(&mut self, iteration: usize) -> Result<f64, AlgoError> {
        if self.dataset.is_empty() {
            return Ok(self.last_loss);
        }
        let seed = derive(self.seed, Stream::Shuffle, iteration as u64, 0);
        let loss = self.learner.fit(&self.dataset, &self.config.fit, seed)?;
        self.fits += 1;
        if loss.is_finite() {
            self.last_loss = loss;
        }
        Ok(self.last_loss)
    }
}
