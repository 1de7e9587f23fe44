//! Streaming machinery shared by the three scenes.

use nalgebra::{Vector2, Vector3};

use crate::canyon::{CanyonConfig, CanyonGen};
use crate::forest::{ForestConfig, ForestGen};
use crate::geometry::Obstacle;
use crate::index::ObstacleIndex;
use crate::scene::{RayHit, SignedDistance, StreamingConfig, TrackPoint};

/// SplitMix64 finaliser of `seed` combined with `k`: a deterministic,
/// platform-independent 64-bit hash.
pub(crate) fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(k.wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform number in [0, 1) from the 53 high bits of `h`.
pub(crate) fn unit_f64(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Alternating canyon / forest sections.
#[derive(Debug, Clone)]
pub(crate) struct SwitchingLayout {
    pub canyon: CanyonConfig,
    pub forest: ForestConfig,
    pub canyon_length: f64,
    pub forest_length: f64,
    pub seed: u64,
    /// Cached canyon generators of pairs 0..len (with checkpoints).
    pub canyons: Vec<CanyonGen>,
}

impl SwitchingLayout {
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

    /// Canyon generator of pair `p` (cached or computed on the fly).
    fn canyon_of(&self, p: usize) -> std::borrow::Cow<'_, CanyonGen> {
        if p < self.canyons.len() {
            return std::borrow::Cow::Borrowed(&self.canyons[p]);
        }
        let (mut q, mut y) = match self.canyons.last() {
            Some(g) => (self.canyons.len(), self.exit_y(self.canyons.len() - 1, g)),
            None => (0, 0.0),
        };
        loop {
            let g = self.make_canyon(q, y);
            if q == p {
                return std::borrow::Cow::Owned(g);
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

    fn prepare(&mut self, x_max: f64) {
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

    fn pair(&self, x: f64) -> (usize, bool) {
        let p = (x / self.period()).floor().max(0.0);
        let in_canyon = x - p * self.period() < self.canyon_length;
        (p as usize, in_canyon)
    }

    fn obstacles_in(&self, x_min: f64, x_max: f64, out: &mut Vec<Obstacle>) {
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

    fn track_point(&self, x: f64) -> TrackPoint {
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

    fn lateral_limit(&self, x: f64) -> f64 {
        if self.pair(x).1 {
            0.5 * self.canyon.width
        } else {
            self.forest.half_width
        }
    }
}

/// What generates the obstacles.
#[derive(Debug, Clone)]
pub(crate) enum Layout {
    Forest(ForestGen),
    Canyon(Box<CanyonGen>),
    Switching(Box<SwitchingLayout>),
}

impl Layout {
    pub fn prepare(&mut self, x_max: f64) {
        match self {
            Layout::Forest(_) => {}
            Layout::Canyon(g) => g.extend_checkpoints(x_max),
            Layout::Switching(s) => s.prepare(x_max),
        }
    }

    pub fn obstacles_in(&self, x_min: f64, x_max: f64, out: &mut Vec<Obstacle>) {
        match self {
            Layout::Forest(g) => g.obstacles_in(x_min, x_max, out),
            Layout::Canyon(g) => g.obstacles_in(x_min, x_max, out),
            Layout::Switching(s) => s.obstacles_in(x_min, x_max, out),
        }
    }

    pub fn track_point(&self, x: f64) -> TrackPoint {
        match self {
            Layout::Forest(g) => TrackPoint {
                y: g.y_offset,
                heading: 0.0,
            },
            Layout::Canyon(g) => g.track_point(x),
            Layout::Switching(s) => s.track_point(x),
        }
    }

    /// Half-width (m, perpendicular to the track) of the free search of
    /// [`Streamer::free_position`].
    pub fn lateral_limit(&self, x: f64) -> f64 {
        match self {
            Layout::Forest(g) => g.half_width,
            Layout::Canyon(g) => g.half_width(),
            Layout::Switching(s) => s.lateral_limit(x),
        }
    }
}

/// A layout with its streamed window and spatial index.
#[derive(Debug, Clone)]
pub(crate) struct Streamer {
    layout: Layout,
    streaming: StreamingConfig,
    index: ObstacleIndex,
    range: (f64, f64),
}

impl Streamer {
    pub fn new(layout: Layout, streaming: StreamingConfig) -> Self {
        let mut s = Self {
            layout,
            streaming,
            index: ObstacleIndex::default(),
            range: (f64::NAN, f64::NAN),
        };
        s.advance(&Vector3::zeros());
        s
    }

    pub fn advance(&mut self, position: &Vector3<f64>) {
        let x = position.x;
        if !x.is_finite() || x.abs() > 1e12 {
            return;
        }
        let chunk = self.streaming.chunk;
        let xa = ((x - self.streaming.behind) / chunk).floor() * chunk;
        let xb = ((x + self.streaming.ahead) / chunk).ceil() * chunk;
        if (xa, xb) == self.range {
            return;
        }
        self.layout.prepare(xb);
        let mut obstacles = Vec::new();
        self.layout.obstacles_in(xa, xb, &mut obstacles);
        let origin = Vector2::new(0.5 * (xa + xb), self.layout.track_point(0.5 * (xa + xb)).y);
        self.index = ObstacleIndex::new(obstacles, origin);
        self.range = (xa, xb);
    }

    pub fn streamed_range(&self) -> (f64, f64) {
        self.range
    }

    /// The streamed window as a box: every obstacle meeting `x in [xa, xb]`
    /// is indexed (the generators return all obstacles whose x extent meets
    /// the window), unbounded in y and z.
    pub fn coverage(&self) -> (Vector3<f64>, Vector3<f64>) {
        let (xa, xb) = self.range;
        (
            Vector3::new(xa, f64::NEG_INFINITY, f64::NEG_INFINITY),
            Vector3::new(xb, f64::INFINITY, f64::INFINITY),
        )
    }

    pub fn obstacles(&self) -> &[Obstacle] {
        self.index.obstacles()
    }

    pub fn obstacles_in(&self, x_min: f64, x_max: f64) -> Vec<Obstacle> {
        let mut out = Vec::new();
        if x_min.is_finite() && x_max.is_finite() && x_min <= x_max && x_max - x_min < 1e6 {
            self.layout.obstacles_in(x_min, x_max, &mut out);
        }
        out
    }

    pub fn track_point(&self, x: f64) -> TrackPoint {
        if !x.is_finite() {
            return TrackPoint {
                y: 0.0,
                heading: 0.0,
            };
        }
        self.layout.track_point(x)
    }

    pub fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        self.index.signed_distance(centre, radius)
    }

    pub fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        self.index.collides(centre, radius)
    }

    pub fn cast_ray(
        &self,
        origin: &Vector3<f64>,
        direction: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<RayHit> {
        self.index.cast_ray(origin, direction, max_distance)
    }

    pub fn cast_rays(
        &self,
        origin: &Vector3<f64>,
        directions: &[Vector3<f64>],
        max_distance: f64,
        out: &mut [Option<RayHit>],
    ) {
        self.index.cast_rays(origin, directions, max_distance, out)
    }

    pub fn free_position(&self, x: f64, height: f64, clearance: f64) -> Option<Vector3<f64>> {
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

/// Implements [`crate::Geometry`], [`crate::Track`] and
/// [`crate::ObstacleListing`] (hence [`crate::Scene`]) for a wrapper with an
/// `inner: Streamer` field.
macro_rules! impl_scene {
    ($t:ty) => {
        impl $crate::scene::Geometry for $t {
            fn signed_distance(
                &self,
                centre: &nalgebra::Vector3<f64>,
                radius: f64,
            ) -> $crate::scene::SignedDistance {
                self.inner.signed_distance(centre, radius)
            }
            fn cast_ray(
                &self,
                origin: &nalgebra::Vector3<f64>,
                direction: &nalgebra::Vector3<f64>,
                max_distance: f64,
            ) -> Option<$crate::scene::RayHit> {
                self.inner.cast_ray(origin, direction, max_distance)
            }
            fn cast_rays(
                &self,
                origin: &nalgebra::Vector3<f64>,
                directions: &[nalgebra::Vector3<f64>],
                max_distance: f64,
                out: &mut [Option<$crate::scene::RayHit>],
            ) {
                self.inner.cast_rays(origin, directions, max_distance, out)
            }
            fn collides(&self, centre: &nalgebra::Vector3<f64>, radius: f64) -> bool {
                self.inner.collides(centre, radius)
            }
            fn coverage(&self) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
                self.inner.coverage()
            }
        }
        impl $crate::scene::Track for $t {
            fn advance(&mut self, position: &nalgebra::Vector3<f64>) {
                self.inner.advance(position)
            }
            fn streamed_range(&self) -> (f64, f64) {
                self.inner.streamed_range()
            }
            fn track_point(&self, x: f64) -> $crate::scene::TrackPoint {
                self.inner.track_point(x)
            }
            fn free_position(
                &self,
                x: f64,
                height: f64,
                clearance: f64,
            ) -> Option<nalgebra::Vector3<f64>> {
                self.inner.free_position(x, height, clearance)
            }
        }
        impl $crate::scene::ObstacleListing for $t {
            fn obstacles(&self) -> &[$crate::geometry::Obstacle] {
                self.inner.obstacles()
            }
            fn obstacles_in(&self, x_min: f64, x_max: f64) -> Vec<$crate::geometry::Obstacle> {
                self.inner.obstacles_in(x_min, x_max)
            }
        }
    };
}
pub(crate) use impl_scene;
