//! Costs with second-order tangent-space expansions, and a generic quadratic
//! tracking cost.

use nalgebra::{Cholesky, SMatrix, SVector};
use plato_dynamics::Dynamics;

use crate::error::IlqgError;

/// Second-order expansion of a stage cost at `(x, u)` in the tangent space:
///
/// `l(x ⊕ dx, u + du) ≈ l + lxᵀ dx + luᵀ du + ½ dxᵀ lxx dx + ½ duᵀ luu du + duᵀ lux dx`.
///
/// `lxx` and `luu` must be symmetric; `lux` is `NU × NDX`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageExpansion<const NDX: usize, const NU: usize> {
    /// Gradient with respect to the state tangent `dx`.
    pub lx: SVector<f64, NDX>,
    /// Gradient with respect to the control.
    pub lu: SVector<f64, NU>,
    /// Hessian with respect to `dx`.
    pub lxx: SMatrix<f64, NDX, NDX>,
    /// Hessian with respect to the control.
    pub luu: SMatrix<f64, NU, NU>,
    /// Mixed second derivative `∂²l / ∂u ∂dx` (`NU × NDX`).
    pub lux: SMatrix<f64, NU, NDX>,
}

impl<const NDX: usize, const NU: usize> StageExpansion<NDX, NU> {
    /// All-zero expansion.
    pub fn zeros() -> Self {
        Self {
            lx: SVector::zeros(),
            lu: SVector::zeros(),
            lxx: SMatrix::zeros(),
            luu: SMatrix::zeros(),
            lux: SMatrix::zeros(),
        }
    }
}

impl<const NDX: usize, const NU: usize> Default for StageExpansion<NDX, NU> {
    fn default() -> Self {
        Self::zeros()
    }
}

/// Second-order expansion of the terminal cost at `x`:
/// `l_f(x ⊕ dx) ≈ l_f + lxᵀ dx + ½ dxᵀ lxx dx`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalExpansion<const NDX: usize> {
    /// Gradient with respect to `dx`.
    pub lx: SVector<f64, NDX>,
    /// Hessian with respect to `dx` (symmetric).
    pub lxx: SMatrix<f64, NDX, NDX>,
}

impl<const NDX: usize> TerminalExpansion<NDX> {
    /// All-zero expansion.
    pub fn zeros() -> Self {
        Self {
            lx: SVector::zeros(),
            lxx: SMatrix::zeros(),
        }
    }
}

impl<const NDX: usize> Default for TerminalExpansion<NDX> {
    fn default() -> Self {
        Self::zeros()
    }
}

