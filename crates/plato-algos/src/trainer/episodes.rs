//! MPC-GPS's episodes (and PLATO on the same conditions): fixed start
//! states and worlds per condition, deterministic resets, and the learner
//! linearised along the previous rollout of each condition.

use nalgebra::SMatrix;
use plato_ilqg::{KlPrior, LinearGaussianPrior, PriorTerm};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Tally, Trainer};
use crate::error::AlgoError;
use crate::flight::build_world;
use crate::method::Method;
use crate::observer::StepObserver;
use crate::seeds::{Stream, derive};
use plato_dynamics::quadrotor::State;

/// [`KlPrior`] view of a [`LinearGaussianPrior`] starting at knot `offset`
/// (MPC-GPS: knot `k` of the horizon at episode step `t` is knot `t + k` of
/// the previous rollout).
pub(super) struct Offset<'a> {
    pub(super) prior: &'a LinearGaussianPrior<13, 12, 4>,
    pub(super) offset: usize,
}

impl KlPrior<13, 12, 4> for Offset<'_> {
    #[inline]
    fn term(&self, knot: usize) -> Option<PriorTerm<'_, 13, 12, 4>> {
        self.prior.term(knot + self.offset)
    }
}

/// A recorded MPC-GPS rollout of one condition.
#[derive(Debug, Clone, Default)]
pub(super) struct Rollout {
    pub(super) states: Vec<State>,
    /// Observations, flat (`states.len() × dim`).
    pub(super) observations: Vec<f64>,
}

/// One MPC-GPS condition: a fixed world and start state.
#[derive(Debug, Clone)]
pub(super) struct Condition {
    pub(super) world_seed: u64,
    pub(super) previous: Rollout,
}

impl Trainer {
    /// MPC-GPS: one episode per condition from its fixed start.
    pub(super) fn run_episodes(
        &mut self,
        iteration: usize,
        observer: &mut dyn StepObserver,
        tally: &mut Tally,
    ) -> Result<(), AlgoError> {
        let Some(conditions) = self.method.conditions() else {
            return Ok(());
        };
        // MPC-GPS's KL weight on the linearised learner; PLATO on the same
        // episodes keeps its own first-control KL (no linearised prior).
        let gps_lambda = match self.method {
            Method::MpcGps { lambda, .. } => Some(lambda),
            _ => None,
        };
        let steps = self.steps_per(self.config.flight_time_s / conditions as f64);
        let mut step_index = 0;
        for c in 0..conditions {
            let scene = build_world(&self.active.world, self.conditions[c].world_seed)?;
            // The same command sequence in every episode of a condition.
            self.rng_cmd =
                ChaCha8Rng::seed_from_u64(derive(self.seed, Stream::Command, c as u64 + 1, 0));
            let flight = self.new_flight(scene)?;
            self.flight = Some(flight);
            let prior = match gps_lambda {
                Some(lambda) if lambda > 0.0 && self.fits > 0 => self
                    .linearise(&self.conditions[c].previous)?
                    .map(|p| (p, lambda)),
                _ => None,
            };
            let mut rollout = Rollout {
                states: Vec::with_capacity(steps),
                observations: Vec::with_capacity(steps * self.obs.len()),
            };
            for t in 0..steps {
                if let Some(f) = &self.flight {
                    rollout.states.push(f.x);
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
            self.conditions[c].previous = rollout;
        }
        self.flight = None;
        Ok(())
    }

    /// The learner linearised along a recorded rollout (MPC-GPS).
    pub(super) fn linearise(
        &self,
        rollout: &Rollout,
    ) -> Result<Option<LinearGaussianPrior<13, 12, 4>>, AlgoError> {
        let n = rollout.states.len();
        let d = self.obs.len();
        if n == 0 || rollout.observations.len() != n * d {
            return Ok(None);
        }
        let pdim = self.observer.proprioceptive_dim();
        let mut jac = vec![0.0; 4 * d];
        let mut means = Vec::with_capacity(n);
        let mut gains = Vec::with_capacity(n);
        let mut covs = Vec::with_capacity(n);
        let cov = self.policy.covariance();
        for (t, x) in rollout.states.iter().enumerate() {
            let o = &rollout.observations[t * d..(t + 1) * d];
            let act = self
                .policy
                .mean_jacobian_to_slice(o, &mut jac)
                .map_err(|e| AlgoError::component("plato-policy", e))?;
            let jo = self.observer.state_jacobian(x);
            let mut k = SMatrix::<f64, 4, 12>::zeros();
            for j in 0..pdim {
                for r in 0..4 {
                    let a = jac[j * 4 + r];
                    if a != 0.0 {
                        for col in 0..12 {
                            k[(r, col)] += a * jo[(j, col)];
                        }
                    }
                }
            }
            means.push(act.mean);
            gains.push(k);
            covs.push(cov);
        }
        LinearGaussianPrior::new(means, gains, rollout.states.clone(), covs)
            .map(Some)
            .map_err(|e| AlgoError::component("plato-ilqg", e))
    }
}
