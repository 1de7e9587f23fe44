//! The training loop of every method for any task and learner:
//! Algorithm 1 (reset-free) and MPC-GPS's episodic loop.

mod episodes;
mod record;
mod solve;
mod step;

use std::time::Instant;

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_policy::Dataset;
use rand::SeedableRng;

use crate::config::LoopConfig;
use crate::diagnostics::DiagnosticsState;
use crate::error::AlgoError;
use crate::evaluation::{EvaluationFlights, evaluate_flights};
use crate::lambda::AdaptiveLambda;
use crate::learner::Learner;
use crate::observer::StepObserver;
use crate::record::IterationRecord;
use crate::seeds::{Stream, TaskRng, derive_seed};
use crate::training_method::TrainingMethod;

use episodes::Rollout;
use solve::Solvers;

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
    /// PLATO label solves from the teacher's plan that were not accepted
    /// and fell back to a cold expert solve.
    label_fallbacks: usize,
    /// Seconds in the teacher's (adaptive / augmented) MPC solves.
    teacher_s: f64,
    /// Seconds in the label solves.
    label_s: f64,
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

/// The random streams of a run, each derived from its seed.
#[derive(Debug, Clone)]
struct Streams {
    /// Controller samples and control noise.
    action: TaskRng,
    /// Observation noise.
    observation: TaskRng,
    /// The method's own draws (DAgger's mixture).
    method: TaskRng,
    /// The task's stream (starts, respawns, commands).
    task: TaskRng,
}

impl Streams {
    fn new(seed: u64) -> Self {
        let stream = |s| TaskRng::seed_from_u64(derive_seed(seed, s, 0, 0));
        Streams {
            action: stream(Stream::ACTION),
            observation: stream(Stream::OBSERVATION_NOISE),
            method: stream(Stream::MIXTURE),
            task: stream(Stream::TASK),
        }
    }
}

/// PLATO and its baselines for any robot: a [`Task`](crate::Task), a [`Learner`] and a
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
///         the method chooses who acts and who labels
///         u_t ← sample of the executed controller + control noise, clamped
///         D ← D ∪ {(o_t, μ_label, Σ_label⁻¹)}
///         x_{t+1} ← f(x_t, u_t); on a failure count it and go on from task.respawn
///     π_θ ← fit(π_θ, D)                         (warm-started)
///     evaluate π_θ (task.evaluation_flight) → IterationRecord i
/// ```
///
/// The MPC warm starts are kept across steps and iterations and dropped at
/// every failure. Random streams (all ChaCha8, derived from the run's seed,
/// see [`Stream`]): the executed actions' noise (`z` and the control noise
/// `n`, both drawn at every step whatever the method), the observation
/// noise, the method's own draws (DAgger's mixture), and the task's own
/// stream (starts, respawns, commands).
///
/// # Details
///
/// * Executed action: `u = μ + L z + σ_u n` (`L Lᵀ = Σ` of the executed
///   controller, `z, n ~ N(0, I)`), clamped into the control box; with
///   `sample_actions = false` the `L z` term is dropped.
/// * Labels: `(o_t, μ, Σ⁻¹)` of the label controller. A step whose label
///   MPC fell back to the nominal control
///   ([`Recovery::Nominal`](plato_ilqg::Recovery::Nominal)) or whose
///   covariance is not positive definite is not labelled.
/// * The learner is queried only when needed (DAgger's mixture every step,
///   PLATO's teacher when `λ > 0` and the learner has been fitted); querying
///   does not consume randomness. Before the first fit the learner is
///   treated as uninformative (no KL terms), so iteration 0 of every method
///   collects supervised data with `π*`.
/// * `π_λ` ([`AdaptiveSolve`](crate::AdaptiveSolve)): by default a second
///   MPC with the learner as an action prior on the first control (its own
///   warm start), and PLATO's label `π*` the expert MPC; with
///   [`label_from_teacher_plan`](crate::TeacherConfig::label_from_teacher_plan)
///   the label is a separate iLQG solve from that teacher's plan, falling
///   back to the expert MPC if it is not accepted. With
///   [`AdaptiveSolve::FirstKnot`](crate::AdaptiveSolve::FirstKnot), `π_λ`
///   follows in closed form from the expert's first-knot controller (one
///   solve per step; exact in iLQG's local quadratic model because the KL
///   term touches the first control only).
/// * Episodic methods ([`TrainingMethod::conditions`], the task's
///   [`EpisodicTask`](crate::EpisodicTask)): each iteration runs one episode
///   per condition `c`, each `flight_time_s / conditions` long, ending
///   early at a failure. MPC-GPS's MPC minimises `J + λ Σ_k KL(π_k ‖
///   π̄_{t+k})` over the horizon at episode step `t`, where `π̄_s(u|x) =
///   N(μ_θ(ō_s) + K_s (x ⊖ x̄_s), Σ_θ)` is the current learner linearised
///   around the previous iteration's rollout `(x̄_s, ō_s)` of the same
///   condition, `K_s = ∂μ_θ/∂o · ∂o/∂x` through the state-determined part
///   of the observation; that MPC's controller is both executed and the
///   label. Simplifications relative to Zhang et al. (2016): fixed `λ` (no
///   dual-variable adaptation), one rollout per condition per iteration,
///   the learner linearised analytically instead of fitted to samples, and
///   the sensor's dependence on the state ignored in `K_s`.
pub struct TaskTrainer<T, L, M, const NX: usize, const NDX: usize, const NU: usize>
where
    L: Learner<NU>,
{
    task: T,
    run: Run<L, M, NX, NDX, NU>,
}

