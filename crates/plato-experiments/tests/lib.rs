//! Integration tests of plato-experiments (one test binary).

mod cli;
mod common;
mod config;
mod presets;
mod records;
mod runner;
mod stats;
mod summary;
