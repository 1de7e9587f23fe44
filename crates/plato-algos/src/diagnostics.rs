//! Opt-in learning diagnostics ([`DiagnosticsConfig`]).

use nalgebra::SVector;
use plato_dynamics::Dynamics;
use plato_ilqg::{Cost, Ilqg, IlqgConfig, Mpc, MpcConfig, Problem};
use plato_policy::{GaussianAction, Policy};
use serde::{Deserialize, Serialize};

use crate::error::{AlgoError, check_usize};
use crate::evaluation::{EvaluationFlights, fly_policy};
use crate::teacher::precision_of;

/// Opt-in measurements that explain how a method learns (off by default;
/// they cost extra MPC solves and flights and change no other record field).
///
/// With [`DiagnosticsConfig::every_steps`] `= k > 0`, every `k`-th training
/// step is compared with a *reference* KL-free solve run to convergence (up
/// to [`DiagnosticsConfig::reference_iterations`] iLQG iterations), and the
/// learner `π_θ` of the iteration (the one the teacher was pulled toward,
/// before the iteration's fit) is flown alone for
/// [`DiagnosticsConfig::own_flights`] flights, sampling its own states the
/// same way. All gaps are Euclidean distances between mean motor-speed
/// vectors, in control units:
///
/// * **label gap**: the label's mean against the reference solve warm-started
///   from the label's own plan (same local optimum): how far the one-iteration
///   label is from a converged `π*`;
/// * **teacher gap**: the executed controller's mean against that reference
///   (PLATO: how far `π_λ` was pulled from `π*`);
/// * **learner gap on teacher states** and **on its own states**: `μ_θ(o)`
///   against a cold reference solve (from the hover control, so both use the
///   same kind of reference) on training states and on the learner's own
///   flights. A learner that imitates well where the teacher flies but badly
///   where it flies itself is suffering the distribution shift that DAgger
///   removes by flying the learner;
/// * **label against the expert MPC** (PLATO with
///   [`label_from_teacher_plan`](crate::TeacherConfig::label_from_teacher_plan)):
///   the label solved from the teacher's plan against a shadow expert MPC
///   that keeps its own receding-horizon warm start (stepped at every such
///   step, not executed). The label gap above is measured within the label's
///   own local optimum; this one shows when the teacher's plan led the label
///   into another one (e.g. the other side of a tree, the learner's choice).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct DiagnosticsConfig {
    /// Measure every `every_steps`-th training step, in `0..=1_000_000`;
    /// 0 (default) switches diagnostics off.
    pub every_steps: usize,
    /// iLQG iterations of each reference solve, in `1..=500`. Default 50.
    pub reference_iterations: usize,
    /// Flights of the learner alone per iteration for its gap on its own
    /// states, in `0..=1000`. Default 4. They use the evaluation flights'
    /// worlds and starts and are sampled every `every_steps` steps.
    pub own_flights: usize,
}

impl Default for DiagnosticsConfig {
    fn default() -> Self {
        Self {
            every_steps: 0,
            reference_iterations: 50,
            own_flights: 4,
        }
    }
}

impl DiagnosticsConfig {
    /// Diagnostics every `every_steps` steps with the default reference
    /// solve and own flights.
    pub fn every(every_steps: usize) -> Self {
        Self {
            every_steps,
            ..Self::default()
        }
    }

    /// Whether any diagnostic is measured.
    pub fn enabled(&self) -> bool {
        self.every_steps > 0
    }

    /// Checks every field, naming the first invalid one with its range.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_usize(
            "DiagnosticsConfig::every_steps",
            self.every_steps,
            0,
            1_000_000,
        )?;
        check_usize(
            "DiagnosticsConfig::reference_iterations",
            self.reference_iterations,
            1,
            500,
        )?;
        check_usize("DiagnosticsConfig::own_flights", self.own_flights, 0, 1000)
    }
}

