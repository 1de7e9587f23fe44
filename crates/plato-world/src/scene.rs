//! The [`Scene`] trait and its query results.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{WorldError, check_range};
use crate::geometry::Obstacle;

/// Signed distance between a query sphere and the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedDistance {
    /// Distance (m) from the surface of the sphere to the nearest obstacle
    /// or the ground; negative when the sphere penetrates.
    pub distance: f64,
    /// Gradient of `distance` with respect to the sphere centre (unit
    /// length where defined; points away from the nearest obstacle).
    pub gradient: Vector3<f64>,
}

/// A ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance (m) along the unit ray direction to the hit point.
    pub distance: f64,
    /// Outward unit surface normal at the hit point (world frame).
    /// A ray starting inside an obstacle reports distance 0 and normal
    /// `-direction`.
    pub normal: Vector3<f64>,
}

/// How far around the vehicle obstacles are kept (m).
///
/// The streamed window is `[x - behind, x + ahead]` around the last
/// position passed to [`Scene::advance`], widened outward to multiples of
/// `chunk` so that the spatial index is rebuilt at most once per `chunk`
/// metres of travel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StreamingConfig {
    /// Distance kept behind the vehicle (m), default 10, allowed [0, 1e6].
    pub behind: f64,
    /// Distance generated ahead of the vehicle (m), default 40, allowed
    /// [0, 1e6].
    pub ahead: f64,
    /// Granularity of window updates (m), default 10, allowed (0, 1e6].
    pub chunk: f64,
}

impl Default for StreamingConfig {
    fn default() -> Self {
        Self {
            behind: 10.0,
            ahead: 40.0,
            chunk: 10.0,
        }
    }
}

impl StreamingConfig {
    /// Largest allowed value of each field (m).
    pub const MAX_LENGTH: f64 = 1e6;

    /// Checks the fields: `behind` and `ahead` in `[0, 1e6]` m, `chunk` in
    /// `(0, 1e6]` m ([`StreamingConfig::MAX_LENGTH`]). The error names the
    /// field and the allowed range; nothing is generated before this check.
    pub fn validate(&self) -> Result<(), WorldError> {
        let max = Self::MAX_LENGTH;
        check_range(
            "StreamingConfig::behind",
            self.behind,
            0.0,
            max,
            false,
            "[0, 1e6] m",
        )?;
        check_range(
            "StreamingConfig::ahead",
            self.ahead,
            0.0,
            max,
            false,
            "[0, 1e6] m",
        )?;
        check_range(
            "StreamingConfig::chunk",
            self.chunk,
            0.0,
            max,
            true,
            "(0, 1e6] m",
        )
    }
}

/// A point of the track's centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Lateral coordinate y (m) of the centre line at the requested x.
    pub y: f64,
    /// Heading of the centre line relative to +x (rad, counter-clockwise).
    pub heading: f64,
}

/// An endless obstacle world along +x.
///
/// Conventions: world frame with z up, metres; the track starts at x = 0
/// and runs along +x; the ground is the plane z = 0 and is part of every
/// query (signed distance, collision, rays). There is no ceiling.
///
/// Queries are answered from the obstacles of the streamed window (see
/// [`StreamingConfig`]); call [`Scene::advance`] with the vehicle position
/// so that the window covers the region being queried. Obstacles outside
/// the window are invisible to queries (use [`Scene::streamed_range`] to
/// check). [`Scene::free_position`] and [`Scene::obstacles_in`] do not
/// depend on the window: they regenerate the region from the seed.
pub trait Scene {
    /// Signed distance (m) from the surface of the sphere of `radius` (m)
    /// centred at `centre` to the nearest obstacle or the ground, negative
    /// when penetrating, with its gradient w.r.t. the centre.
    ///
    /// Penetration depth inside overlapping obstacles is the deepest single
    /// obstacle's (the minimum over obstacles of their signed distances).
    /// A non-finite centre, or a `radius` that is NaN, infinite or
    /// negative (not a sphere), returns distance `-inf` and gradient +z: an
    /// invalid query reads as a failure (penetration), never as a NaN
    /// distance or as free space.
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance;

    /// Whether the sphere of `radius` (m) at `centre` touches or penetrates
    /// an obstacle or the ground (distance <= 0). Non-finite centres and
    /// NaN, infinite or negative radii collide (see
    /// [`Scene::signed_distance`]).
    fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool;

    /// Closest hit of the ray `origin + t direction`, `0 <= t <= max_distance`
    /// (m), with obstacles or the ground; `direction` must be unit length.
    /// Returns `None` for non-finite input.
    fn cast_ray(
        &self,
        origin: &Vector3<f64>,
        direction: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<RayHit>;

    /// Casts several rays from one origin; `out[i]` receives the hit of
    /// `directions[i]` (extra entries of the longer slice are ignored).
    /// The default loops over [`Scene::cast_ray`].
    fn cast_rays(
        &self,
        origin: &Vector3<f64>,
        directions: &[Vector3<f64>],
        max_distance: f64,
        out: &mut [Option<RayHit>],
    ) {
        for (d, o) in directions.iter().zip(out.iter_mut()) {
            *o = self.cast_ray(origin, d, max_distance);
        }
    }

    /// Streams the world around `position`: makes sure obstacles exist over
    /// `[x - behind, x + ahead]` and drops those further behind. Cheap when
    /// the window did not move by a chunk. Non-finite positions are ignored.
    fn advance(&mut self, position: &Vector3<f64>);

    /// A deterministic collision-free point near longitudinal coordinate `x`
    /// (m) at `height` (m) with at least `clearance` (m) to every obstacle
    /// and to the ground. The search starts on the track's centre line and
    /// moves laterally in 5 cm steps (then shifts x by up to ±2 m in 25 cm
    /// steps). Independent of the streamed window. `None` when nothing
    /// fits (e.g. `height < clearance`).
    fn free_position(&self, x: f64, height: f64, clearance: f64) -> Option<Vector3<f64>>;

    /// The obstacles of the current streamed window.
    fn obstacles(&self) -> &[Obstacle];

    /// All obstacles whose x extent intersects `[x_min, x_max]`, regenerated
    /// from the seed (independent of streaming), in a canonical order. Empty
    /// for non-finite or reversed bounds and for spans of 1e6 m or more.
    fn obstacles_in(&self, x_min: f64, x_max: f64) -> Vec<Obstacle>;

    /// The x range (m) currently covered by the streamed window.
    fn streamed_range(&self) -> (f64, f64);

    /// Centre line of the track at longitudinal coordinate `x` (m).
    fn track_point(&self, x: f64) -> TrackPoint;
}
