//! Integration tests of plato-policy.

mod strategies;

mod dataset;
mod errors;
mod gradients;
mod io;
mod learning;
