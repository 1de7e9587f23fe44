//! The end of a solve: controller covariances `Σ_t = (α + λ_t) Q̃uu,t⁻¹`
//! and the KL statistic of the final plan.

use nalgebra::SMatrix;
use plato_dynamics::Dynamics;

use super::Ilqg;
use crate::prior::{KlPrior, gaussian_kl, spd_inverse};
use crate::problem::Problem;

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// Covariances and KL statistic of the current plan: the work of
    /// [`Session::finish`](crate::Session::finish) (see there).
    pub(super) fn finish<D, C, P>(&mut self, problem: &Problem<'_, D, C, P>)
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        let &Problem {
            dynamics,
            prior,
            lambda,
            ..
        } = problem;
        let alpha = self.config.temperature;
        let mut kl = 0.0;
        for t in 0..self.horizon {
            let term = prior.term(t);
            let weight = alpha + if term.is_some() { lambda } else { 0.0 };
            let cov = if !self.has_backward || weight == 0.0 {
                SMatrix::zeros()
            } else {
                spd_inverse(&self.quu[t])
                    .or_else(|| spd_inverse(&self.quu_reg[t]))
                    .map(|inv| inv * weight)
                    .unwrap_or_else(SMatrix::zeros)
            };
            self.sol.covariances[t] = cov;
            if let Some(term) = term {
                let mu_p = term.mean_at(dynamics, &self.sol.states[t]);
                kl += gaussian_kl(&self.sol.controls[t], &cov, &mu_p, term.covariance);
            }
        }
        self.sol.stats.kl = kl;
        self.sol.stats.cost = self.cost;
        self.sol.stats.task_cost = self.task_cost;
        self.sol.stats.regularisation = self.reg;
    }
}
