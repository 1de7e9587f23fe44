//! Umbrella crate of the plato-rs workspace: re-exports every library crate
//! so that the examples and benches can depend on one package.
//!
//! Robotics projects that need only one piece depend on that crate directly
//! (`plato-dynamics`, `plato-ilqg`, `plato-world`, `plato-policy`,
//! `plato-algos`, `plato-quadrotor`, `plato-experiments`).
//!
//! ```
//! use plato::dynamics::{Dynamics, Quadrotor};
//! use plato::dynamics::quadrotor::{position, state_at_rest};
//! use nalgebra::Vector3;
//!
//! // Hover speeds hold a level Hummingbird in place for one control period.
//! let quad = Quadrotor::hummingbird();
//! let x0 = state_at_rest(&Vector3::new(0.0, 0.0, 1.0));
//! let x1 = quad.step(&x0, &quad.hover_control());
//! assert!((position(&x1) - position(&x0)).norm() < 1e-9);
//! ```
#![warn(missing_docs)]

pub use plato_algos as algos;
pub use plato_dynamics as dynamics;
pub use plato_experiments as experiments;
pub use plato_ilqg as ilqg;
pub use plato_policy as policy;
pub use plato_quadrotor as quadrotor;
pub use plato_world as world;
