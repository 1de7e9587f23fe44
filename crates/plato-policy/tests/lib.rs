//! Integration tests of plato-policy.

mod strategies;

mod dataset;
mod errors;
mod finiteness;
mod gradients;
mod io;
mod learning;