/// The diagnostics of one iteration (see [`DiagnosticsConfig`]); present
/// in an [`IterationRecord`](crate::IterationRecord) only when enabled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiagnosticsReport {
    /// Training steps measured.
    pub samples: usize,
    /// Share of the label-gap reference solves that met a convergence
    /// criterion.
    pub reference_converged: f64,
    /// Mean label gap (label mean against the converged reference), control units.
    #[serde(alias = "label_gap_rad_s")]
    pub label_gap: f64,
    /// Mean gap of the executed controller's mean to the converged
    /// reference, control units.
    #[serde(alias = "teacher_gap_rad_s")]
    pub teacher_gap: f64,
    /// Training steps at which the (fitted) learner was measured.
    pub learner_samples_teacher_states: usize,
    /// Mean learner gap on the training (teacher-flown) states, control units.
    #[serde(alias = "learner_gap_teacher_states_rad_s")]
    pub learner_gap_teacher_states: f64,
    /// States of the learner's own flights measured.
    pub learner_samples_own_states: usize,
    /// Mean learner gap on its own states, control units.
    #[serde(alias = "learner_gap_own_states_rad_s")]
    pub learner_gap_own_states: f64,
    /// Mean flight time of the learner's own flights, s.
    pub own_flight_time_s: f64,
    /// Measured steps whose label came from the teacher's plan.
    pub label_vs_expert_samples: usize,
    /// Mean gap of those labels to the shadow expert MPC's mean, control units.
    #[serde(alias = "label_vs_expert_mpc_rad_s")]
    pub label_vs_expert_mpc: f64,
    /// Mean share of the teacher's pull that those labels keep: with `e`
    /// the shadow expert's mean, `t` the teacher's and `l` the label's,
    /// `(l − e)·(t − e) / |t − e|²` (0: the label is the expert's, 1: it is
    /// the teacher's), over steps where `|t − e| > 1` control units.
    pub label_pull_share: f64,
    /// Steps entering `label_pull_share`.
    pub label_pull_samples: usize,
    /// Mean ratio of the traces of the label's precision and the shadow
    /// expert's (the weights of the regression; 1: equally weighted).
    pub label_precision_ratio: f64,
}

/// Running sums of one iteration.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct DiagnosticsTally {
    pub(crate) samples: usize,
    pub(crate) converged: usize,
    pub(crate) label_gap: f64,
    pub(crate) teacher_gap: f64,
    pub(crate) learner_teacher_samples: usize,
    pub(crate) learner_teacher_gap: f64,
    pub(crate) learner_own_samples: usize,
    pub(crate) learner_own_gap: f64,
    pub(crate) own_flights: usize,
    pub(crate) own_flight_time_s: f64,
    pub(crate) label_vs_expert_samples: usize,
    pub(crate) label_vs_expert_gap: f64,
    pub(crate) label_pull_samples: usize,
    pub(crate) label_pull_share: f64,
    pub(crate) label_precision_samples: usize,
    pub(crate) label_precision_ratio: f64,
}

impl DiagnosticsTally {
    /// The means of the sums.
    pub(crate) fn report(&self) -> DiagnosticsReport {
        let mean = |sum: f64, n: usize| if n > 0 { sum / n as f64 } else { 0.0 };
        DiagnosticsReport {
            samples: self.samples,
            reference_converged: mean(self.converged as f64, self.samples),
            label_gap: mean(self.label_gap, self.samples),
            teacher_gap: mean(self.teacher_gap, self.samples),
            learner_samples_teacher_states: self.learner_teacher_samples,
            learner_gap_teacher_states: mean(
                self.learner_teacher_gap,
                self.learner_teacher_samples,
            ),
            learner_samples_own_states: self.learner_own_samples,
            learner_gap_own_states: mean(self.learner_own_gap, self.learner_own_samples),
            own_flight_time_s: mean(self.own_flight_time_s, self.own_flights),
            label_vs_expert_samples: self.label_vs_expert_samples,
            label_vs_expert_mpc: mean(self.label_vs_expert_gap, self.label_vs_expert_samples),
            label_pull_share: mean(self.label_pull_share, self.label_pull_samples),
            label_pull_samples: self.label_pull_samples,
            label_precision_ratio: mean(self.label_precision_ratio, self.label_precision_samples),
        }
    }
}

/// The reference solver and running sums of a trainer with diagnostics.
#[derive(Debug)]
pub(crate) struct DiagnosticsState<const NX: usize, const NDX: usize, const NU: usize> {
    config: DiagnosticsConfig,
    solver: Ilqg<NX, NDX, NU>,
    shadow: Mpc<NX, NDX, NU>,
    plan: Vec<SVector<f64, NU>>,
    pub(crate) tally: DiagnosticsTally,
}

impl<const NX: usize, const NDX: usize, const NU: usize> DiagnosticsState<NX, NDX, NU> {
    /// A state for `config` (enabled) with the teacher's horizon and solver
    /// settings, `reference_iterations` iterations per solve.
    pub(crate) fn new(
        config: DiagnosticsConfig,
        horizon: usize,
        mpc: MpcConfig,
    ) -> Result<Self, AlgoError> {
        let invalid =
            |e| AlgoError::rejected("TrainerConfig::diagnostics", e, "a valid IlqgConfig");
        let solver = Ilqg::new(
            horizon,
            IlqgConfig {
                max_iterations: config.reference_iterations,
                ..mpc.solver
            },
        )
        .map_err(invalid)?;
        let shadow = Mpc::new(horizon, mpc).map_err(invalid)?;
        Ok(Self {
            config,
            solver,
            shadow,
            plan: Vec::with_capacity(horizon),
            tally: DiagnosticsTally::default(),
        })
    }

