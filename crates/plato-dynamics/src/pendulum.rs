//! A torque-limited damped pendulum, `Dynamics<2, 2, 1>`: the smallest
//! non-trivial system for generic optimisers (swing-up).
//!
//! State `x = [θ, θ']`: angle in radians measured counter-clockwise from the
//! downward vertical (`θ = 0` hanging, `θ = ±π` upright) and angular rate in
//! rad/s. Control `u = [τ]`, torque at the pivot in N m, clamped into
//! `[−max_torque, max_torque]`. Continuous dynamics:
//!
//! ```text
//! m l² θ'' = τ − b θ' − m g l sin θ
//! ```
//!
//! integrated by RK4 over `dt` with `τ` held constant. The state space is
//! treated as Euclidean: the angle is **not** wrapped, so `integrate` and
//! `difference` are plain addition and subtraction (costs that want
//! periodicity should use `cos θ`, or compare with the nearest multiple of
//! 2π themselves). Jacobians are exact (analytic through the RK4 stages).

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use serde::{Deserialize, Serialize};

use crate::dynamics::Dynamics;
use crate::error::{DynamicsError, check_dt, check_sign};
use crate::rk4;

/// Parameters of [`Pendulum`]. [`Default`]: 1 kg point mass on a 1 m
/// massless rod, g = 9.81 m/s², damping 0.05 N m s, torque limit 3 N m
/// (below `m g l`, so swing-up needs pumping), dt = 0.05 s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PendulumParams {
    /// Point mass `m`, kg. Finite, > 0. Default 1.
    pub mass: f64,
    /// Rod length `l`, m. Finite, > 0. Default 1.
    pub length: f64,
    /// Gravitational acceleration `g`, m/s². Finite, ≥ 0. Default 9.81.
    pub gravity: f64,
    /// Viscous damping `b` at the pivot, N m s. Finite, ≥ 0. Default 0.05.
    pub damping: f64,
    /// Torque limit (symmetric), N m. Finite, > 0. Default 3.
    pub max_torque: f64,
    /// Control period, s. Finite, in (0, 1]. Default 0.05.
    pub dt: f64,
}

impl Default for PendulumParams {
    fn default() -> Self {
        Self {
            mass: 1.0,
            length: 1.0,
            gravity: 9.81,
            damping: 0.05,
            max_torque: 3.0,
            dt: 0.05,
        }
    }
}

impl PendulumParams {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let check = check_sign;
        check("mass", self.mass, true)?;
        check("length", self.length, true)?;
        check("gravity", self.gravity, false)?;
        check("damping", self.damping, false)?;
        check("max_torque", self.max_torque, true)?;
        check_dt(self.dt)
    }
}

/// The torque-limited pendulum (see the [module docs](self)).
///
/// ```
/// use plato_dynamics::{Dynamics, Pendulum, PendulumParams};
/// use nalgebra::{Vector1, Vector2};
///
/// let pendulum = Pendulum::new(PendulumParams::default())?;
/// // Hanging at rest with no torque stays put.
/// let x = pendulum.step(&Vector2::zeros(), &Vector1::zeros());
/// assert_eq!(x, Vector2::zeros());
/// # Ok::<(), plato_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Pendulum {
    params: PendulumParams,
    inv_ml2: f64,
    g_over_l: f64,
}

impl Pendulum {
    /// A pendulum with validated parameters.
    pub fn new(params: PendulumParams) -> Result<Self, DynamicsError> {
        params.validate()?;
        Ok(Self {
            params,
            inv_ml2: 1.0 / (params.mass * params.length * params.length),
            g_over_l: params.gravity / params.length,
        })
    }

    /// The parameters this model was built with.
    pub fn params(&self) -> &PendulumParams {
        &self.params
    }

    /// The upright equilibrium `[π, 0]` (unstable), the usual swing-up goal.
    pub fn upright() -> Vector2<f64> {
        Vector2::new(std::f64::consts::PI, 0.0)
    }

    /// Time derivative `[θ', θ'']` at state `x` under torque `u` (clamped).
    pub fn state_derivative(&self, x: &Vector2<f64>, u: &SVector<f64, 1>) -> Vector2<f64> {
        self.deriv(x, self.clamp_control(u)[0])
    }

    #[inline]
    fn deriv(&self, x: &Vector2<f64>, tau: f64) -> Vector2<f64> {
        Vector2::new(
            x[1],
            self.inv_ml2 * (tau - self.params.damping * x[1]) - self.g_over_l * x[0].sin(),
        )
    }

    /// Derivative and its Jacobians at `x` under torque `tau`.
    #[inline]
    fn deriv_jac(
        &self,
        x: &Vector2<f64>,
        tau: f64,
        a: &mut Matrix2<f64>,
        b: &mut SMatrix<f64, 2, 1>,
    ) -> Vector2<f64> {
        *a = Matrix2::new(
            0.0,
            1.0,
            -self.g_over_l * x[0].cos(),
            -self.inv_ml2 * self.params.damping,
        );
        *b = SMatrix::<f64, 2, 1>::new(0.0, self.inv_ml2);
        self.deriv(x, tau)
    }
}

impl Dynamics<2, 2, 1> for Pendulum {
    fn dt(&self) -> f64 {
        self.params.dt
    }

    fn step(&self, x: &Vector2<f64>, u: &SVector<f64, 1>) -> Vector2<f64> {
        let tau = self.clamp_control(u)[0];
        rk4::step(|z| self.deriv(z, tau), x, self.params.dt)
    }

    fn step_with_jacobians(
        &self,
        x: &Vector2<f64>,
        u: &SVector<f64, 1>,
        fx: &mut Matrix2<f64>,
        fu: &mut SMatrix<f64, 2, 1>,
    ) -> Vector2<f64> {
        let tau = self.clamp_control(u)[0];
        rk4::step_with_jacobians(
            |z, a, b| self.deriv_jac(z, tau, a, b),
            x,
            self.params.dt,
            fx,
            fu,
        )
    }

    fn integrate(&self, x: &Vector2<f64>, dx: &Vector2<f64>) -> Vector2<f64> {
        x + dx
    }

    fn difference(&self, x0: &Vector2<f64>, x1: &Vector2<f64>) -> Vector2<f64> {
        x1 - x0
    }

    fn control_lower(&self) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(-self.params.max_torque)
    }

    fn control_upper(&self) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(self.params.max_torque)
    }

    fn nominal_control(&self) -> SVector<f64, 1> {
        SVector::<f64, 1>::zeros()
    }
}
