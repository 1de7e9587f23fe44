//! A force-limited cart-pole, `Dynamics<4, 4, 1>`: an underactuated swing-up
//! benchmark for generic optimisers.
//!
//! State `x = [s, θ, s', θ']`: cart position along the rail (m), pole angle
//! (rad) measured counter-clockwise from the downward vertical (`θ = 0`
//! hanging, `θ = ±π` upright), and their rates (m/s, rad/s). Control
//! `u = [f]`, horizontal force on the cart in N, clamped into
//! `[−max_force, max_force]`. The pole is a massless rod of length `l`
//! carrying a point mass `m_p`; the cart has mass `m_c`; no friction, no rail
//! limits. The equations of motion
//!
//! ```text
//! (m_c + m_p) s'' + m_p l (θ'' cos θ − θ'² sin θ) = f
//! m_p l s'' cos θ + m_p l² θ'' + m_p g l sin θ = 0
//! ```
//!
//! solve to
//!
//! ```text
//! s''  = (f + m_p sin θ (l θ'² + g cos θ)) / (m_c + m_p sin² θ)
//! θ''  = (−f cos θ − m_p l θ'² sin θ cos θ − (m_c + m_p) g sin θ)
//!        / (l (m_c + m_p sin² θ))
//! ```
//!
//! integrated with RK4 over `dt` (zero-order hold on `f`), with exact
//! Jacobians. The state space is Euclidean (angles not wrapped), as for
//! [`crate::Pendulum`].

use nalgebra::{SMatrix, SVector, Vector4};
use serde::{Deserialize, Serialize};

use crate::dynamics::Dynamics;
use crate::error::{DynamicsError, check_dt, check_sign};
use crate::rk4;

/// Parameters of [`CartPole`]. [`Default`]: 1 kg cart, 0.1 kg pole mass on a
/// 0.5 m rod, g = 9.81 m/s², force limit 10 N, dt = 0.02 s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CartPoleParams {
    /// Cart mass `m_c`, kg. Finite, > 0. Default 1.
    pub cart_mass: f64,
    /// Point mass at the end of the pole `m_p`, kg. Finite, > 0. Default 0.1.
    pub pole_mass: f64,
    /// Pole length `l` (pivot to point mass), m. Finite, > 0. Default 0.5.
    pub pole_length: f64,
    /// Gravitational acceleration `g`, m/s². Finite, ≥ 0. Default 9.81.
    pub gravity: f64,
    /// Force limit (symmetric), N. Finite, > 0. Default 10.
    pub max_force: f64,
    /// Control period, s. Finite, in (0, 1]. Default 0.02.
    pub dt: f64,
}

impl Default for CartPoleParams {
    fn default() -> Self {
        Self {
            cart_mass: 1.0,
            pole_mass: 0.1,
            pole_length: 0.5,
            gravity: 9.81,
            max_force: 10.0,
            dt: 0.02,
        }
    }
}

impl CartPoleParams {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let check = check_sign;
        check("cart_mass", self.cart_mass, true)?;
        check("pole_mass", self.pole_mass, true)?;
        check("pole_length", self.pole_length, true)?;
        check("gravity", self.gravity, false)?;
        check("max_force", self.max_force, true)?;
        check_dt(self.dt)
    }
}

/// The force-limited cart-pole (see the [module docs](self)).
///
/// ```
/// use plato_dynamics::{CartPole, CartPoleParams, Dynamics};
/// use nalgebra::{Vector1, Vector4};
///
/// let cp = CartPole::new(CartPoleParams::default())?;
/// // Pushing the cart right from rest accelerates it right and swings the
/// // hanging pole back (negative θ rate).
/// let x = cp.step(&Vector4::zeros(), &Vector1::new(5.0));
/// assert!(x[2] > 0.0 && x[3] < 0.0);
/// # Ok::<(), plato_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CartPole {
    params: CartPoleParams,
}

impl CartPole {
    /// A cart-pole with validated parameters.
    pub fn new(params: CartPoleParams) -> Result<Self, DynamicsError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters this model was built with.
    pub fn params(&self) -> &CartPoleParams {
        &self.params
    }

    /// The upright equilibrium `[0, π, 0, 0]` (unstable), the swing-up goal.
    pub fn upright() -> Vector4<f64> {
        Vector4::new(0.0, std::f64::consts::PI, 0.0, 0.0)
    }

