//! Derivative checking: finite-difference Jacobians of any [`Dynamics`] and a
//! comparison metric.
//!
//! **For checking only**: [`finite_difference_jacobians`] costs
//! `4 (NDX + NU)` steps and is several hundred times slower than an analytic
//! implementation; never put it in an optimiser's hot loop.
//!
//! # Scheme
//!
//! Each column `j` of `fx` is the derivative at `t = 0` of
//! `g(t) = f(x ⊕ t e_j, u) ⊖ f(x, u)` (the tangent-space convention of
//! [`Dynamics`]), estimated with the fourth-order central stencil
//!
//! ```text
//! g'(0) ≈ (g(−2h) − 8 g(−h) + 8 g(h) − g(2h)) / (12 h),   h = eps.
//! ```
//!
//! Columns of `fu` use the same stencil on `u + t e_j` with a step scaled to
//! the control's range, `h = eps · max(1, |u_j|, |lower_j|, |upper_j|)`
//! (so a motor at 0 rad/s in a [0, 838] box is probed with the same step as
//! one at 838). The control is first clamped into the box; if the stencil
//! would leave the box (so that [`Dynamics::step`]'s clamp would flatten
//! it), a fourth-order one-sided stencil pointing into the box is used
//! instead, and `h` is reduced if needed so that `4h` fits in the box. The estimates therefore describe the smooth model
//! inside the box, which is what [`Dynamics::step_with_jacobians`] returns.
//!
//! # Metric
//!
//! [`max_relative_error`] compares entrywise with
//! `|a − b| / max(|a|, |b|, abs_floor)`: relative for entries larger than the
//! floor, absolute (scaled by `1/abs_floor`) for tiny ones, whose finite
//! difference is dominated by rounding. With the default `eps = 1e-3` the
//! stencil's truncation error is about `1e-13` times the fifth derivative
//! and its rounding error about `ε_mach |x| / eps ≈ 1e-13 |x|`. Over the
//! quadrotor's flight envelope (|p| ≤ 10 m) the largest absolute discrepancy
//! between the analytic Jacobians and this estimate is about `1e-12`, so an
//! absolute floor of `1e-6` ([`DEFAULT_ABS_FLOOR`]) makes a `1e-5` tolerance
//! mean "relative error below 1e-5, or absolute error below 1e-11 for
//! entries smaller than 1e-6" (smaller steps, such as `1e-4`, give larger
//! rounding errors: up to `1e-11` absolute).

use nalgebra::{SMatrix, SVector};

use crate::dynamics::Dynamics;
use crate::error::DynamicsError;

/// Suggested finite-difference step for [`finite_difference_jacobians`].
pub const DEFAULT_EPS: f64 = 1e-3;
/// Suggested absolute floor for [`max_relative_error`].
pub const DEFAULT_ABS_FLOOR: f64 = 1e-6;

/// The worst entry of a matrix comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntryError {
    /// `|a − b| / max(|a|, |b|, abs_floor)` at the worst entry (0 for empty
    /// matrices).
    pub error: f64,
    /// Row of the worst entry.
    pub row: usize,
    /// Column of the worst entry.
    pub col: usize,
    /// Value of the checked (analytic) matrix there.
    pub analytic: f64,
    /// Value of the reference (finite-difference) matrix there.
    pub reference: f64,
}

/// Result of [`check_jacobians`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JacobianCheck {
    /// Worst entry of `fx`.
    pub fx: EntryError,
    /// Worst entry of `fu`.
    pub fu: EntryError,
}

impl JacobianCheck {
    /// The larger of the two errors.
    pub fn max_error(&self) -> f64 {
        self.fx.error.max(self.fu.error)
    }
}

/// Worst entrywise error `|a − b| / max(|a|, |b|, abs_floor)` between
/// `analytic` and `reference` (a NaN entry counts as infinite error).
pub fn max_relative_error<const R: usize, const C: usize>(
    analytic: &SMatrix<f64, R, C>,
    reference: &SMatrix<f64, R, C>,
    abs_floor: f64,
) -> EntryError {
    let mut worst = EntryError {
        error: 0.0,
        row: 0,
        col: 0,
        analytic: 0.0,
        reference: 0.0,
    };
    for c in 0..C {
        for r in 0..R {
            let (a, b) = (analytic[(r, c)], reference[(r, c)]);
            let e = (a - b).abs() / a.abs().max(b.abs()).max(abs_floor);
            let e = if e.is_nan() { f64::INFINITY } else { e };
            if e > worst.error || (r == 0 && c == 0) {
                worst = EntryError {
                    error: e,
                    row: r,
                    col: c,
                    analytic: a,
                    reference: b,
                };
            }
        }
    }
    worst
}

fn check_positive(field: &'static str, value: f64) -> Result<(), DynamicsError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            field,
            value,
            allowed: "finite and > 0",
        })
    }
}

