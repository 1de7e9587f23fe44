//! Discrete-time dynamics with exact tangent-space Jacobians.
//!
//! Scope: the [`Dynamics`] trait that optimisers such as `plato-ilqg` are
//! generic over, and two implementations of it.
//!
//! PLACEHOLDER crate docs: replaced by the plato-dynamics work.
#![warn(missing_docs)]

pub mod dynamics;
pub mod error;

pub use dynamics::Dynamics;
pub use error::DynamicsError;
