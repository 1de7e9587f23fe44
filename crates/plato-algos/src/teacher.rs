//! The controllers of a training step as Gaussians over controls:
//! sampling, precisions, the adaptive teacher `π_λ` (a KL-prior MPC solve or
//! its closed form at the first knot) and the acceptance test of PLATO's
//! label solve from the teacher's plan. Generic over the robot's sizes.

use nalgebra::{Cholesky, SMatrix, SVector};
use plato_dynamics::Dynamics;
use plato_ilqg::{ActionPrior, Cost, Mpc, MpcStep, Problem, Solution, box_qp};
use plato_policy::GaussianAction;

/// The Gaussian of an MPC step.
pub(crate) fn gaussian_of<const NDX: usize, const NU: usize>(
    s: &MpcStep<NDX, NU>,
) -> GaussianAction<NU> {
    GaussianAction {
        mean: s.mean,
        covariance: s.covariance,
    }
}

/// `mean + L z` with `L Lᵀ = covariance` (the mean if not SPD).
pub(crate) fn sample<const NU: usize>(
    g: &GaussianAction<NU>,
    z: &SVector<f64, NU>,
) -> SVector<f64, NU> {
    match Cholesky::new(g.covariance) {
        Some(c) => {
            let s = g.mean + c.l() * z;
            if s.iter().all(|v| v.is_finite()) {
                s
            } else {
                g.mean
            }
        }
        None => g.mean,
    }
}

/// Precision of a label (`covariance⁻¹`), if the covariance is SPD and
/// the result finite.
pub(crate) fn precision_of<const NU: usize>(
    covariance: &SMatrix<f64, NU, NU>,
) -> Option<SMatrix<f64, NU, NU>> {
    let sym = (covariance + covariance.transpose()) * 0.5;
    let inv = Cholesky::new(sym)?.inverse();
    let inv = (inv + inv.transpose()) * 0.5;
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}

/// Whether PLATO's label solve (KL-free iLQG warm-started from the
/// teacher's plan) may label: its first control and covariance are finite
/// and it either converged or its last line search accepted a step that
/// lowered the objective. A solve whose line search accepted nothing still
/// holds the teacher's KL-biased plan, which would label the data with the
/// learner's own pull.
pub(crate) fn label_accepted<const NX: usize, const NDX: usize, const NU: usize>(
    sol: &Solution<NX, NDX, NU>,
) -> bool {
    let finite = sol.controls[0].iter().all(|v| v.is_finite())
        && sol.covariances[0].iter().all(|v| v.is_finite());
    let st = &sol.stats;
    let progressed = st.step > 0.0 && st.actual_improvement > 0.0;
    finite && (st.termination.is_converged() || progressed)
}

/// One adaptive-teacher MPC step: `π_λ` with the learner as an action prior
/// on the first control (no prior if the learner's covariance is not
/// positive definite).
pub(crate) fn adaptive_step<D, C, const NX: usize, const NDX: usize, const NU: usize>(
    teacher: &mut Mpc<NX, NDX, NU>,
    dynamics: &D,
    cost: &C,
    learner: &GaussianAction<NU>,
    lambda: f64,
    x: &SVector<f64, NX>,
) -> MpcStep<NDX, NU>
where
    D: Dynamics<NX, NDX, NU>,
    C: Cost<NX, NDX, NU>,
{
    let prior = ActionPrior::new(learner.mean, learner.covariance);
    match prior
        .as_ref()
        .ok()
        .and_then(|p| Problem::new(dynamics, cost, p, lambda).ok())
    {
        Some(problem) => teacher.step(problem, x),
        None => teacher.step(Problem::without_prior(dynamics, cost), x),
    }
}

/// PLATO's adaptive teacher at the first knot in closed form from the
/// expert's controller (see [`AdaptiveSolve::FirstKnot`](crate::AdaptiveSolve::FirstKnot)).
/// `None` if a covariance is not positive definite or the box QP fails.
pub(crate) fn adaptive_first_knot<D, const NX: usize, const NDX: usize, const NU: usize>(
    expert: &GaussianAction<NU>,
    learner: &GaussianAction<NU>,
    alpha: f64,
    lambda: f64,
    dynamics: &D,
) -> Option<GaussianAction<NU>>
where
    D: Dynamics<NX, NDX, NU>,
{
    let quu = precision_of(&expert.covariance)? * alpha;
    let p = precision_of(&learner.covariance)? * lambda;
    let h = quu + p;
    let g = -(quu * expert.mean + p * learner.mean);
    let lower = dynamics.control_lower();
    let upper = dynamics.control_upper();
    let sol = box_qp(&h, &g, &lower, &upper, &expert.mean, &Default::default())?;
    let hinv = Cholesky::new((h + h.transpose()) * 0.5)?.inverse();
    let covariance = (hinv + hinv.transpose()) * (0.5 * (alpha + lambda));
    let finite = sol.x.iter().chain(covariance.iter()).all(|v| v.is_finite());
    finite.then_some(GaussianAction {
        mean: sol.x,
        covariance,
    })
}
