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
///
/// # What a new system implements
///
/// Only [`dt`](Dynamics::dt) and
/// [`step_with_jacobians`](Dynamics::step_with_jacobians) are required.
/// The defaults are those of a vector space with unbounded controls:
/// `integrate` is `x + dx` and `difference` is `x1 − x0` (a system whose
/// state lives on a manifold, `NDX < NX`, must override both: using the
/// defaults with `NX ≠ NDX` is a compile-time error), the control box is
/// unbounded, the nominal control is zero, and `step` is
/// `step_with_jacobians` without its Jacobians (override it when the state
/// alone is cheaper).
///
/// ```
/// use nalgebra::{SMatrix, SVector, Vector1, Vector2};
/// use plato_dynamics::Dynamics;
///
/// /// A double integrator: x = [position m, velocity m/s], u = acceleration m/s².
/// struct DoubleIntegrator;
/// impl Dynamics<2, 2, 1> for DoubleIntegrator {
///     fn dt(&self) -> f64 { 0.1 }
///     fn step_with_jacobians(&self, x: &Vector2<f64>, u: &Vector1<f64>,
///         fx: &mut SMatrix<f64, 2, 2>, fu: &mut SMatrix<f64, 2, 1>) -> Vector2<f64> {
///         *fx = SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0);
///         *fu = SMatrix::<f64, 2, 1>::new(0.005, 0.1);
///         *fx * x + *fu * u
///     }
/// }
///
/// let x1 = DoubleIntegrator.step(&Vector2::zeros(), &Vector1::new(1.0));
/// assert!((x1 - Vector2::new(0.005, 0.1)).norm() < 1e-15);
/// assert_eq!(DoubleIntegrator.difference(&x1, &x1), Vector2::zeros());
/// assert_eq!(DoubleIntegrator.control_upper()[0], f64::INFINITY);
/// ```
pub trait Dynamics<const NX: usize, const NDX: usize, const NU: usize> {
    /// Control period (zero-order hold), in seconds.
    fn dt(&self) -> f64;

    /// One control period from state `x` under control `u` (clamped into the
    /// control box). Default: [`step_with_jacobians`](Dynamics::step_with_jacobians)
    /// with its Jacobians discarded.
    fn step(&self, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> SVector<f64, NX> {
        let mut fx = SMatrix::<f64, NDX, NDX>::zeros();
        let mut fu = SMatrix::<f64, NDX, NU>::zeros();
        self.step_with_jacobians(x, u, &mut fx, &mut fu)
    }

    /// One control period and the tangent-space Jacobians of the step, written
    /// into `fx` (`∂x_{k+1}/∂x_k`) and `fu` (`∂x_{k+1}/∂u_k`).
    fn step_with_jacobians(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        fx: &mut SMatrix<f64, NDX, NDX>,
        fu: &mut SMatrix<f64, NDX, NU>,
    ) -> SVector<f64, NX>;

    /// Retraction `x ⊕ dx`: the state reached from `x` along tangent vector
    /// `dx`. Default: `x + dx` (vector spaces, `NX = NDX` only).
    fn integrate(&self, x: &SVector<f64, NX>, dx: &SVector<f64, NDX>) -> SVector<f64, NX> {
        const {
            assert!(
                NX == NDX,
                "Dynamics::integrate: a state on a manifold (NDX != NX) must implement integrate"
            )
        };
        SVector::from_fn(|i, _| x[i] + dx[i])
    }

    /// Inverse retraction `x1 ⊖ x0`: the tangent vector at `x0` that leads to
    /// `x1`. Default: `x1 − x0` (vector spaces, `NX = NDX` only).
    fn difference(&self, x0: &SVector<f64, NX>, x1: &SVector<f64, NX>) -> SVector<f64, NDX> {
        const {
            assert!(
                NX == NDX,
                "Dynamics::difference: a state on a manifold (NDX != NX) must implement difference"
            )
        };
        SVector::from_fn(|i, _| x1[i] - x0[i])
    }

    /// Lower control bounds, elementwise. Default: unbounded (`−∞`).
    fn control_lower(&self) -> SVector<f64, NU> {
        SVector::repeat(f64::NEG_INFINITY)
    }

    /// Upper control bounds, elementwise. Default: unbounded (`+∞`).
    fn control_upper(&self) -> SVector<f64, NU> {
        SVector::repeat(f64::INFINITY)
    }

    /// Clamp `u` into the control box.
    fn clamp_control(&self, u: &SVector<f64, NU>) -> SVector<f64, NU> {
        u.sup(&self.control_lower()).inf(&self.control_upper())
    }

    /// A state-independent nominal control (for example hover for a
    /// multirotor, zero torque for a pendulum), used to initialise plans and
    /// as a safe fallback. Default: zero.
    fn nominal_control(&self) -> SVector<f64, NU> {
        SVector::zeros()
    }
}
