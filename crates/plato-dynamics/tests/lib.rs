//! Integration tests of plato-dynamics (one binary, one module per topic).

mod strategies;

mod cartpole;
mod check;
mod jacobians;
mod manifold;
mod params;
mod pendulum;
mod physics;
mod robustness;