/// A trajectory cost `Σ_{t<T} l_t(x_t, u_t) + l_f(x_T)`.
///
/// `knot` is the index inside the current horizon (`0..T`); a receding-horizon
/// user who wants time-varying references updates the cost between MPC steps.
///
/// Expansions are in the tangent space of the state (see [`StageExpansion`]).
/// They need not be exact Hessians: a positive semi-definite Gauss–Newton
/// approximation is what makes the iteration robust. Implementations must not
/// allocate; they are called once per knot and per line-search trial.
/// Returning a non-finite cost is allowed: the solver rejects such trials.
///
/// Only [`stage_expansion`](Cost::stage_expansion) is required. The values
/// [`stage_cost`](Cost::stage_cost) and [`terminal_cost`](Cost::terminal_cost)
/// default to those returned by the expansions (override them when the value
/// alone is cheaper: the line search calls them at every trial), and the
/// terminal cost defaults to zero.
pub trait Cost<const NX: usize, const NDX: usize, const NU: usize> {
    /// Stage cost `l_t(x, u)`. Default: the value of
    /// [`stage_expansion`](Cost::stage_expansion).
    fn stage_cost(&self, knot: usize, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> f64 {
        let mut scratch = StageExpansion::zeros();
        self.stage_expansion(knot, x, u, &mut scratch)
    }

    /// Writes the expansion of `l_t` at `(x, u)` into `out` (overwriting every
    /// field) and returns `l_t(x, u)`.
    fn stage_expansion(
        &self,
        knot: usize,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        out: &mut StageExpansion<NDX, NU>,
    ) -> f64;

    /// Terminal cost `l_f(x)`. Default: the value of
    /// [`terminal_expansion`](Cost::terminal_expansion).
    fn terminal_cost(&self, x: &SVector<f64, NX>) -> f64 {
        let mut scratch = TerminalExpansion::zeros();
        self.terminal_expansion(x, &mut scratch)
    }

    /// Writes the expansion of `l_f` at `x` into `out` and returns `l_f(x)`.
    /// Default: no terminal cost (zero value, gradient and Hessian).
    fn terminal_expansion(&self, x: &SVector<f64, NX>, out: &mut TerminalExpansion<NDX>) -> f64 {
        let _ = x;
        *out = TerminalExpansion::zeros();
        0.0
    }
}

impl<T, const NX: usize, const NDX: usize, const NU: usize> Cost<NX, NDX, NU> for &T
where
    T: Cost<NX, NDX, NU> + ?Sized,
{
    fn stage_cost(&self, knot: usize, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> f64 {
        (**self).stage_cost(knot, x, u)
    }
    fn stage_expansion(
        &self,
        knot: usize,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        out: &mut StageExpansion<NDX, NU>,
    ) -> f64 {
        (**self).stage_expansion(knot, x, u, out)
    }
    fn terminal_cost(&self, x: &SVector<f64, NX>) -> f64 {
        (**self).terminal_cost(x)
    }
    fn terminal_expansion(&self, x: &SVector<f64, NX>, out: &mut TerminalExpansion<NDX>) -> f64 {
        (**self).terminal_expansion(x, out)
    }
}

/// How [`QuadraticCost`] differentiates the residual `r(x) = x ⊖ x_ref`
/// with respect to the tangent perturbation `dx` of `x ⊕ dx`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum TangentJacobian {
    /// `∂r/∂dx = I`. Exact on vector spaces (`x ⊖ y = x − y`). On a manifold
    /// it is exact at `x = x_ref` and first-order accurate near it; for a
    /// rotation-vector residual `log(q_refᵀ q)` weighted isotropically the
    /// gradient `Q r` is still exact (`J⁻ᵀ θ = θ`), only the Hessian is
    /// approximate. Costs nothing. The default.
    #[default]
    Identity,
    /// Central finite differences of `x ⊖ x_ref` along each tangent
    /// direction with this step (a good value is `1e-6`): `2 NDX` calls of
    /// `integrate` and `difference` per expansion, exact Gauss–Newton
    /// expansion on any manifold.
    FiniteDifference {
        /// Step along each tangent direction.
        step: f64,
    },
}

/// Quadratic tracking cost of a reference state and control:
///
/// `l_t(x, u) = ½ (x ⊖ x_ref)ᵀ Q (x ⊖ x_ref) + ½ (u − u_ref)ᵀ R (u − u_ref)`,
/// `l_f(x) = ½ (x ⊖ x_ref)ᵀ Q_f (x ⊖ x_ref)`,
///
/// where `x ⊖ x_ref` is `dynamics.difference(x_ref, x)`. Its expansion is the
/// Gauss–Newton one, `lx = Jᵀ Q r`, `lxx = Jᵀ Q J`, with `J` chosen by
/// [`TangentJacobian`]. It holds its own copy of the dynamics (for
/// `difference`/`integrate`); any [`Dynamics`] works.
#[derive(Debug, Clone)]
pub struct QuadraticCost<D, const NX: usize, const NDX: usize, const NU: usize> {
    dynamics: D,
    state_reference: SVector<f64, NX>,
    control_reference: SVector<f64, NU>,
    q: SMatrix<f64, NDX, NDX>,
    r: SMatrix<f64, NU, NU>,
    qf: SMatrix<f64, NDX, NDX>,
    jacobian: TangentJacobian,
}

/// Checks that `m` is finite, symmetric and positive semi-definite (up to a
/// relative tolerance of 1e-10).
pub(crate) fn check_psd<const N: usize>(
    field: &'static str,
    m: &SMatrix<f64, N, N>,
    strict: bool,
) -> Result<(), IlqgError> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(IlqgError::NotPositiveDefinite { field });
    }
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let asym = (m - m.transpose()).amax();
    if asym > 1e-10 * scale {
        return Err(IlqgError::NotPositiveDefinite { field });
    }
    let shift = if strict { 0.0 } else { 1e-10 * scale };
    let shifted = m + SMatrix::<f64, N, N>::identity() * shift;
    if Cholesky::new(shifted).is_none() {
        return Err(IlqgError::NotPositiveDefinite { field });
    }
    Ok(())
}