/// Everything of a trainer but its task (so that a step can borrow the
/// task's cost while it updates the rest).
struct Run<L, M, const NX: usize, const NDX: usize, const NU: usize>
where
    L: Learner<NU>,
{
    config: LoopConfig<L::FitConfig>,
    method: M,
    seed: u64,
    learner: L,
    dataset: Dataset<NU>,
    fits: usize,
    iteration: usize,
    /// The state of the training flight (`None` between episodes).
    x: Option<SVector<f64, NX>>,
    solvers: Solvers<NX, NDX, NU>,
    diagnostics: Option<DiagnosticsState<NX, NDX, NU>>,
    lambda: AdaptiveLambda,
    streams: Streams,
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
    M: TrainingMethod<NU>,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TaskTrainer")
            .field("method", &self.run.method.name())
            .field("seed", &self.run.seed)
            .field("iteration", &self.run.iteration)
            .field("dataset_size", &self.run.dataset.len())
            .finish_non_exhaustive()
    }
}

impl<T, L, M, const NX: usize, const NDX: usize, const NU: usize> TaskTrainer<T, L, M, NX, NDX, NU>
where
    T: EvaluationFlights<NX, NDX, NU> + Sync,
    L: Learner<NU> + Sync,
    M: TrainingMethod<NU>,
{
    /// A trainer of `learner` by `method` on `task` with `config`; the
    /// random streams of the loop (actions, observation noise, the method's
    /// draws, the task's stream, minibatch order) are derived from `seed`.
    /// A reset-free method starts its flight here ([`Task::start`](crate::Task::start)).
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] naming the first invalid field (also
    /// for a learner whose observation length differs from the task's, or
    /// an episodic method on a task without [`Task::as_episodic`](crate::Task::as_episodic)),
    /// or the task's error from [`Task::start`](crate::Task::start).
    pub fn new(
        mut task: T,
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
        if method.conditions().is_some() && task.as_episodic().is_none() {
            return Err(AlgoError::config(
                "method",
                method.name(),
                "a reset-free method (this task has no Task::as_episodic for episodic training)",
            ));
        }
        let t = &config.teacher;
        let diagnostics = match config.diagnostics.enabled() {
            true => Some(DiagnosticsState::new(config.diagnostics, t.horizon, t.mpc)?),
            false => None,
        };
        let lambda =
            AdaptiveLambda::new(t.lambda_adaptation, method.adapts_lambda(), method.lambda());
        let run = Run {
            solvers: Solvers::new(t)?,
            lambda,
            diagnostics,
            dataset: Dataset::new(dim)?,
            obs: vec![0.0; dim],
            episodes: vec![Rollout::default(); method.conditions().unwrap_or(0)],
            learner,
            fits: 0,
            iteration: 0,
            x: None,
            streams: Streams::new(seed),
            last_loss: 0.0,
            current: None,
            config,
            method,
            seed,
        };
        let mut trainer = TaskTrainer { task, run };
        if trainer.run.method.conditions().is_none() {
            trainer.start_flight()?;
        }
        Ok(trainer)
    }

    /// Starts a flight of the task (the teachers' warm starts are dropped).
    fn start_flight(&mut self) -> Result<(), AlgoError> {
        self.run.x = Some(self.task.start(&mut self.run.streams.task)?);
        self.run.solvers.reset();
        Ok(())
    }

    /// The loop's configuration.
    pub fn loop_config(&self) -> &LoopConfig<L::FitConfig> {
        &self.run.config
    }

    /// The method.
    pub fn method(&self) -> &M {
        &self.run.method
    }

    /// The task.
    pub fn task(&self) -> &T {
        &self.task
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.run.seed
    }

    /// Index of the next iteration to run (iterations done so far).
    pub fn iteration(&self) -> usize {
        self.run.iteration
    }

    /// The learner `π_θ`.
    pub fn policy(&self) -> &L {
        &self.run.learner
    }

    /// The aggregated dataset `D`.
    pub fn dataset(&self) -> &Dataset<NU> {
        &self.run.dataset
    }

    /// Current true state of the training flight (`None` for an episodic
    /// method between episodes).
    pub fn state(&self) -> Option<&SVector<f64, NX>> {
        self.run.x.as_ref()
    }

    /// Observation length of the learner.
    pub fn observation_dim(&self) -> usize {
        self.run.obs.len()
    }

    /// Control steps of one iteration (`flight_time_s / dt`, rounded).
    pub fn steps_per_iteration(&self) -> usize {
        self.steps_per(self.run.config.flight_time_s)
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
        let mut out = Vec::with_capacity(
            self.run
                .config
                .iterations
                .saturating_sub(self.run.iteration),
        );
        while self.run.iteration < self.run.config.iterations {
            out.push(self.run_iteration(observer)?);
        }
        Ok(out)
    }

    /// Lets the task enter iteration `i` (a new flight if it changed).
    fn enter_iteration(&mut self, i: usize) -> Result<(), AlgoError> {
        if self.task.enter_iteration(i)? && self.run.method.conditions().is_none() {
            self.start_flight()?;
        }
        Ok(())
    }

    fn begin_iteration(&mut self) -> InProgress {
        match self.run.current {
            Some(c) => c,
            None => {
                let c = InProgress {
                    started: Instant::now(),
                    steps: 0,
                    failures_before: self.run.solvers.failures(),
                    tally: Tally::default(),
                };
                self.run.current = Some(c);
                c
            }
        }
    }

    /// One control step of the reset-free training flight, counted in the
    /// current iteration (which [`run_iteration`](Self::run_iteration)
    /// then completes: it flies the remaining steps, fits and evaluates).
    /// Returns whether the step ended in a failure (the flight then goes on
    /// from [`Task::respawn`](crate::Task::respawn)). Steps beyond
    /// [`steps_per_iteration`](Self::steps_per_iteration) extend the
    /// current iteration.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] for an episodic method (use
    /// [`run_iteration`](Self::run_iteration)); the task's errors.
    pub fn step(&mut self, observer: &mut dyn StepObserver<NX, NU>) -> Result<bool, AlgoError> {
        if self.run.method.conditions().is_some() {
            return Err(AlgoError::config(
                "method",
                self.run.method.name(),
                "a reset-free method (episodic methods train in episodes: use run_iteration)",
            ));
        }
        let i = self.run.iteration;
        self.enter_iteration(i)?;
        let mut c = self.begin_iteration();
        let failed =
            self.run
                .training_step(&mut self.task, i, c.steps, None, observer, &mut c.tally)?;
        c.steps += 1;
        self.run.current = Some(c);
        Ok(failed)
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
        let i = self.run.iteration;
        self.enter_iteration(i)?;
        let mut c = self.begin_iteration();
        self.sample_own_flights(i)?;
        if self.run.method.conditions().is_some() {
            self.run_episodes(i, observer, &mut c.tally)?;
        } else {
            let steps = self.steps_per_iteration();
            while c.steps < steps {
                self.run
                    .training_step(&mut self.task, i, c.steps, None, observer, &mut c.tally)?;
                c.steps += 1;
            }
        }
        self.run.current = None;
        let mpc_failures = self.run.solvers.failures() - c.failures_before;
        let mean_cost = c.tally.cost_sum / c.tally.steps.max(1) as f64;
        self.run.lambda.after_iteration(i, mean_cost);
        let fit_started = Instant::now();
        let loss = self.fit(i)?;
        let wall_fit_s = fit_started.elapsed().as_secs_f64();
        let eval_started = Instant::now();
        let eval = evaluate_flights(
            &self.task,
            &self.run.learner,
            i,
            &self.run.config.evaluation,
        )?;
        let wall_eval_s = eval_started.elapsed().as_secs_f64();
        self.run.iteration += 1;
        let phases = record::Phases {
            started: c.started,
            fit_s: wall_fit_s,
            eval_s: wall_eval_s,
        };
        let beta = self.run.method.beta(i, self.run.config.iterations);
        let diagnostics = self
            .run
            .diagnostics
            .as_mut()
            .map(|d| std::mem::take(&mut d.tally).report());
        let mut r = record::iteration_record(
            &self.run.method.name(),
            self.run.seed,
            i,
            &c.tally,
            eval,
            phases,
        );
        r.beta = beta;
        r.dataset_size = self.run.dataset.len();
        r.mpc_failures = mpc_failures;
        r.diagnostics = diagnostics;
        r.training_loss = loss;
        Ok(r)
    }

    /// The diagnostics' flights of the learner alone before iteration `i`.
    fn sample_own_flights(&mut self, i: usize) -> Result<(), AlgoError> {
        let Some(d) = self.run.diagnostics.as_mut().filter(|_| self.run.fits > 0) else {
            return Ok(());
        };
        let protocol = &self.run.config.evaluation;
        let cap = protocol.cap_steps(self.task.dynamics().dt());
        d.sample_own_flights(
            &self.run.learner,
            &self.task,
            i,
            cap,
            protocol.control_noise,
        )
    }

    /// Fits the learner on the aggregated dataset (warm-started) and lets
    /// the method see the result.
    fn fit(&mut self, iteration: usize) -> Result<f64, AlgoError> {
        if self.run.dataset.is_empty() {
            return Ok(self.run.last_loss);
        }
        let seed = derive_seed(self.run.seed, Stream::SHUFFLE, iteration as u64, 0);
        let loss = self
            .run
            .learner
            .fit(&self.run.dataset, &self.run.config.fit, seed)?;
        self.run.fits += 1;
        if loss.is_finite() {
            self.run.last_loss = loss;
        }
        self.run
            .method
            .after_fit(&self.run.learner, &self.run.dataset)?;
        Ok(self.run.last_loss)
    }
}
