//! Integration tests of plato-experiments (one test binary).

mod claims;
mod cli;
mod common;
mod config;
mod presets;
mod runner;
mod stats;
mod summary;
