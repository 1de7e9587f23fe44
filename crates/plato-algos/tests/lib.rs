//! Integration tests of plato-algos (one test binary; modules per topic),
//! on a small robot of their own: nothing here knows the quadrotor.

mod common;
mod config;
mod custom_method;
mod roles;
mod seeds;
mod stats;