    /// Time derivative `[s', θ', s'', θ'']` at state `x` under force `u`
    /// (clamped).
    pub fn state_derivative(&self, x: &Vector4<f64>, u: &SVector<f64, 1>) -> Vector4<f64> {
        let mut a = SMatrix::<f64, 4, 4>::zeros();
        let mut b = SMatrix::<f64, 4, 1>::zeros();
        self.deriv_jac(x, self.clamp_control(u)[0], &mut a, &mut b)
    }

    #[inline]
    fn deriv(&self, x: &Vector4<f64>, f: f64) -> Vector4<f64> {
        let p = &self.params;
        let (mc, mp, l, g) = (p.cart_mass, p.pole_mass, p.pole_length, p.gravity);
        let (s, c) = x[1].sin_cos();
        let w = x[3];
        let d = mc + mp * s * s;
        let n1 = f + mp * s * (l * w * w + g * c);
        let n2 = -f * c - mp * l * w * w * c * s - (mc + mp) * g * s;
        Vector4::new(x[2], x[3], n1 / d, n2 / (l * d))
    }

    /// Derivative and its Jacobians at `x` under force `f`.
    #[inline]
    fn deriv_jac(
        &self,
        x: &Vector4<f64>,
        f: f64,
        a: &mut SMatrix<f64, 4, 4>,
        b: &mut SMatrix<f64, 4, 1>,
    ) -> Vector4<f64> {
        let p = &self.params;
        let (mc, mp, l, g) = (p.cart_mass, p.pole_mass, p.pole_length, p.gravity);
        let (s, c) = x[1].sin_cos();
        let w = x[3];
        let d = mc + mp * s * s;
        let n1 = f + mp * s * (l * w * w + g * c);
        let n2 = -f * c - mp * l * w * w * c * s - (mc + mp) * g * s;
        let dd = 2.0 * mp * s * c; // ∂d/∂θ
        let cc = c * c - s * s; // cos 2θ
        let dn1 = mp * (c * l * w * w + g * cc); // ∂n1/∂θ
        let dn2 = f * s - mp * l * w * w * cc - (mc + mp) * g * c; // ∂n2/∂θ
        let inv_d = 1.0 / d;
        a.fill(0.0);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 1)] = (dn1 - n1 * dd * inv_d) * inv_d;
        a[(2, 3)] = 2.0 * mp * s * l * w * inv_d;
        a[(3, 1)] = (dn2 - n2 * dd * inv_d) * inv_d / l;
        a[(3, 3)] = -2.0 * mp * w * c * s * inv_d;
        *b = SMatrix::<f64, 4, 1>::new(0.0, 0.0, inv_d, -c * inv_d / l);
        Vector4::new(x[2], x[3], n1 * inv_d, n2 * inv_d / l)
    }
}

impl Dynamics<4, 4, 1> for CartPole {
    fn dt(&self) -> f64 {
        self.params.dt
    }

    fn step(&self, x: &Vector4<f64>, u: &SVector<f64, 1>) -> Vector4<f64> {
        let f = self.clamp_control(u)[0];
        rk4::step(|z| self.deriv(z, f), x, self.params.dt)
    }

    fn step_with_jacobians(
        &self,
        x: &Vector4<f64>,
        u: &SVector<f64, 1>,
        fx: &mut SMatrix<f64, 4, 4>,
        fu: &mut SMatrix<f64, 4, 1>,
    ) -> Vector4<f64> {
        let f = self.clamp_control(u)[0];
        rk4::step_with_jacobians(
            |z, a, b| self.deriv_jac(z, f, a, b),
            x,
            self.params.dt,
            fx,
            fu,
        )
    }

    fn integrate(&self, x: &Vector4<f64>, dx: &Vector4<f64>) -> Vector4<f64> {
        x + dx
    }

    fn difference(&self, x0: &Vector4<f64>, x1: &Vector4<f64>) -> Vector4<f64> {
        x1 - x0
    }

    fn control_lower(&self) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(-self.params.max_force)
    }

    fn control_upper(&self) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(self.params.max_force)
    }

    fn nominal_control(&self) -> SVector<f64, 1> {
        SVector::<f64, 1>::zeros()
    }
}
