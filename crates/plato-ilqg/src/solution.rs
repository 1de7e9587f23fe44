//! The result of a solve: the plan and its linear-Gaussian controller.

use nalgebra::{SMatrix, SVector};
use plato_dynamics::Dynamics;

use crate::stats::SolveStats;

/// A locally optimal plan and its linear-Gaussian controller
/// `u_t ~ N(controls[t] + gains[t] (x ⊖ states[t]), covariances[t])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution<const NX: usize, const NDX: usize, const NU: usize> {
    /// Nominal states `x̄_0 .. x̄_T` (`T + 1`).
    pub states: Vec<SVector<f64, NX>>,
    /// Nominal controls `ū_0 .. ū_{T−1}` (`T`), inside the control box.
    pub controls: Vec<SVector<f64, NU>>,
    /// Feedback gains `K_t` (`NU × NDX`) of the last backward pass; rows of
    /// clamped controls are zero.
    pub gains: Vec<SMatrix<f64, NU, NDX>>,
    /// Feed-forward steps `k_t` of the last backward pass (the search
    /// direction that produced the final plan).
    pub feedforward: Vec<SVector<f64, NU>>,
    /// Controller covariances `Σ_t = (α + λ_t) Q̃uu,t⁻¹` (squared control
    /// units).
    pub covariances: Vec<SMatrix<f64, NU, NU>>,
    /// Control dimensions without feedback at each knot (zero rows of
    /// `gains`): clamped by the box QP, free but sitting on a bound, or
    /// pinned at a bound after a failed line search (see the crate docs).
    pub clamped: Vec<[bool; NU]>,
    /// Statistics.
    pub stats: SolveStats,
}

impl<const NX: usize, const NDX: usize, const NU: usize> Solution<NX, NDX, NU> {
    pub(crate) fn new(horizon: usize) -> Self {
        Self {
            states: vec![SVector::zeros(); horizon + 1],
            controls: vec![SVector::zeros(); horizon],
            gains: vec![SMatrix::zeros(); horizon],
            feedforward: vec![SVector::zeros(); horizon],
            covariances: vec![SMatrix::zeros(); horizon],
            clamped: vec![[false; NU]; horizon],
            stats: SolveStats::new(),
        }
    }

    /// Number of control knots `T`.
    pub fn horizon(&self) -> usize {
        self.controls.len()
    }

    /// Copies `other` (same horizon) into `self` without allocating.
    pub(crate) fn copy_from(&mut self, other: &Self) {
        self.states.copy_from_slice(&other.states);
        self.controls.copy_from_slice(&other.controls);
        self.gains.copy_from_slice(&other.gains);
        self.feedforward.copy_from_slice(&other.feedforward);
        self.covariances.copy_from_slice(&other.covariances);
        self.clamped.copy_from_slice(&other.clamped);
        self.stats = other.stats;
    }

    /// Controller mean `ū_t + K_t (x ⊖ x̄_t)` at knot `t` (not clamped).
    /// `t` is clamped to `T − 1`.
    pub fn mean<D>(&self, dynamics: &D, t: usize, x: &SVector<f64, NX>) -> SVector<f64, NU>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let t = t.min(self.controls.len().saturating_sub(1));
        self.controls[t] + self.gains[t] * dynamics.difference(&self.states[t], x)
    }
}