    /// Steps the shadow expert MPC at `x` and, at measured steps, compares
    /// `label_mean` (solved from the teacher's plan) with its mean, and
    /// measures how much of the teacher's pull (`teacher_mean`) it keeps.
    pub(crate) fn shadow_expert<D, C>(
        &mut self,
        quad: &D,
        cost: &C,
        x: &SVector<f64, NX>,
        step: usize,
        label: &GaussianAction<NU>,
        teacher_mean: &SVector<f64, NU>,
    ) where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let shadow = self.shadow.step(Problem::without_prior(quad, cost), x);
        let (expert, label_mean) = (shadow.mean, &label.mean);
        if !(self.samples_step(step) && expert.iter().all(|v| v.is_finite())) {
            return;
        }
        let t = &mut self.tally;
        t.label_vs_expert_samples += 1;
        t.label_vs_expert_gap += (label_mean - expert).norm();
        let pull = teacher_mean - expert;
        let pull2 = pull.norm_squared();
        if pull2 > 1.0 {
            t.label_pull_samples += 1;
            t.label_pull_share += (label_mean - expert).dot(&pull) / pull2;
        }
        if let (Some(pl), Some(pe)) = (
            precision_of(&label.covariance),
            precision_of(&shadow.covariance),
        ) && pe.trace() > 0.0
        {
            t.label_precision_samples += 1;
            t.label_precision_ratio += pl.trace() / pe.trace();
        }
    }

    /// Drops the shadow expert's warm start (after a crash reset).
    pub(crate) fn reset_shadow(&mut self) {
        self.shadow.reset();
    }

    /// Whether training step `step` of an iteration is measured.
    pub(crate) fn samples_step(&self, step: usize) -> bool {
        step.is_multiple_of(self.config.every_steps)
    }

    /// The converged KL-free first control at `x` from `warm` (or cold from
    /// the nominal control), clamped into the box, and whether the solve
    /// converged.
    fn reference<D, C>(
        &mut self,
        quad: &D,
        cost: &C,
        x: &SVector<f64, NX>,
        warm: bool,
    ) -> Option<(SVector<f64, NU>, bool)>
    where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        let initial = warm.then_some(&self.plan[..]);
        let sol = self
            .solver
            .solve(Problem::without_prior(quad, cost), x, initial)
            .ok()?;
        let u = sol.controls[0];
        u.iter()
            .all(|v| v.is_finite())
            .then(|| (quad.clamp_control(&u), sol.stats.termination.is_converged()))
    }

    /// Measures one training step: the label (warm-started reference from
    /// `label_plan`), the executed controller and, if fitted, the learner.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn sample_training_step<D, C>(
        &mut self,
        quad: &D,
        cost: &C,
        x: &SVector<f64, NX>,
        label_plan: &[SVector<f64, NU>],
        label_mean: Option<&SVector<f64, NU>>,
        executed_mean: &SVector<f64, NU>,
        learner_mean: Option<&SVector<f64, NU>>,
    ) where
        D: Dynamics<NX, NDX, NU>,
        C: Cost<NX, NDX, NU>,
    {
        if let Some(label) = label_mean {
            self.plan.clear();
            self.plan.extend_from_slice(label_plan);
            if let Some((r, converged)) = self.reference(quad, cost, x, true) {
                let t = &mut self.tally;
                t.samples += 1;
                t.converged += usize::from(converged);
                t.label_gap += (label - r).norm();
                t.teacher_gap += (executed_mean - r).norm();
            }
        }
        if let Some(l) = learner_mean
            && let Some((r, _)) = self.reference(quad, cost, x, false)
        {
            self.tally.learner_teacher_samples += 1;
            self.tally.learner_teacher_gap += (l - r).norm();
        }
    }

    /// Flies the learner alone ([`DiagnosticsConfig::own_flights`] flights
    /// of the task's evaluation flights after `iteration`, mean actions,
    /// no control noise) and measures its gap on its own states.
    ///
    /// # Errors
    /// The task's errors.
    pub(crate) fn sample_own_flights<T, P>(
        &mut self,
        policy: &P,
        task: &T,
        iteration: usize,
        cap_steps: usize,
        control_noise: f64,
    ) -> Result<(), AlgoError>
    where
        T: EvaluationFlights<NX, NDX, NU>,
        P: Policy<NU> + ?Sized,
    {
        for k in 0..self.config.own_flights {
            let (mut flight, noise_seed) = task.evaluation_flight(iteration, k)?;
            let outcome = fly_policy(
                &mut flight,
                policy,
                noise_seed,
                cap_steps,
                control_noise,
                &mut |_| {},
                &mut |s| {
                    if !self.samples_step(s.step) {
                        return;
                    }
                    let cost = s.task.cost(s.state);
                    if let Some((r, _)) = self.reference(s.task.dynamics(), &cost, s.state, false) {
                        self.tally.learner_own_samples += 1;
                        self.tally.learner_own_gap += (s.action_mean - r).norm();
                    }
                },
            )?;
            self.tally.own_flights += 1;
            self.tally.own_flight_time_s += outcome.time_s;
        }
        Ok(())
    }
}
