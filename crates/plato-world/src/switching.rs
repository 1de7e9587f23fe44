//! Alternating canyon and forest sections along one track.

use std::borrow::Cow;
use std::sync::OnceLock;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::canyon::{CanyonConfig, CanyonGen, MAX_CANYON_SEGMENTS};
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
///
/// Like the canyon ([`MAX_CANYON_SEGMENTS`]), the track is long but finite:
/// each canyon section starts where the previous one left off, so reaching
/// section `p` means generating every section before it. The pattern
/// therefore repeats [`SwitchingConfig::section_pairs`] times, so that all
/// canyon sections together have at most [`MAX_CANYON_SEGMENTS`] random
/// segments (7,410 pairs, about 1.48e6 m, at the defaults). Past
/// [`SwitchingConfig::end_x`] there are no obstacles and the centre line
/// keeps the last forest's y with heading 0: the cost of a query is bounded
/// wherever the vehicle is (the first query past the stored sections walks
/// the remaining ones once).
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

    /// Upper bound on the random segments of one canyon section: the
    /// centre line advances at least `segment_length · cos(max_heading)`
    /// along x per segment.
    fn segments_per_section(&self) -> f64 {
        let c = &self.canyon;
        (self.canyon_length / (c.segment_length * c.max_heading.cos())).ceil()
    }

    /// Number of (canyon, forest) pairs along the track: the most whose
    /// canyon sections together have at most [`MAX_CANYON_SEGMENTS`] random
    /// segments, at least 1.
    pub fn section_pairs(&self) -> usize {
        let pairs = (MAX_CANYON_SEGMENTS as f64 / self.segments_per_section()).floor();
        if pairs.is_finite() {
            (pairs as usize).max(1)
        } else {
            1
        }
    }

    /// End of the last forest section (m): no obstacles beyond it.
    pub fn end_x(&self) -> f64 {
        self.section_pairs() as f64 * self.period()
    }

    /// Whether longitudinal coordinate `x` (m) lies in a canyon section (or
    /// in the lead-in before x = 0); false past [`SwitchingConfig::end_x`].
    pub fn in_canyon(&self, x: f64) -> bool {
        x < 0.0 || (x < self.end_x() && x.rem_euclid(self.period()) < self.canyon_length)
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
    /// Number of (canyon, forest) pairs ([`SwitchingConfig::section_pairs`]).
    pairs: usize,
    /// Cached canyon generators of pairs 0..len (with checkpoints), at most
    /// `pairs`.
    canyons: Vec<CanyonGen>,
    /// Centre-line y past the last section (computed once, on demand).
    end_y: OnceLock<f64>,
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
            pairs: config.section_pairs(),
            canyons: Vec::new(),
            end_y: OnceLock::new(),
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

    /// Canyon generator of pair `p < pairs` (cached or computed on the fly
    /// from the last cached one).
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

    /// Caches the canyon sections up to the one after `x_max` (m), at most
    /// all of them.
    pub fn prepare(&mut self, x_max: f64) {
        let p_max = (x_max / self.period()).floor().max(0.0) as usize + 1;
        let p_max = p_max.min(self.pairs - 1);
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

    /// Pair of `x` (m) and whether `x` is in its canyon section; `None`
    /// past the last pair.
    fn pair(&self, x: f64) -> Option<(usize, bool)> {
        let p = (x / self.period()).floor().max(0.0);
        let in_canyon = x - p * self.period() < self.canyon_length;
        let p = p as usize;
        (p < self.pairs).then_some((p, in_canyon))
    }

    /// Centre-line y past the last pair: where the last canyon leaves it.
    fn end_y(&self) -> f64 {
        *self.end_y.get_or_init(|| {
            let p = self.pairs - 1;
            self.exit_y(p, &self.canyon_of(p))
        })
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
        for p in p0..=p1.min(self.pairs - 1) {
            self.canyon_of(p).obstacles_in(x_min, x_max, out);
            self.forest_of(p).obstacles_in(x_min, x_max, out);
        }
    }

    pub fn track_point(&self, x: f64) -> TrackPoint {
        match self.pair(x) {
            Some((p, true)) => self.canyon_of(p).track_point(x),
            Some((p, false)) => TrackPoint {
                y: self.exit_y(p, &self.canyon_of(p)),
                heading: 0.0,
            },
            None => TrackPoint {
                y: self.end_y(),
                heading: 0.0,
            },
        }
    }

    /// Half-width (m) of the free-position search at `x`.
    pub fn lateral_limit(&self, x: f64) -> f64 {
        match self.pair(x) {
            Some((_, true)) => 0.5 * self.canyon.width,
            _ => self.forest.half_width,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::canyon::SEGMENTS_WALKED;

    /// Canyon segments walked so far by this thread.
    fn walked() -> u64 {
        SEGMENTS_WALKED.with(|n| n.get())
    }

    /// Issue 20: a query at x = 1e9 m used to generate every section up to
    /// there (5e6 pairs, about 1e9 segments, over 30 s). Now it walks at
    /// most the bounded sections once (each walk of a section also re-walks
    /// at most one checkpoint interval to find its exit), and the queries
    /// after it are answered from the cached end without walking.
    #[test]
    fn a_query_at_1e9_m_walks_a_bounded_number_of_segments() {
        let cfg = SwitchingConfig::default();
        let bound = 2 * MAX_CANYON_SEGMENTS as u64;
        let mut layout = SwitchingLayout::new(&cfg);
        let before = walked();
        let far = layout.track_point(1e9);
        let first = walked() - before;
        assert!(
            first > MAX_CANYON_SEGMENTS as u64 / 2 && first <= bound,
            "{first}"
        );
        let before = walked();
        assert_eq!(layout.track_point(2e9), far);
        assert_eq!(layout.lateral_limit(1e9), cfg.forest.half_width);
        let mut out = Vec::new();
        layout.obstacles_in(1e9 - 10.0, 1e9 + 10.0, &mut out);
        assert!(out.is_empty());
        assert_eq!(walked(), before);
        // Streaming there stores every section once, within the same bound.
        let before = walked();
        layout.prepare(1e9 + 40.0);
        assert_eq!(layout.canyons.len(), cfg.section_pairs());
        assert!(walked() - before <= bound, "{}", walked() - before);
        let before = walked();
        layout.prepare(2e9);
        assert_eq!(layout.track_point(1e9), far);
        assert_eq!(walked(), before);
    }

    /// The section bound holds for short, default and long sections: all
    /// sections together have at most `MAX_CANYON_SEGMENTS` random segments
    /// (a single section is itself capped by the canyon's own bound), and a
    /// generated section has no more than the bound assumes.
    #[test]
    fn sections_stay_within_the_segment_budget() {
        let d = SwitchingConfig::default();
        let steep = CanyonConfig {
            max_heading: 1.5,
            max_heading_change: 0.2,
            ..d.canyon
        };
        for cfg in [
            d,
            SwitchingConfig {
                canyon_length: 10.0,
                ..d
            },
            SwitchingConfig {
                canyon_length: 1e6,
                ..d
            },
            SwitchingConfig { canyon: steep, ..d },
        ] {
            cfg.validate().unwrap();
            let pairs = cfg.section_pairs();
            let per = cfg.segments_per_section();
            assert!(pairs == 1 || pairs as f64 * per <= MAX_CANYON_SEGMENTS as f64);
            if per < 1e4 {
                let layout = SwitchingLayout::new(&cfg);
                let before = walked();
                let _ = layout.make_canyon(1, 0.0);
                // Checkpoints are stored every 64 segments: the last batch
                // may run past the section end.
                assert!((walked() - before) as f64 <= per + 64.0);
            }
        }
    }
}
