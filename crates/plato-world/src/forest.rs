//! Forest of vertical cylinders.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{WorldError, check_non_negative, check_range};
use crate::geometry::{Obstacle, VerticalCylinder};
use crate::hash::mix;
use crate::streaming::StreamingConfig;

/// Ratio (mean nearest-neighbour distance) / (minimum spacing) of the
/// forest's point process (random sequential adsorption with
/// [`RSA_ATTEMPTS_PER_AREA`] candidates per `min_spacing^2`, tiles of
/// [`TILE_LENGTH_IN_SPACINGS`] minimum spacings). Calibrated once on a
/// 30 m x 4 km band for 10 seeds (trees at least 5 m inside the band) and
/// checked by the test suite; the
/// process is scale-invariant, so the ratio holds for any spacing.
pub const SPACING_RATIO: f64 = 1.1517;

/// Candidates drawn per tile, per `min_spacing^2` of tile area.
pub const RSA_ATTEMPTS_PER_AREA: f64 = 2.0;

/// Tile length along x, in minimum spacings.
pub const TILE_LENGTH_IN_SPACINGS: f64 = 4.5;

/// Forest parameters. Lengths in metres.
///
/// Trees are solid vertical cylinders of `radius` and `height` whose centres
/// fill the band `|y| <= half_width`, `x >= start_clearance`, with mean
/// nearest-neighbour centre distance `mean_spacing`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ForestConfig {
    /// Trunk radius (m), default 0.5, allowed (0, 100].
    pub radius: f64,
    /// Mean nearest-neighbour centre distance (m), default 2.5; must be at
    /// least `2 radius * SPACING_RATIO` so that the minimum spacing
    /// (`mean_spacing / SPACING_RATIO`) is not below the diameter.
    pub mean_spacing: f64,
    /// Half-width (m) of the forested band around the centre line, default
    /// 15, allowed (0, 1e4].
    pub half_width: f64,
    /// Trunk height (m), default 10, allowed (0, 1e4].
    pub height: f64,
    /// No tree centre lies at x < `start_clearance` (m), default 5
    /// (also applied before the end of a forest section in
    /// a switching world, see [`crate::SwitchingConfig`]).
    pub start_clearance: f64,
    /// Seed of the generator.
    pub seed: u64,
    /// Streaming window.
    pub streaming: StreamingConfig,
}

impl Default for ForestConfig {
    fn default() -> Self {
        Self {
            radius: 0.5,
            mean_spacing: 2.5,
            half_width: 15.0,
            height: 10.0,
            start_clearance: 5.0,
            seed: 0,
            streaming: StreamingConfig::default(),
        }
    }
}

impl ForestConfig {
    /// Validates every field (see the field docs for the ranges).
    pub fn validate(&self) -> Result<(), WorldError> {
        check_range(
            "ForestConfig::radius",
            self.radius,
            0.0,
            100.0,
            true,
            "(0, 100] m",
        )?;
        let lo = 2.0 * self.radius * SPACING_RATIO;
        if !(self.mean_spacing.is_finite() && self.mean_spacing >= lo && self.mean_spacing <= 1e3) {
            return Err(WorldError::InvalidParameter {
                field: "ForestConfig::mean_spacing",
                value: self.mean_spacing,
                allowed: format!(
                    "[2 radius x {SPACING_RATIO} = {lo}, 1000] m (minimum spacing not below the diameter)"
                ),
            });
        }
        check_range(
            "ForestConfig::half_width",
            self.half_width,
            0.0,
            1e4,
            true,
            "(0, 1e4] m",
        )?;
        check_range(
            "ForestConfig::height",
            self.height,
            0.0,
            1e4,
            true,
            "(0, 1e4] m",
        )?;
        check_non_negative(
            "ForestConfig::start_clearance",
            self.start_clearance,
            "[0, inf) m",
        )?;
        self.streaming.validate()
    }

    /// Minimum centre spacing (m) used by the generator:
    /// `mean_spacing / SPACING_RATIO`.
    pub fn min_spacing(&self) -> f64 {
        self.mean_spacing / SPACING_RATIO
    }
}

/// Deterministic tree generator for one forest section.
///
/// Tiles of length `T` along x are filled by random sequential adsorption
/// (candidates uniform in the tile, accepted when no accepted centre is
/// closer than the minimum spacing). Cross-tile conflicts follow a canonical
/// rule: even tiles are filled on their own; odd tiles reject candidates
/// conflicting with their two even neighbours. Every tile therefore depends
/// only on `(seed, tile index)` and its neighbours, never on query order.
#[derive(Debug, Clone)]
pub(crate) struct ForestGen {
    pub radius: f64,
    pub height: f64,
    pub min_spacing: f64,
    pub half_width: f64,
    pub tile_length: f64,
    pub attempts: usize,
    pub seed: u64,
    /// Section start (world x) and lateral offset of the band centre.
    pub x_start: f64,
    pub y_offset: f64,
    /// Clear length at the start (and end) of the section.
    pub clearance: f64,
    /// Section length (infinite for a pure forest).
    pub length: f64,
}

