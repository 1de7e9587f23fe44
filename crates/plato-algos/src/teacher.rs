//! The controllers of a training step as Gaussians over motor speeds:
//! sampling, precisions, the adaptive teacher `π_λ` (a KL-prior MPC solve or
//! its closed form at the first knot) and the acceptance test of PLATO's
//! label solve.

use nalgebra::{Cholesky, SMatrix};
use plato_dynamics::quadrotor::State;
use plato_dynamics::{Dynamics, Quadrotor};
use plato_ilqg::{ActionPrior, Mpc, MpcStep, Solution, box_qp};

use crate::cost::TaskCost;
use crate::flight::Control;

/// A 4 × 4 covariance or precision.
pub(crate) type Mat4 = SMatrix<f64, 4, 4>;
/// The quadrotor MPC.
pub(crate) type QuadMpc = Mpc<13, 12, 4>;

/// A Gaussian over motor speeds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gauss {
    pub(crate) mean: Control,
    pub(crate) covariance: Mat4,
}

impl From<&MpcStep<12, 4>> for Gauss {
    fn from(s: &MpcStep<12, 4>) -> Self {
        Gauss {
            mean: s.mean,
            covariance: s.covariance,
        }
    }
}

/// `mean + L z` with `L Lᵀ = covariance` (the mean if not SPD).
pub(crate) fn sample(g: &Gauss, z: &Control) -> Control {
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
pub(crate) fn precision_of(covariance: &Mat4) -> Option<Mat4> {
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
pub(crate) fn label_accepted(sol: &Solution<13, 12, 4>) -> bool {
    let finite = sol.controls[0].iter().all(|v| v.is_finite())
        && sol.covariances[0].iter().all(|v| v.is_finite());
    let st = &sol.stats;
    let progressed = st.step > 0.0 && st.actual_improvement > 0.0;
    finite && (st.termination.is_converged() || progressed)
}

/// One adaptive-teacher MPC step: `π_λ` with the learner as an action prior
/// on the first control (falls back to no prior if the learner's covariance
/// is not positive definite).
pub(crate) fn adaptive_step(
    teacher: &mut QuadMpc,
    quad: &Quadrotor,
    cost: &TaskCost<'_>,
    learner: &Gauss,
    lambda: f64,
    x: &State,
) -> MpcStep<12, 4> {
    match ActionPrior::new(learner.mean, learner.covariance) {
        Ok(prior) => teacher.step(quad, cost, &prior, lambda, x),
        Err(_) => teacher.step(quad, cost, &(), 0.0, x),
    }
}

/// PLATO's adaptive teacher at the first knot in closed form from the
/// expert's controller (see [`AdaptiveSolve::FirstKnot`]). `None` if a
/// covariance is not positive definite or the box QP fails.
pub(crate) fn adaptive_first_knot(
    expert: &Gauss,
    learner: &Gauss,
    alpha: f64,
    lambda: f64,
    quad: &Quadrotor,
) -> Option<Gauss> {
    let quu = precision_of(&expert.covariance)? * alpha;
    let p = precision_of(&learner.covariance)? * lambda;
    let h = quu + p;
    let g = -(quu * expert.mean + p * learner.mean);
    let lower = quad.control_lower();
    let upper = quad.control_upper();
    let sol = box_qp(&h, &g, &lower, &upper, &expert.mean, &Default::default())?;
    let hinv = Cholesky::new((h + h.transpose()) * 0.5)?.inverse();
    let covariance = (hinv + hinv.transpose()) * (0.5 * (alpha + lambda));
    let finite = sol.x.iter().chain(covariance.iter()).all(|v| v.is_finite());
    finite.then_some(Gauss {
        mean: sol.x,
        covariance,
    })
}