/// Fourth-order finite-difference estimate of the tangent-space Jacobians
/// `(fx, fu)` of `dynamics` at `(x, u)` (see the [module docs](self) for the
/// scheme). Checking only: it takes `4 (NDX + NU)` calls to `step`.
///
/// Errors: `eps` not finite and positive, or a non-finite component of `x`
/// or `u`.
pub fn finite_difference_jacobians<D, const NX: usize, const NDX: usize, const NU: usize>(
    dynamics: &D,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    eps: f64,
) -> Result<(SMatrix<f64, NDX, NDX>, SMatrix<f64, NDX, NU>), DynamicsError>
where
    D: Dynamics<NX, NDX, NU> + ?Sized,
{
    check_positive("eps", eps)?;
    if x.iter().any(|c| !c.is_finite()) {
        return Err(DynamicsError::InvalidState {
            reason: "a state component is not finite",
        });
    }
    if let Some(&bad) = u.iter().find(|c| !c.is_finite()) {
        return Err(DynamicsError::InvalidParameter {
            field: "control",
            value: bad,
            allowed: "finite",
        });
    }
    let u = dynamics.clamp_control(u);
    let f0 = dynamics.step(x, &u);

    let mut fx = SMatrix::<f64, NDX, NDX>::zeros();
    for j in 0..NDX {
        let g = |t: f64| {
            let mut dx = SVector::<f64, NDX>::zeros();
            dx[j] = t;
            dynamics.difference(&f0, &dynamics.step(&dynamics.integrate(x, &dx), &u))
        };
        let h = eps;
        let col = (g(-2.0 * h) - 8.0 * g(-h) + 8.0 * g(h) - g(2.0 * h)) / (12.0 * h);
        fx.set_column(j, &col);
    }

    let (lo, hi) = (dynamics.control_lower(), dynamics.control_upper());
    let mut fu = SMatrix::<f64, NDX, NU>::zeros();
    for j in 0..NU {
        let width = hi[j] - lo[j];
        if width.is_nan() || width <= 0.0 {
            continue; // a fixed control has no derivative to check
        }
        let g = |t: f64| {
            let mut up = u;
            up[j] += t;
            dynamics.difference(&f0, &dynamics.step(x, &up))
        };
        let scale = u[j].abs().max(lo[j].abs()).max(hi[j].abs()).max(1.0);
        let h = (eps * scale).min(width / 8.0);
        let col = if u[j] - 2.0 * h < lo[j] {
            (-25.0 * g(0.0) + 48.0 * g(h) - 36.0 * g(2.0 * h) + 16.0 * g(3.0 * h)
                - 3.0 * g(4.0 * h))
                / (12.0 * h)
        } else if u[j] + 2.0 * h > hi[j] {
            (25.0 * g(0.0) - 48.0 * g(-h) + 36.0 * g(-2.0 * h) - 16.0 * g(-3.0 * h)
                + 3.0 * g(-4.0 * h))
                / (12.0 * h)
        } else {
            (g(-2.0 * h) - 8.0 * g(-h) + 8.0 * g(h) - g(2.0 * h)) / (12.0 * h)
        };
        fu.set_column(j, &col);
    }
    Ok((fx, fu))
}

/// Compare [`Dynamics::step_with_jacobians`] against
/// [`finite_difference_jacobians`] at `(x, u)` with the metric of
/// [`max_relative_error`].
///
/// ```
/// use plato_dynamics::check::{check_jacobians, DEFAULT_ABS_FLOOR, DEFAULT_EPS};
/// use plato_dynamics::{Dynamics, Quadrotor};
/// use plato_dynamics::quadrotor::state_at_rest;
/// use nalgebra::Vector3;
///
/// let quad = Quadrotor::hummingbird();
/// let x = state_at_rest(&Vector3::zeros());
/// let report = check_jacobians(&quad, &x, &quad.hover_control(), DEFAULT_EPS, DEFAULT_ABS_FLOOR)?;
/// assert!(report.max_error() < 1e-5, "{report:?}");
/// # Ok::<(), plato_dynamics::DynamicsError>(())
/// ```
pub fn check_jacobians<D, const NX: usize, const NDX: usize, const NU: usize>(
    dynamics: &D,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    eps: f64,
    abs_floor: f64,
) -> Result<JacobianCheck, DynamicsError>
where
    D: Dynamics<NX, NDX, NU> + ?Sized,
{
    check_positive("abs_floor", abs_floor)?;
    let (fx_fd, fu_fd) = finite_difference_jacobians(dynamics, x, u, eps)?;
    let mut fx = SMatrix::<f64, NDX, NDX>::zeros();
    let mut fu = SMatrix::<f64, NDX, NU>::zeros();
    dynamics.step_with_jacobians(x, u, &mut fx, &mut fu);
    Ok(JacobianCheck {
        fx: max_relative_error(&fx, &fx_fd, abs_floor),
        fu: max_relative_error(&fu, &fu_fd, abs_floor),
    })
}
