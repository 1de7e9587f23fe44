//! Presets: every experiment of the paper's Section VI as a TOML file at two
//! scales, compiled into the crate (`presets/<scale>/<name>.toml`).
//!
//! | preset | paper | world, sensor | methods (paper scale) |
//! |---|---|---|---|
//! | `canyon_laser` | Fig. 3a | canyon, laser | PLATO λ=10, supervised, DAgger ×4, coaching ×4 (λ=10) |
//! | `canyon_camera` | Fig. 3b | canyon, camera | same |
//! | `switching_camera` | Fig. 3c | canyon (first half of training) → forest, camera | same |
//! | `forest_laser` | Fig. 3d | forest, laser | same |
//! | `forest_camera` | Fig. 3e | forest, camera | same |
//! | `forest_laser_commands` | Fig. 3f | forest, laser + velocity commands | same |
//! | `lambda_sensitivity` | Fig. 4 | forest, camera | PLATO λ ∈ {1, 3, 10, 30, 100} (quick: {1, 10, 100}) |
//! | `full_state_vs_observation` | Fig. 5a | forest, laser vs full state + local map | PLATO λ=10, both observations |
//! | `mpc_gps_forest` | Fig. 5b | forest, laser | PLATO λ=10 reset-free and on MPC-GPS's episodes, MPC-GPS λ=10; 4 conditions (quick: 2) |
//!
//! Scales: [`Scale::Paper`] is the paper's protocol (10 seeds, 10
//! iterations of 2 minutes, 20 evaluation flights capped at 60 s; the cap
//! is this crate's choice, the paper's figures give one per domain);
//! [`Scale::Quick`] is small enough for a laptop (2 seeds, 4 iterations of
//! 20 s, 6 evaluation flights capped at 20 s, fewer methods: PLATO,
//! supervised, DAgger 1-0, coaching 1-0; `forest_camera`, the main example,
//! has PLATO, DAgger 1-0 and supervised with 4 seeds, 5 iterations of 30 s
//! and 8 evaluation flights capped at 30 s). Output folders:
//! `results/<name>` (quick) and `results/<name>_paper` (paper).
//!
//! Choices where the paper is silent, each made on tuning seeds (from
//! 1000, never the reported 0-9) with the configs in docs/experiments/:
//! the KL weight λ = 10 for every preset, by the paper's own rule (raise λ
//! until the teacher's task cost rises; `cargo run --release --example
//! experiment -- --lambda-rule results/tune_lambda_scan` after running
//! `docs/experiments/tuning/lambda_scan.toml` on the forest with the laser:
//! λ = 10 raises it by 4 %, λ = 15 by 10 %, λ = 20 by 19 %); the same λ
//! for coaching; the evaluation cap; the noise levels (control 5 rad/s,
//! quaternion 0.01, velocities 0.05, laser 0.05 m, camera 0.01). The
//! switching preset switches by training iteration: the canyon at 6 m/s
//! for the first half of training, then the forest at 2 m/s (see
//! `ExperimentConfig::trainer_config`). The TOML files are the source of
//! the presets (edit them directly).

use crate::config::{Experiment, ExperimentConfig};
use crate::error::ExperimentError;

/// Size of a preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scale {
    /// Small: minutes on a laptop.
    Quick,
    /// The paper's protocol: hours to days.
    Paper,
}

impl Scale {
    /// `quick` or `paper`.
    pub fn name(self) -> &'static str {
        match self {
            Scale::Quick => "quick",
            Scale::Paper => "paper",
        }
    }
}

/// A preset: a name and its TOML text at both scales.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Preset {
    /// Name, e.g. `forest_camera`.
    pub name: &'static str,
    /// The paper's figure.
    pub figure: &'static str,
    quick: &'static str,
    paper: &'static str,
}

impl Preset {
    /// The TOML text at `scale`.
    pub fn text(&self, scale: Scale) -> &'static str {
        match scale {
            Scale::Quick => self.quick,
            Scale::Paper => self.paper,
        }
    }

    /// Parses the preset at `scale` (without validating).
    ///
    /// # Errors
    /// [`ExperimentError::Parse`] (a broken preset; tested not to happen).
    pub fn config(&self, scale: Scale) -> Result<ExperimentConfig, ExperimentError> {
        ExperimentConfig::from_toml_str(
            self.text(scale),
            &format!("preset {} ({})", self.name, scale.name()),
        )
    }

    /// Parses and resolves the preset at `scale`.
    ///
    /// # Errors
    /// As [`ExperimentConfig::resolve`] (tested not to happen).
    pub fn load(&self, scale: Scale) -> Result<Experiment, ExperimentError> {
        self.config(scale)?.resolve()
    }
}

macro_rules! preset {
    ($name:literal, $figure:literal) => {
        Preset {
            name: $name,
            figure: $figure,
            quick: include_str!(concat!("../presets/quick/", $name, ".toml")),
            paper: include_str!(concat!("../presets/paper/", $name, ".toml")),
        }
    };
}

/// Every preset, in the paper's order.
pub const PRESETS: &[Preset] = &[
    preset!("canyon_laser", "Fig. 3a"),
    preset!("canyon_camera", "Fig. 3b"),
    preset!("switching_camera", "Fig. 3c"),
    preset!("forest_laser", "Fig. 3d"),
    preset!("forest_camera", "Fig. 3e"),
    preset!("forest_laser_commands", "Fig. 3f"),
    preset!("lambda_sensitivity", "Fig. 4"),
    preset!("full_state_vs_observation", "Fig. 5a"),
    preset!("mpc_gps_forest", "Fig. 5b"),
];

/// The preset called `name`.
///
/// # Errors
/// [`ExperimentError::UnknownPreset`] listing the available names.
pub fn preset(name: &str) -> Result<&'static Preset, ExperimentError> {
    PRESETS
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| ExperimentError::UnknownPreset {
            name: name.to_string(),
            available: PRESETS
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// Loads and resolves preset `name` at `scale`.
///
/// # Errors
/// As [`preset`] and [`Preset::load`].
pub fn load_preset(name: &str, scale: Scale) -> Result<Experiment, ExperimentError> {
    preset(name)?.load(scale)
}
