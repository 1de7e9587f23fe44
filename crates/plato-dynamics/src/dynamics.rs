//! The [`Dynamics`] trait: discrete-time systems on a manifold with
//! tangent-space Jacobians.

use nalgebra::{SMatrix, SVector};

/// A discrete-time controlled system `x_{k+1} = f(x_k, u_k)` with a fixed
/// control period, whose state may live on a manifold (for example a unit
/// quaternion) and is linearised in a tangent space of dimension `NDX`.
///
/// Const parameters: `NX` is the dimension of the stored state, `NDX` the
/// dimension of its tangent space (`NDX <= NX`; equal for a vector space) and
/// `NU` the number of controls.
///
/// # Conventions
///
/// * `integrate(x, dx)` is the retraction `x ⊕ dx`; `difference(x0, x1)`
///   is its inverse `x1 ⊖ x0`, so `integrate(x0, difference(x0, x1)) == x1`
///   and `difference(x, integrate(x, dx)) == dx` for small `dx`.
/// * The Jacobians returned by [`Dynamics::step_with_jacobians`] are those of
///   `(dx, du) ↦ f(x ⊕ dx, u + du) ⊖ f(x, u)` at `(0, 0)`: `fx` is
///   `NDX × NDX` and `fu` is `NDX × NU`.
/// * Controls are plain vectors with box bounds
///   [`Dynamics::control_lower`]..=[`Dynamics::control_upper`]; `step`
///   clamps controls into those bounds before use, and the Jacobian `fu` is
///   that of the unclamped model, evaluated at the clamped control (the
///   clamp's own zero derivative is not applied, so `fu` does not vanish at a
///   bound; callers such as an optimiser keep their controls inside the box
///   themselves).
/// * [`Dynamics::step_with_jacobians`] returns exactly the state
///   [`Dynamics::step`] returns for the same input.
/// * [`crate::check::check_jacobians`] tests an implementation against
///   finite differences in this tangent-space convention.
///
/// Implementations must not allocate in `step`, `step_with_jacobians`,
/// `integrate` or `difference`: they sit in optimiser hot loops.
pub trait Dynamics<const NX: usize, const NDX: usize, const NU: usize> {
    /// Control period (zero-order hold), in seconds.
    fn dt(&self) -> f64;

    /// One control period from state `x` under control `u` (clamped into the
    /// control box).
    fn step(&self, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> SVector<f64, NX>;

    /// One control period and the tangent-space Jacobians of the step, written
    /// into `fx` (`∂x_{k+1}/∂x_k`) and `fu` (`∂x_{k+1}/∂u_k`).
    fn step_with_jacobians(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        fx: &mut SMatrix<f64, NDX, NDX>,
        fu: &mut SMatrix<f64, NDX, NU>,
    ) -> SVector<f64, NX>;

    /// Retraction `x ⊕ dx`: the state reached from `x` along tangent vector `dx`.
    fn integrate(&self, x: &SVector<f64, NX>, dx: &SVector<f64, NDX>) -> SVector<f64, NX>;

    /// Inverse retraction `x1 ⊖ x0`: the tangent vector at `x0` that leads to `x1`.
    fn difference(&self, x0: &SVector<f64, NX>, x1: &SVector<f64, NX>) -> SVector<f64, NDX>;

    /// Lower control bounds, elementwise.
    fn control_lower(&self) -> SVector<f64, NU>;

    /// Upper control bounds, elementwise.
    fn control_upper(&self) -> SVector<f64, NU>;

    /// Clamp `u` into the control box.
    fn clamp_control(&self, u: &SVector<f64, NU>) -> SVector<f64, NU> {
        u.sup(&self.control_lower()).inf(&self.control_upper())
    }

    /// A state-independent nominal control (for example hover for a
    /// multirotor, zero torque for a pendulum), used to initialise plans and
    /// as a safe fallback.
    fn nominal_control(&self) -> SVector<f64, NU>;
}
