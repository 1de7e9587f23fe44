//! Episodic training (MPC-GPS, and PLATO on the same conditions): fixed
//! start conditions, deterministic resets, and the learner linearised along
//! the previous episode of each condition.

use nalgebra::{DMatrix, SMatrix, SVector};
use plato_ilqg::{KlPrior, LinearGaussianPrior, PriorTerm};
use rand::SeedableRng;

use super::{Tally, TaskTrainer};
use crate::error::AlgoError;
use crate::evaluation::EvaluationFlights;
use crate::learner::Learner;
use crate::observer::StepObserver;
use crate::seeds::{Stream, TaskRng, derive_seed};
use crate::task::EpisodicTask;
use crate::training_method::{Teacher, TrainingMethod};

/// MPC-GPS's prior at an episode step: the linearised learner, the knot
/// offset into it and its KL weight.
pub(super) type GpsPrior<'a, const NX: usize, const NDX: usize, const NU: usize> =
    (&'a LinearGaussianPrior<NX, NDX, NU>, usize, f64);

/// [`KlPrior`] view of a [`LinearGaussianPrior`] starting at knot `offset`
/// (MPC-GPS: knot `k` of the horizon at episode step `t` is knot `t + k` of
/// the previous episode).
pub(super) struct Offset<'a, const NX: usize, const NDX: usize, const NU: usize> {
    pub(super) prior: &'a LinearGaussianPrior<NX, NDX, NU>,
    pub(super) offset: usize,
}

impl<const NX: usize, const NDX: usize, const NU: usize> KlPrior<NX, NDX, NU>
    for Offset<'_, NX, NDX, NU>
{
    #[inline]
    fn term(&self, knot: usize) -> Option<PriorTerm<'_, NX, NDX, NU>> {
        self.prior.term(knot + self.offset)
    }
}

/// A recorded episode of one condition.
#[derive(Debug, Clone)]
pub(super) struct Rollout<const NX: usize> {
    pub(super) states: Vec<SVector<f64, NX>>,
    /// Observations, flat (`states.len() × dim`).
    pub(super) observations: Vec<f64>,
}

impl<const NX: usize> Default for Rollout<NX> {
    fn default() -> Self {
        Rollout {
            states: Vec::new(),
            observations: Vec::new(),
        }
    }
}

/// The episodic extension of the task (checked when the trainer was built).
fn episodic<T, const NX: usize, const NDX: usize, const NU: usize>(
    task: &mut T,
) -> Result<&mut dyn EpisodicTask<NX, NDX, NU>, AlgoError>
where
    T: crate::Task<NX, NDX, NU>,
{
    task.as_episodic().ok_or_else(|| {
        AlgoError::config(
            "Task::as_episodic",
            "None",
            "an episodic task (an episodic method needs fixed start conditions)",
        )
    })
}

impl<T, L, M, const NX: usize, const NDX: usize, const NU: usize> TaskTrainer<T, L, M, NX, NDX, NU>
where
    T: EvaluationFlights<NX, NDX, NU> + Sync,
    L: Learner<NU> + Sync,
    M: TrainingMethod<NU>,
{
    /// One episode per condition from its fixed start.
    pub(super) fn run_episodes(
        &mut self,
        iteration: usize,
        observer: &mut dyn StepObserver<NX, NU>,
        tally: &mut Tally,
    ) -> Result<(), AlgoError> {
        let Some(conditions) = self.run.method.conditions() else {
            return Ok(());
        };
        // MPC-GPS's KL weight on the linearised learner; PLATO on the same
        // episodes keeps its own first-control KL (no linearised prior).
        let method = &self.run.method;
        let gps_lambda = (method.teacher() == Teacher::TrajectoryKl).then(|| method.lambda());
        let steps = self.steps_per(self.run.config.flight_time_s / conditions as f64);
        let mut step_index = 0;
        for c in 0..conditions {
            episodic(&mut self.task)?.enter_condition(c)?;
            // The same task stream (e.g. commands) in every episode of a condition.
            self.run.streams.task =
                TaskRng::seed_from_u64(derive_seed(self.run.seed, Stream::TASK, c as u64 + 1, 0));
            self.start_flight()?;
            let prior = match gps_lambda {
                Some(lambda) if lambda > 0.0 && self.run.fits > 0 => {
                    self.linearise(c)?.map(|p| (p, lambda))
                }
                _ => None,
            };
            let mut rollout = Rollout {
                states: Vec::with_capacity(steps),
                observations: Vec::with_capacity(steps * self.run.obs.len()),
            };
            for t in 0..steps {
                if let Some(x) = &self.run.x {
                    rollout.states.push(*x);
                }
                let gps = prior.as_ref().map(|(p, lambda)| (p, t, *lambda));
                let failed = self.run.training_step(
                    &mut self.task,
                    iteration,
                    step_index,
                    gps,
                    observer,
                    tally,
                )?;
                rollout.observations.extend_from_slice(&self.run.obs);
                step_index += 1;
                if failed {
                    break;
                }
            }
            self.run.episodes[c] = rollout;
        }
        self.run.x = None;
        Ok(())
    }

    /// The learner linearised along the recorded episode of condition `c`
    /// (MPC-GPS): `π̄_s(u|x) = N(μ_θ(ō_s) + K_s (x ⊖ x̄_s), Σ_θ)` with
    /// `K_s = ∂μ_θ/∂o · ∂o/∂x` through the task's proprioceptive entries.
    fn linearise(
        &mut self,
        c: usize,
    ) -> Result<Option<LinearGaussianPrior<NX, NDX, NU>>, AlgoError> {
        let rollout = &self.run.episodes[c];
        let n = rollout.states.len();
        let d = self.run.obs.len();
        if n == 0 || rollout.observations.len() != n * d {
            return Ok(None);
        }
        let task = episodic(&mut self.task)?;
        let pdim = task.proprioceptive_dim().min(d);
        let mut jac = DMatrix::<f64>::zeros(NU, d);
        let mut jo = DMatrix::<f64>::zeros(pdim, NDX);
        let mut means = Vec::with_capacity(n);
        let mut gains = Vec::with_capacity(n);
        let mut covs = Vec::with_capacity(n);
        for (t, x) in rollout.states.iter().enumerate() {
            let o = &rollout.observations[t * d..(t + 1) * d];
            let act = self.run.learner.mean_jacobian(o, &mut jac)?;
            task.proprioceptive_jacobian(x, &mut jo);
            let mut k = SMatrix::<f64, NU, NDX>::zeros();
            for j in 0..pdim {
                for r in 0..NU {
                    let a = jac[(r, j)];
                    if a != 0.0 {
                        for col in 0..NDX {
                            k[(r, col)] += a * jo[(j, col)];
                        }
                    }
                }
            }
            means.push(act.mean);
            gains.push(k);
            covs.push(act.covariance);
        }
        Ok(Some(LinearGaussianPrior::new(
            means,
            gains,
            rollout.states.clone(),
            covs,
        )?))
    }
}
