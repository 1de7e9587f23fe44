//! The streamed world: a layout (forest, canyon or their alternation) with
//! its window of indexed obstacles around the vehicle.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::canyon::{CanyonConfig, CanyonGen};
use crate::coverage::{Coverage, StreamedWindow};
use crate::error::WorldError;
use crate::forest::{ForestConfig, ForestGen};
use crate::geometry::Obstacle;
use crate::index::ObstacleIndex;
use crate::layout::Layout;
use crate::ray::{Ray, RayFan, RayHit};
use crate::scene::{Geometry, ObstacleListing, Scene, SignedDistance, Track, TrackPoint};
use crate::streaming::StreamingConfig;
use crate::switching::{SwitchingConfig, SwitchingLayout};

/// Any of the three worlds, as configuration (serde-friendly).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WorldConfig {
    /// A forest.
    Forest(ForestConfig),
    /// A canyon.
    Canyon(CanyonConfig),
    /// Canyon / forest alternation.
    Switching(SwitchingConfig),
}

impl WorldConfig {
    /// Validates every field of the world's configuration.
    pub fn validate(&self) -> Result<(), WorldError> {
        match self {
            WorldConfig::Forest(c) => c.validate(),
            WorldConfig::Canyon(c) => c.validate(),
            WorldConfig::Switching(c) => c.validate(),
        }
    }

    /// The streaming window of the world.
    pub fn streaming(&self) -> &StreamingConfig {
        match self {
            WorldConfig::Forest(c) => &c.streaming,
            WorldConfig::Canyon(c) => &c.streaming,
            WorldConfig::Switching(c) => &c.streaming,
        }
    }

    /// Validates and builds the world, as the object the trainer holds.
    pub fn build(&self) -> Result<Box<dyn Scene + Send + Sync>, WorldError> {
        Ok(Box::new(World::new(*self)?))
    }
}

impl From<ForestConfig> for WorldConfig {
    fn from(c: ForestConfig) -> Self {
        WorldConfig::Forest(c)
    }
}

impl From<CanyonConfig> for WorldConfig {
    fn from(c: CanyonConfig) -> Self {
        WorldConfig::Canyon(c)
    }
}

impl From<SwitchingConfig> for WorldConfig {
    fn from(c: SwitchingConfig) -> Self {
        WorldConfig::Switching(c)
    }
}

/// An endless world along +x, streamed around the vehicle: a forest
/// ([`ForestConfig`]), a canyon ([`CanyonConfig`]) or their alternation
/// ([`SwitchingConfig`]).
///
/// Implements [`Geometry`], [`Track`] and [`ObstacleListing`], hence
/// [`Scene`]. The queries of [`Geometry`] see the obstacles of the window
/// kept by [`Track::advance`] ([`Track::window`], see [`StreamingConfig`]);
/// [`Track::free_position`] and [`ObstacleListing::obstacles_in`]
/// regenerate from the seed.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    layout: Layout,
    index: ObstacleIndex,
    window: StreamedWindow,
}

impl World {
    /// Validates `config` (a [`WorldConfig`] or one of the three world
    /// configs) and creates the world; obstacles are streamed around x = 0
    /// until [`Track::advance`] is called.
    pub fn new(config: impl Into<WorldConfig>) -> Result<Self, WorldError> {
        let config = config.into();
        config.validate()?;
        let layout = match &config {
            WorldConfig::Forest(c) => Layout::Forest(ForestGen::endless(c)),
            WorldConfig::Canyon(c) => Layout::Canyon(Box::new(CanyonGen::endless(c))),
            WorldConfig::Switching(c) => Layout::Switching(Box::new(SwitchingLayout::new(c))),
        };
        let mut world = Self {
            config,
            layout,
            index: ObstacleIndex::default(),
            window: StreamedWindow {
                x_min: f64::NAN,
                x_max: f64::NAN,
            },
        };
        world.advance(&Vector3::zeros());
        Ok(world)
    }

    /// The configuration.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }
}

impl Geometry for World {
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        self.index.signed_distance(centre, radius)
    }

    fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        self.index.cast_ray(ray)
    }

    fn cast_rays(&self, fan: &RayFan<'_>, out: &mut [Option<RayHit>]) {
        self.index.cast_rays(fan, out)
    }

    fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        self.index.collides(centre, radius)
    }

    /// The streamed window: every obstacle meeting `x in [x_min, x_max]` is
    /// indexed (the generators return all obstacles whose x extent meets
    /// the window), unbounded in y and z.
    fn coverage(&self) -> Coverage {
        self.window.coverage()
    }
}

impl Track for World {
    fn advance(&mut self, position: &Vector3<f64>) {
        let x = position.x;
        if !x.is_finite() || x.abs() > 1e12 {
            return;
        }
        let streaming = self.config.streaming();
        let chunk = streaming.chunk;
        let xa = ((x - streaming.behind) / chunk).floor() * chunk;
        let xb = ((x + streaming.ahead) / chunk).ceil() * chunk;
        let window = StreamedWindow {
            x_min: xa,
            x_max: xb,
        };
        if window == self.window {
            return;
        }
        self.layout.prepare(xb);
        let mut obstacles = Vec::new();
        self.layout.obstacles_in(xa, xb, &mut obstacles);
        let origin = Vector2::new(0.5 * (xa + xb), self.layout.track_point(0.5 * (xa + xb)).y);
        self.index = ObstacleIndex::new(obstacles, origin);
        self.window = window;
    }

    fn window(&self) -> StreamedWindow {
        self.window
    }

    fn track_point(&self, x: f64) -> TrackPoint {
        if !x.is_finite() {
            return TrackPoint {
                y: 0.0,
                heading: 0.0,
            };
        }
        self.layout.track_point(x)
    }

    fn free_position(&self, x: f64, height: f64, clearance: f64) -> Option<Vector3<f64>> {
        if !(x.is_finite() && height.is_finite() && clearance.is_finite())
            || clearance < 0.0
            || height < clearance
            || x.abs() > 1e12
        {
            return None;
        }
        const DX: f64 = 0.25;
        const DY: f64 = 0.05;
        const MAX_SHIFT: i32 = 8;
        let span = MAX_SHIFT as f64 * DX + clearance + 1.0;
        let obstacles = self.obstacles_in(x - span, x + span);
        let free = |p: &Vector3<f64>| {
            obstacles
                .iter()
                .all(|o| o.signed_distance(p).0 >= clearance)
        };
        for j in 0..=(2 * MAX_SHIFT) {
            let shift = if j % 2 == 1 { (j + 1) / 2 } else { -(j / 2) };
            let xx = x + shift as f64 * DX;
            let tp = self.layout.track_point(xx);
            let limit = (self.layout.lateral_limit(xx) - clearance).max(0.0) / tp.heading.cos();
            let n = (limit / DY).floor() as i64;
            for i in 0..=(2 * n) {
                let k = if i % 2 == 1 { (i + 1) / 2 } else { -(i / 2) };
                let p = Vector3::new(xx, tp.y + k as f64 * DY, height);
                if free(&p) {
                    return Some(p);
                }
            }
        }
        None
    }
}

impl ObstacleListing for World {
    fn obstacles(&self) -> &[Obstacle] {
        self.index.obstacles()
    }

    fn obstacles_in(&self, x_min: f64, x_max: f64) -> Vec<Obstacle> {
        let mut out = Vec::new();
        if x_min.is_finite() && x_max.is_finite() && x_min <= x_max && x_max - x_min < 1e6 {
            self.layout.obstacles_in(x_min, x_max, &mut out);
        }
        out
    }
}
