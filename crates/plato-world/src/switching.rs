//! Alternating canyon and forest sections along one track.

use std::borrow::Cow;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::canyon::{CanyonConfig, CanyonGen};
use crate::error::{WorldError, check_range};
use crate::forest::{ForestConfig, ForestGen};
use crate::geometry::Obstacle;
use crate::hash::mix;
use crate::scene::TrackPoint;
use crate::streaming::StreamingConfig;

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

    /// Length (m) of one canyon section and the forest section after it.
    pub fn period(&self) -> f64 {
        self.canyon_length + self.forest_length
    }

    /// Whether longitudinal coordinate `x` (m) lies in a canyon section (or
    /// in the lead-in before x = 0).
    pub fn in_canyon(&self, x: f64) -> bool {
        x < 0.0 || x.rem_euclid(self.period()) < self.canyon_length
    }
}

/// The generator of a switching world: canyon sections chained through
/// their exit points, forest sections between them.
#[derive(Debug, Clone)]
pub(crate) struct SwitchingLayout {
    canyon: CanyonConfig,
    forest: ForestConfig,
    canyon_length: f64,
    forest_length: f64,
    seed: u64,
    /// Cached canyon generators of pairs 0..len (with checkpoints).
    canyons: Vec<CanyonGen>,
}

impl SwitchingLayout {
    /// The layout of a validated `config`.
    pub fn new(config: &SwitchingConfig) -> Self {
        Self {
            canyon: config.canyon,
            forest: config.forest,
            canyon_length: config.canyon_length,
            forest_length: config.forest_length,
            seed: config.seed,
            canyons: Vec::new(),
        }
    }

    fn period(&self) -> f64 {
        self.canyon_length + self.forest_length
    }

    fn make_canyon(&self, p: usize, start_y: f64) -> CanyonGen {
        let x0 = p as f64 * self.period();
        let lead = if p == 0 { self.canyon.lead_in } else { 0.0 };
        let mut g = CanyonGen::new(
            &self.canyon,
            mix(self.seed, 2 * p as u64),
            Vector2::new(x0, start_y),
            lead,
            x0 + self.canyon_length,
        );
        g.extend_checkpoints(f64::INFINITY);
        g
    }

    fn exit_y(&self, p: usize, g: &CanyonGen) -> f64 {
        g.track_point(p as f64 * self.period() + self.canyon_length)
            .y
    }

    /// Canyon generator of pair `p` (cached or computed on the fly from the
    /// last cached one).
    fn canyon_of(&self, p: usize) -> Cow<'_, CanyonGen> {
        if p < self.canyons.len() {
            return Cow::Borrowed(&self.canyons[p]);
        }
        let (mut q, mut y) = match self.canyons.last() {
            Some(g) => (self.canyons.len(), self.exit_y(self.canyons.len() - 1, g)),
            None => (0, 0.0),
        };
        loop {
            let g = self.make_canyon(q, y);
            if q == p {
                return Cow::Owned(g);
            }
            y = self.exit_y(q, &g);
            q += 1;
        }
    }

    fn forest_of(&self, p: usize) -> ForestGen {
        let canyon = self.canyon_of(p);
        let y = self.exit_y(p, &canyon);
        ForestGen::new(
            &self.forest,
            mix(self.seed, 2 * p as u64 + 1),
            p as f64 * self.period() + self.canyon_length,
            y,
            self.forest_length,
        )
    }

    /// Caches the canyon sections up to the one after `x_max` (m).
    pub fn prepare(&mut self, x_max: f64) {
        let p_max = (x_max / self.period()).floor().max(0.0) as usize + 1;
        while self.canyons.len() <= p_max {
            let p = self.canyons.len();
            let y = match self.canyons.last() {
                Some(g) => self.exit_y(p - 1, g),
                None => 0.0,
            };
            let g = self.make_canyon(p, y);
            self.canyons.push(g);
        }
    }

    /// Pair of `x` (m) and whether `x` is in its canyon section.
    fn pair(&self, x: f64) -> (usize, bool) {
        let p = (x / self.period()).floor().max(0.0);
        let in_canyon = x - p * self.period() < self.canyon_length;
        (p as usize, in_canyon)
    }

    pub fn obstacles_in(&self, x_min: f64, x_max: f64, out: &mut Vec<Obstacle>) {
        let reach = 0.5 * self.canyon.width * 1.5
            + self.canyon.wall_thickness
            + self.canyon.segment_length
            + 2.0;
        let p0 = ((x_min - reach) / self.period()).floor().max(0.0) as usize;
        if x_max < -self.canyon.lead_in - reach {
            return;
        }
        let p1 = (x_max / self.period()).floor().max(0.0) as usize;
        for p in p0..=p1 {
            self.canyon_of(p).obstacles_in(x_min, x_max, out);
            self.forest_of(p).obstacles_in(x_min, x_max, out);
        }
    }

    pub fn track_point(&self, x: f64) -> TrackPoint {
        let (p, in_canyon) = self.pair(x);
        let canyon = self.canyon_of(p);
        if in_canyon {
            canyon.track_point(x)
        } else {
            TrackPoint {
                y: self.exit_y(p, &canyon),
                heading: 0.0,
            }
        }
    }

    /// Half-width (m) of the free-position search at `x`.
    pub fn lateral_limit(&self, x: f64) -> f64 {
        if self.pair(x).1 {
            0.5 * self.canyon.width
        } else {
            self.forest.half_width
        }
    }
}
