//! Alternating canyon and forest sections along one track.

use serde::{Deserialize, Serialize};

use crate::canyon::CanyonConfig;
use crate::error::{WorldError, check_range};
use crate::forest::ForestConfig;
use crate::scene::StreamingConfig;
use crate::track::{Layout, Streamer, SwitchingLayout};

/// Switching world parameters (m).
///
/// The track repeats the pattern `[canyon_length of canyon, forest_length
/// of forest]` forever, starting with a canyon at x = 0 (so a flight sees
/// canyon, forest, canyon, ...). Canyon section `p` starts at
/// `x = p (canyon_length + forest_length)` with heading 0 at the lateral
/// position where the previous forest's centre line lies; its walls end at
/// the first joint past the section end (overshoot below one segment). A
/// forest section's band is centred on the y where the preceding canyon's
/// centre line leaves it, and keeps `forest.start_clearance` free at both
/// ends. Only the first canyon has a lead-in. The `seed` and `streaming`
/// fields of the nested configs are ignored (this config's own are used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SwitchingConfig {
    /// Shape of the canyon sections.
    pub canyon: CanyonConfig,
    /// Shape of the forest sections.
    pub forest: ForestConfig,
    /// Length of each canyon section (m), default 100, allowed [10, 1e6].
    pub canyon_length: f64,
    /// Length of each forest section (m), default 100, allowed [10, 1e6].
    pub forest_length: f64,
    /// Seed of the generator.
    pub seed: u64,
    /// Streaming window.
    pub streaming: StreamingConfig,
}

impl Default for SwitchingConfig {
    fn default() -> Self {
        Self {
            canyon: CanyonConfig::default(),
            forest: ForestConfig::default(),
            canyon_length: 100.0,
            forest_length: 100.0,
            seed: 0,
            streaming: StreamingConfig::default(),
        }
    }
}

impl SwitchingConfig {
    /// Validates every field, including the nested configs.
    pub fn validate(&self) -> Result<(), WorldError> {
        self.canyon.validate()?;
        self.forest.validate()?;
        check_range(
            "SwitchingConfig::canyon_length",
            self.canyon_length,
            10.0,
            1e6,
            false,
            "[10, 1e6] m",
        )?;
        check_range(
            "SwitchingConfig::forest_length",
            self.forest_length,
            10.0,
            1e6,
            false,
            "[10, 1e6] m",
        )?;
        self.streaming.validate()
    }
}

/// Canyon, forest, canyon, ... along one track (see [`SwitchingConfig`]).
#[derive(Debug, Clone)]
pub struct Switching {
    pub(crate) inner: Streamer,
    config: SwitchingConfig,
}

impl Switching {
    /// Validates `config` and creates the world.
    pub fn new(config: SwitchingConfig) -> Result<Self, WorldError> {
        config.validate()?;
        let layout = SwitchingLayout {
            canyon: config.canyon,
            forest: config.forest,
            canyon_length: config.canyon_length,
            forest_length: config.forest_length,
            seed: config.seed,
            canyons: Vec::new(),
        };
        let inner = Streamer::new(Layout::Switching(Box::new(layout)), config.streaming);
        Ok(Self { inner, config })
    }

    /// The configuration.
    pub fn config(&self) -> &SwitchingConfig {
        &self.config
    }

    /// Whether longitudinal coordinate `x` (m) lies in a canyon section.
    pub fn in_canyon(&self, x: f64) -> bool {
        let period = self.config.canyon_length + self.config.forest_length;
        x < 0.0 || x.rem_euclid(period) < self.config.canyon_length
    }
}