impl ForestGen {
    /// The endless forest of `cfg` (seed `cfg.seed`), its band centred on
    /// y = 0 from x = 0.
    pub fn endless(cfg: &ForestConfig) -> Self {
        Self::new(cfg, cfg.seed, 0.0, 0.0, f64::INFINITY)
    }

    pub fn new(cfg: &ForestConfig, seed: u64, x_start: f64, y_offset: f64, length: f64) -> Self {
        let min_spacing = cfg.min_spacing();
        let tile_length = TILE_LENGTH_IN_SPACINGS * min_spacing;
        let area = tile_length * 2.0 * cfg.half_width;
        let attempts =
            (RSA_ATTEMPTS_PER_AREA * area / (min_spacing * min_spacing)).round() as usize;
        Self {
            radius: cfg.radius,
            height: cfg.height,
            min_spacing,
            half_width: cfg.half_width,
            tile_length,
            attempts: attempts.max(1),
            seed,
            x_start,
            y_offset,
            clearance: cfg.start_clearance,
            length,
        }
    }

    /// Tile count of the section (tiles with index >= this are empty).
    fn tile_count(&self) -> i64 {
        if self.length.is_finite() {
            (self.length / self.tile_length).ceil() as i64
        } else {
            i64::MAX
        }
    }

    /// Centres (section-local x, band-local y) of even tile `t`, or the
    /// accepted candidates of odd tile `t` given its neighbours.
    fn raw_tile(&self, t: i64, neighbours: &[[f64; 2]], out: &mut Vec<[f64; 2]>) {
        out.clear();
        if t < 0 || t >= self.tile_count() {
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(mix(self.seed, t as u64));
        let d2 = self.min_spacing * self.min_spacing;
        let x0 = t as f64 * self.tile_length;
        for _ in 0..self.attempts {
            let x = x0 + rng.random::<f64>() * self.tile_length;
            let y = (2.0 * rng.random::<f64>() - 1.0) * self.half_width;
            let ok = |q: &[f64; 2]| (q[0] - x).powi(2) + (q[1] - y).powi(2) >= d2;
            if out.iter().all(ok) && neighbours.iter().all(ok) {
                out.push([x, y]);
            }
        }
    }

    /// Final tree centres of tile `t` (section-local), appended to `out`.
    fn tile(&self, t: i64, out: &mut Vec<[f64; 2]>) {
        let mut pts = Vec::new();
        if t.rem_euclid(2) == 0 {
            self.raw_tile(t, &[], &mut pts);
        } else {
            let mut nb = Vec::new();
            let mut tmp = Vec::new();
            for n in [t - 1, t + 1] {
                self.raw_tile(n, &[], &mut tmp);
                nb.extend_from_slice(&tmp);
            }
            self.raw_tile(t, &nb, &mut pts);
        }
        let lo = self.clearance;
        let hi = self.length - self.clearance;
        out.extend(pts.into_iter().filter(|p| p[0] >= lo && p[0] <= hi));
    }

    pub fn cylinder(&self, p: [f64; 2]) -> VerticalCylinder {
        VerticalCylinder {
            x: self.x_start + p[0],
            y: self.y_offset + p[1],
            radius: self.radius,
            height: self.height,
        }
    }

    /// Trees whose x extent meets `[x_min, x_max]` (world x).
    pub fn obstacles_in(&self, x_min: f64, x_max: f64, out: &mut Vec<Obstacle>) {
        let lo = x_min - self.x_start - self.radius;
        let hi = x_max - self.x_start + self.radius;
        if hi < 0.0 || lo > self.length {
            return;
        }
        let t0 = (lo.max(0.0) / self.tile_length).floor() as i64;
        let t1 = (hi.min(self.length.min(1e15)) / self.tile_length).floor() as i64;
        let mut pts = Vec::new();
        for t in t0..=t1 {
            pts.clear();
            self.tile(t, &mut pts);
            for p in &pts {
                let c = self.cylinder(*p);
                if c.x + c.radius >= x_min && c.x - c.radius <= x_max {
                    out.push(Obstacle::Cylinder(c));
                }
            }
        }
    }
}
