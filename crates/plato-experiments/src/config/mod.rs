//! Experiment configuration: the TOML schema, its validation, and its
//! resolution into one `plato-algos` trainer configuration per method.
//!
//! See the [crate documentation](crate) for the schema with an example file.
//!
//! Submodules by concept: the file schema (`schema`), seeds (`seeds`),
//! parsing with short errors and shape checks (`parse`), the `[trainer]`
//! overlay (`overlay`) and the resolution into an [`Experiment`]
//! (`resolve`). Everything public is re-exported here and at the crate root.

use std::path::PathBuf;

use plato_algos::Method;
use plato_quadrotor::TrainerConfig;
use serde::Serialize;

mod overlay;
mod parse;
mod resolve;
mod schema;
mod seeds;

pub use parse::MAX_ECHO_CHARS;
pub use schema::{
    EvaluationSpec, ExperimentConfig, MethodSpec, NoiseSpec, ObservationChoice, SensorKind,
    WorldKind,
};
pub use seeds::SeedSpec;

/// Largest number of seeds (training runs per method).
pub const MAX_SEEDS: usize = 10_000;
/// Largest number of methods in one experiment.
pub const MAX_METHODS: usize = 64;
/// Largest KL weight `λ` (as `plato-algos`).
pub const MAX_LAMBDA: f64 = plato_algos::MAX_LAMBDA;

/// One method of an experiment, fully resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Arm {
    /// Unique name (records, tables, plots).
    pub label: String,
    /// The method.
    pub method: Method,
    /// Its trainer configuration (validated).
    pub trainer: TrainerConfig,
}

/// A validated experiment: methods with their trainer configurations, seeds
/// and output folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The file it came from.
    pub config: ExperimentConfig,
    /// The methods, in file order.
    pub arms: Vec<Arm>,
    /// The seeds, in file order.
    pub seeds: Vec<u64>,
    /// The output folder.
    pub output: PathBuf,
}

/// FNV-1a, 64 bits (stable across platforms and Rust versions).
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
