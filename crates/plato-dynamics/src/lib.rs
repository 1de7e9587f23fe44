//! Discrete-time dynamics with exact tangent-space Jacobians.
//!
//! # Scope
//!
//! This crate provides what a trajectory optimiser needs from a model and
//! nothing else:
//!
//! * the [`Dynamics`] trait: a fixed-period step `x₊ = f(x, u)` on a state
//!   manifold, its retraction `integrate` / `difference`, control bounds and
//!   the tangent-space Jacobians `fx`, `fu`;
//! * [`Quadrotor`]: the Martin & Salaün (2010) rotor-drag quadrotor with
//!   AscTec Hummingbird parameters ([`QuadrotorParams`]), 13 states on
//!   `R³ × S³ × R⁶`, 12 tangent dimensions, 4 motor speeds, RK4 with
//!   analytic Jacobians (see [`quadrotor`] for frames, rotor layout and
//!   equations);
//! * [`Pendulum`]: a torque-limited pendulum (2 states, 1 control) and
//!   [`CartPole`]: a force-limited cart-pole (4 states, 1 control), both
//!   RK4 with exact Jacobians, for swing-up demos and tests of generic code;
//! * [`check`]: a finite-difference derivative checker for any [`Dynamics`]
//!   implementation (yours included).
//!
//! Costs, solvers, worlds and sensors live in the other `plato-*` crates.
//!
//! # Conventions
//!
//! * SI units throughout: metres, seconds, radians, rad/s, newtons, kg.
//! * Quaternions in state vectors are stored **scalar first**, `(w, x, y,
//!   z)`, and map body to world vectors. The rotation part of a tangent vector
//!   is a body-frame rotation vector: `q ⊕ dθ = q ⊗ exp(dθ/2)`.
//! * `fx = ∂(f(x ⊕ dx, u) ⊖ f(x, u))/∂dx` and `fu = ∂(f(x, u + du) ⊖
//!   f(x, u))/∂du` at zero; `step` clamps controls into the box and the
//!   Jacobians are those of the smooth model at the clamped control.
//! * Nothing in `step`, `step_with_jacobians`, `integrate` or `difference`
//!   allocates: all matrices are fixed-size nalgebra types.
//! * Bad parameters are rejected by the constructors with
//!   [`DynamicsError::InvalidParameter`] naming the field and its allowed
//!   range; `step` never produces NaN from finite input (see each model's
//!   docs for how out-of-range input is saturated), and
//!   [`Quadrotor::try_step`] / [`Quadrotor::validate_state`] report
//!   non-finite states as errors.
//!
//! # Example
//!
//! ```
//! use nalgebra::{SMatrix, Vector3};
//! use plato_dynamics::check::{check_jacobians, DEFAULT_ABS_FLOOR, DEFAULT_EPS};
//! use plato_dynamics::quadrotor::{self, state_at_rest};
//! use plato_dynamics::{Dynamics, Quadrotor, QuadrotorParams};
//!
//! let quad = Quadrotor::new(QuadrotorParams::default())?;
//! let x0 = state_at_rest(&Vector3::new(0.0, 0.0, 2.0));
//!
//! // Hover keeps the vehicle still; a left/right differential rolls it.
//! let hover = quad.hover_control();
//! assert!((quad.step(&x0, &hover) - x0).amax() < 1e-9);
//! let mut u = hover;
//! u[1] += 20.0; // left rotor faster
//! u[3] -= 20.0; // right rotor slower
//! let x1 = quad.step(&x0, &u);
//! assert!(quadrotor::angular_velocity(&x1).x > 0.0); // positive roll rate
//!
//! // One step with its 12 × 12 and 12 × 4 tangent-space Jacobians.
//! let mut fx = SMatrix::<f64, 12, 12>::zeros();
//! let mut fu = SMatrix::<f64, 12, 4>::zeros();
//! let x1j = quad.step_with_jacobians(&x0, &u, &mut fx, &mut fu);
//! assert_eq!(x1, x1j);
//!
//! // ... checked against finite differences.
//! let report = check_jacobians(&quad, &x0, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR)?;
//! assert!(report.max_error() < 1e-5);
//! # Ok::<(), plato_dynamics::DynamicsError>(())
//! ```
//!
//! Code written against the trait works for every model; for instance a
//! rollout under a fixed control sequence:
//!
//! ```
//! use nalgebra::{SVector, Vector1, Vector2};
//! use plato_dynamics::{Dynamics, Pendulum, PendulumParams};
//!
//! fn rollout<D, const NX: usize, const NDX: usize, const NU: usize>(
//!     model: &D,
//!     x0: SVector<f64, NX>,
//!     controls: &[SVector<f64, NU>],
//! ) -> SVector<f64, NX>
//! where
//!     D: Dynamics<NX, NDX, NU>,
//! {
//!     controls.iter().fold(x0, |x, u| model.step(&x, u))
//! }
//!
//! let pendulum = Pendulum::new(PendulumParams::default())?;
//! let pushed = rollout(&pendulum, Vector2::zeros(), &[Vector1::new(1.0); 10]);
//! assert!(pushed[0] > 0.0); // a positive torque turns it counter-clockwise
//! # Ok::<(), plato_dynamics::DynamicsError>(())
//! ```
#![warn(missing_docs)]

pub mod cartpole;
pub mod check;
pub mod dynamics;
pub mod error;
pub mod pendulum;
pub mod quadrotor;
mod rk4;
mod so3;

pub use cartpole::{CartPole, CartPoleParams};
pub use dynamics::Dynamics;
pub use error::DynamicsError;
pub use pendulum::{Pendulum, PendulumParams};
pub use quadrotor::{Quadrotor, QuadrotorParams};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