impl<D, const NX: usize, const NDX: usize, const NU: usize> QuadraticCost<D, NX, NDX, NU>
where
    D: Dynamics<NX, NDX, NU>,
{
    /// Builds the cost. `q`, `r`, `qf` must be finite, symmetric and positive
    /// semi-definite; references must be finite.
    pub fn new(
        dynamics: D,
        state_reference: SVector<f64, NX>,
        control_reference: SVector<f64, NU>,
        q: SMatrix<f64, NDX, NDX>,
        r: SMatrix<f64, NU, NU>,
        qf: SMatrix<f64, NDX, NDX>,
    ) -> Result<Self, IlqgError> {
        check_psd("q", &q, false)?;
        check_psd("r", &r, false)?;
        check_psd("qf", &qf, false)?;
        let mut cost = Self {
            dynamics,
            state_reference: SVector::zeros(),
            control_reference: SVector::zeros(),
            q,
            r,
            qf,
            jacobian: TangentJacobian::Identity,
        };
        cost.set_state_reference(state_reference)?;
        cost.set_control_reference(control_reference)?;
        Ok(cost)
    }

    /// Builds the cost from diagonal weights (each `>= 0`).
    pub fn diagonal(
        dynamics: D,
        state_reference: SVector<f64, NX>,
        control_reference: SVector<f64, NU>,
        q: SVector<f64, NDX>,
        r: SVector<f64, NU>,
        qf: SVector<f64, NDX>,
    ) -> Result<Self, IlqgError> {
        Self::new(
            dynamics,
            state_reference,
            control_reference,
            SMatrix::from_diagonal(&q),
            SMatrix::from_diagonal(&r),
            SMatrix::from_diagonal(&qf),
        )
    }

    /// Selects how the residual Jacobian is computed (builder style).
    pub fn with_tangent_jacobian(mut self, jacobian: TangentJacobian) -> Result<Self, IlqgError> {
        if let TangentJacobian::FiniteDifference { step } = jacobian {
            crate::error::check_range("tangent_jacobian.step", step, step > 0.0, "> 0 and finite")?;
        }
        self.jacobian = jacobian;
        Ok(self)
    }

    /// Replaces the reference state (must be finite).
    pub fn set_state_reference(&mut self, x_ref: SVector<f64, NX>) -> Result<(), IlqgError> {
        if !x_ref.iter().all(|v| v.is_finite()) {
            return Err(IlqgError::InvalidParameter {
                field: "state_reference",
                value: f64::NAN,
                allowed: "finite components",
            });
        }
        self.state_reference = x_ref;
        Ok(())
    }

    /// Replaces the reference control (must be finite).
    pub fn set_control_reference(&mut self, u_ref: SVector<f64, NU>) -> Result<(), IlqgError> {
        if !u_ref.iter().all(|v| v.is_finite()) {
            return Err(IlqgError::InvalidParameter {
                field: "control_reference",
                value: f64::NAN,
                allowed: "finite components",
            });
        }
        self.control_reference = u_ref;
        Ok(())
    }

    /// Reference state `x_ref`.
    pub fn state_reference(&self) -> &SVector<f64, NX> {
        &self.state_reference
    }

    /// Reference control `u_ref`.
    pub fn control_reference(&self) -> &SVector<f64, NU> {
        &self.control_reference
    }

    /// Stage state weight `Q`.
    pub fn q(&self) -> &SMatrix<f64, NDX, NDX> {
        &self.q
    }

    /// Control weight `R`.
    pub fn r(&self) -> &SMatrix<f64, NU, NU> {
        &self.r
    }

    /// Terminal state weight `Q_f`.
    pub fn qf(&self) -> &SMatrix<f64, NDX, NDX> {
        &self.qf
    }

    /// The dynamics used for `difference`/`integrate`.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    #[inline]
    fn residual(&self, x: &SVector<f64, NX>) -> SVector<f64, NDX> {
        self.dynamics.difference(&self.state_reference, x)
    }

    /// `lx = Jᵀ W r`, `lxx = Jᵀ W J`; returns `½ rᵀ W r`.
    #[inline]
    fn state_terms(
        &self,
        w: &SMatrix<f64, NDX, NDX>,
        x: &SVector<f64, NX>,
        lx: &mut SVector<f64, NDX>,
        lxx: &mut SMatrix<f64, NDX, NDX>,
    ) -> f64 {
        let r = self.residual(x);
        let wr = w * r;
        match self.jacobian {
            TangentJacobian::Identity => {
                *lx = wr;
                *lxx = *w;
            }
            TangentJacobian::FiniteDifference { step } => {
                let mut j = SMatrix::<f64, NDX, NDX>::zeros();
                let mut e = SVector::<f64, NDX>::zeros();
                for i in 0..NDX {
                    e[i] = step;
                    let plus = self.residual(&self.dynamics.integrate(x, &e));
                    e[i] = -step;
                    let minus = self.residual(&self.dynamics.integrate(x, &e));
                    e[i] = 0.0;
                    j.set_column(i, &((plus - minus) / (2.0 * step)));
                }
                *lx = j.tr_mul(&wr);
                *lxx = j.tr_mul(&(w * j));
            }
        }
        0.5 * r.dot(&wr)
    }
}

impl<D, const NX: usize, const NDX: usize, const NU: usize> Cost<NX, NDX, NU>
    for QuadraticCost<D, NX, NDX, NU>
where
    D: Dynamics<NX, NDX, NU>,
{
    fn stage_cost(&self, _knot: usize, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> f64 {
        let r = self.residual(x);
        let du = u - self.control_reference;
        0.5 * (r.dot(&(self.q * r)) + du.dot(&(self.r * du)))
    }

    fn stage_expansion(
        &self,
        _knot: usize,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        out: &mut StageExpansion<NDX, NU>,
    ) -> f64 {
        let state = self.state_terms(&self.q, x, &mut out.lx, &mut out.lxx);
        let du = u - self.control_reference;
        out.lu = self.r * du;
        out.luu = self.r;
        out.lux = SMatrix::zeros();
        state + 0.5 * du.dot(&out.lu)
    }

    fn terminal_cost(&self, x: &SVector<f64, NX>) -> f64 {
        let r = self.residual(x);
        0.5 * r.dot(&(self.qf * r))
    }

    fn terminal_expansion(&self, x: &SVector<f64, NX>, out: &mut TerminalExpansion<NDX>) -> f64 {
        self.state_terms(&self.qf, x, &mut out.lx, &mut out.lxx)
    }
}
