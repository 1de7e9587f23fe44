//! Umbrella crate of the plato-rs workspace: re-exports every library crate
//! so that the examples and benches can depend on one package.
//!
//! Robotics projects that need only one piece depend on that crate directly
//! (`plato-dynamics`, `plato-ilqg`, `plato-world`, `plato-policy`,
//! `plato-algos`, `plato-experiments`).
#![warn(missing_docs)]

pub use plato_algos as algos;
pub use plato_dynamics as dynamics;
pub use plato_experiments as experiments;
pub use plato_ilqg as ilqg;
pub use plato_policy as policy;
pub use plato_world as world;
