//! MPC-GPS's episodes (and PLATO on the same conditions): fixed start
//! conditions, deterministic resets, and the learner linearised along the
//! previous episode of each condition.

use nalgebra::{SMatrix, SVector};
use plato_ilqg::{KlPrior, LinearGaussianPrior, PriorTerm};
use rand::SeedableRng;

use super::{Tally, TaskTrainer};
use crate::error::AlgoError;
use crate::learner::Learner;
use crate::methods::{Teacher, TrainingMethod};
use crate::observer::StepObserver;
use crate::seeds::{Stream, derive};
use crate::task::{Task, TaskRng};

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

impl<T, L, M, const NX: usize, const NDX: usize, const NU: usize> TaskTrainer<T, L, M, NX, NDX, NU>
where
    T: Task<NX, NDX, NU> + Sync,
    L: Learner<NU> + Sync,
    M: TrainingMethod,
{
    /// One episode per condition from its fixed start.
    pub(super) fn run_episodes(
        &mut self,
        iteration: usize,
        observer: &mut dyn StepObserver<NX, NU>,
        tally: &mut Tally,
    ) -> Result<(), AlgoError> {
        let Some(conditions) = self.method.conditions() else {
            return Ok(());
        };
        // MPC-GPS's KL weight on the linearised learner; PLATO on the same
        // episodes keeps its own first-control KL (no linearised prior).
        let gps_lambda =
            (self.method.teacher() == Teacher::TrajectoryKl).then(|| self.method.lambda());
        let steps = self.steps_per(self.config.flight_time_s / conditions as f64);
        let mut step_index = 0;
        for c in 0..conditions {
            self.task.enter_condition(c)?;
            // The same task stream (e.g. commands) in every episode of a condition.
            self.rng_task =
                TaskRng::seed_from_u64(derive(self.seed, Stream::Command, c as u64 + 1, 0));
            self.start_flight()?;
            let prior = match gps_lambda {
                Some(lambda) if lambda > 0.0 && self.fits > 0 => {
                    self.linearise(&self.episodes[c])?.map(|p| (p, lambda))
                }
                _ => None,
            };
            let mut rollout = Rollout {
                states: Vec::with_capacity(steps),
                observations: Vec::with_capacity(steps * self.obs.len()),
            };
            for t in 0..steps {
                if let Some(x) = &self.x {
                    rollout.states.push(*x);
                }
                let gps = prior.as_ref().map(|(p, lambda)| (p, t, *lambda));
                let crashed =
                    self.training_step(iteration, step_index, 0.0, gps, observer, tally)?;
                rollout.observations.extend_from_slice(&self.obs);
                step_index += 1;
                if crashed {
                    break;
                }
            }
            self.episodes[c] = rollout;
        }
        self.x = None;
        Ok(())
    }

    /// The learner linearised along a recorded episode (MPC-GPS):
    /// `π̄_s(u|x) = N(μ_θ(ō_s) + K_s (x ⊖ x̄_s), Σ_θ)` with
    /// `K_s = ∂μ_θ/∂o · ∂o/∂x` through the task's proprioceptive entries.
    fn linearise(
        &self,
        rollout: &Rollout<NX>,
    ) -> Result<Option<LinearGaussianPrior<NX, NDX, NU>>, AlgoError> {
        let n = rollout.states.len();
        let d = self.obs.len();
        if n == 0 || rollout.observations.len() != n * d {
            return Ok(None);
        }
        let pdim = self.task.proprioceptive_dim().min(d);
        let mut jac = vec![0.0; NU * d];
        let mut jo = vec![0.0; pdim * NDX];
        let mut means = Vec::with_capacity(n);
        let mut gains = Vec::with_capacity(n);
        let mut covs = Vec::with_capacity(n);
        for (t, x) in rollout.states.iter().enumerate() {
            let o = &rollout.observations[t * d..(t + 1) * d];
            let act = self.learner.mean_jacobian(o, &mut jac)?;
            self.task.proprioceptive_jacobian(x, &mut jo);
            let mut k = SMatrix::<f64, NU, NDX>::zeros();
            for j in 0..pdim {
                for r in 0..NU {
                    let a = jac[j * NU + r];
                    if a != 0.0 {
                        for col in 0..NDX {
                            k[(r, col)] += a * jo[j * NDX + col];
                        }
                    }
                }
            }
            means.push(act.mean);
            gains.push(k);
            covs.push(act.covariance);
        }
        LinearGaussianPrior::new(means, gains, rollout.states.clone(), covs)
            .map(Some)
            .map_err(|e| AlgoError::component("plato-ilqg", e))
    }
}
