//! Integration tests of plato-experiments (one test binary).

mod claims;
mod cli;
mod common;
mod config;
mod kill;
mod presets;
mod records;
mod runner;
mod shard;
mod stats;
mod summary;
