//! Integration tests of plato-experiments (one test binary).

mod claims;
mod cli;
mod common;
mod config;
mod kill;
mod lambda_rule;
mod lock;
mod presets;
mod records;
mod replay;
mod report;
mod runner;
mod shard;
mod summary;
