//! The world traits and their query results.
//!
//! - [`Geometry`]: the open geometric core (signed distance of a sphere,
//!   ray casts, collision). Sensors need nothing else; implement it for
//!   any shape (see the crate-level example).
//! - [`Track`]: an endless world along +x streamed around the vehicle
//!   (window, centre line, free positions).
//! - [`ObstacleListing`]: the world's obstacles as the crate's closed
//!   [`Obstacle`] enum (pictures, oracle maps).
//! - [`Scene`]: all three, implemented automatically (blanket impl) for
//!   every type that has them; `&dyn Scene` and `Box<dyn Scene + Send +
//!   Sync>` are what the trainer holds.

use nalgebra::Vector3;

use crate::coverage::{Coverage, StreamedWindow};
use crate::geometry::Obstacle;
use crate::ray::{Ray, RayFan, RayHit};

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

/// A point of the track's centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Lateral coordinate y (m) of the centre line at the requested x.
    pub y: f64,
    /// Heading of the centre line relative to +x (rad, counter-clockwise).
    pub heading: f64,
}

/// The open geometric core of a world: the queries a sensor or a cost
/// function makes.
///
/// Conventions: world frame, metres. What counts as an obstacle is up to
/// the implementation (the crate's worlds include the ground plane z = 0
/// in every query). Two methods are required, [`Geometry::signed_distance`]
/// and [`Geometry::cast_ray`]; the batched [`Geometry::cast_rays`] and
/// [`Geometry::collides`] default to them, and [`Geometry::coverage`]
/// defaults to all of space. Object safe: usable as `&dyn Geometry`, and
/// every `&dyn Scene` coerces to it.
///
/// Implement it for your own shapes (discs in a plane, planes, any parry3d
/// shape through its `project_point` and `cast_ray_and_get_normal`) to
/// read them with the crate's sensors: see the crate-level example.
pub trait Geometry {
    /// Signed distance (m) from the surface of the sphere of `radius` (m)
    /// centred at `centre` to the nearest obstacle, negative when
    /// penetrating, with its gradient w.r.t. the centre.
    ///
    /// The crate's worlds: the ground counts as an obstacle; penetration
    /// depth inside overlapping obstacles is the deepest single obstacle's
    /// (the minimum over obstacles of their signed distances). A
    /// non-finite centre, or a `radius` that is NaN, infinite or negative
    /// (not a sphere), returns distance `-inf` and gradient +z: an invalid
    /// query reads as a failure (penetration), never as a NaN distance or
    /// as free space.
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance;

    /// Closest hit of the segment of `ray` (`origin + t direction`,
    /// `0 <= t <= max_distance`, m) with an obstacle; the direction must be
    /// unit length. The crate's worlds return `None` for non-finite input
    /// and, for a ray starting inside an obstacle or below the ground,
    /// distance 0 with normal `-direction`.
    fn cast_ray(&self, ray: &Ray) -> Option<RayHit>;

    /// Casts every ray of `fan`; `out[i]` receives the hit of
    /// `fan.directions[i]` (extra entries of the longer slice are ignored).
    /// The default loops over [`Geometry::cast_ray`]; the crate's worlds
    /// override it with one broad-phase traversal per fan (same results).
    fn cast_rays(&self, fan: &RayFan<'_>, out: &mut [Option<RayHit>]) {
        for (ray, o) in fan.rays().zip(out.iter_mut()) {
            *o = self.cast_ray(&ray);
        }
    }

    /// Whether the sphere of `radius` (m) at `centre` touches or penetrates
    /// an obstacle. The default is `signed_distance(centre, radius).distance
    /// <= 0`, a NaN distance counting as a collision; the crate's worlds
    /// override it with an early-exit search (same answer; non-finite
    /// centres and NaN, infinite or negative radii collide).
    fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        let distance = self.signed_distance(centre, radius).distance;
        distance.is_nan() || distance <= 0.0
    }

    /// The box inside which the queries see every obstacle: a ray segment
    /// or a sphere inside it is answered exactly. The default is
    /// [`Coverage::everywhere`], right for any geometry that holds all of
    /// its obstacles. The crate's streamed worlds return their window
    /// ([`StreamedWindow::coverage`]: `x` in [`Track::window`], unbounded in
    /// y and z): an obstacle outside it is invisible. The sensors check
    /// their ray fans against it and report
    /// [`WorldError::BeyondCoverage`](crate::WorldError::BeyondCoverage)
    /// instead of silently missing obstacles.
    fn coverage(&self) -> Coverage {
        Coverage::everywhere()
    }
}

/// An endless world along +x, streamed around the vehicle.
///
/// Conventions: world frame with z up, metres; the track starts at x = 0
/// and runs along +x.
///
/// The geometric queries ([`Geometry`]) are answered from the obstacles of
/// the streamed window (see [`StreamingConfig`](crate::StreamingConfig)); call [`Track::advance`]
/// with the vehicle position so that the window covers the region being
/// queried. Obstacles outside the window are invisible to queries (see
/// [`Track::window`] and [`Geometry::coverage`]; the sensors refuse
/// to read past it). [`Track::free_position`] does not depend on the
/// window: it regenerates the region from the seed.
pub trait Track {
    /// Streams the world around `position`: makes sure obstacles exist over
    /// `[x - behind, x + ahead]` and drops those further behind. Cheap when
    /// the window did not move by a chunk. Non-finite positions are ignored.
    fn advance(&mut self, position: &Vector3<f64>);

    /// The x range (m) currently covered by the streamed window.
    fn window(&self) -> StreamedWindow;

    /// Centre line of the track at longitudinal coordinate `x` (m).
    fn track_point(&self, x: f64) -> TrackPoint;

    /// A deterministic collision-free point near longitudinal coordinate `x`
    /// (m) at `height` (m) with at least `clearance` (m) to every obstacle
    /// and to the ground. The search starts on the track's centre line and
    /// moves laterally in 5 cm steps (then shifts x by up to ±2 m in 25 cm
    /// steps). Independent of the streamed window. `None` when nothing
    /// fits (e.g. `height < clearance`).
    fn free_position(&self, x: f64, height: f64, clearance: f64) -> Option<Vector3<f64>>;
}

/// The obstacles of a world as the crate's closed [`Obstacle`] enum, for
/// pictures ([`crate::svg::top_down`]) and oracle maps.
///
/// Kept out of [`Geometry`] so that the core stays open to any shape, and
/// out of [`Track`] so that a streamed world of other shapes need not
/// express them as [`Obstacle`]s.
pub trait ObstacleListing {
    /// The obstacles the geometric queries currently see (for a streamed
    /// world: those of the streamed window).
    fn obstacles(&self) -> &[Obstacle];

    /// All obstacles whose x extent intersects `[x_min, x_max]`, regenerated
    /// from the seed (independent of streaming), in a canonical order. Empty
    /// for non-finite or reversed bounds and for spans of 1e6 m or more.
    fn obstacles_in(&self, x_min: f64, x_max: f64) -> Vec<Obstacle>;
}

/// An endless obstacle world along +x: [`Geometry`] + [`Track`] +
/// [`ObstacleListing`].
///
/// Implemented automatically for every type with the three (there is
/// nothing else to implement); the crate's streamed [`crate::World`] (a
/// forest, a canyon or their alternation) is one. Object safe:
/// `&dyn Scene` and `Box<dyn Scene + Send + Sync>` call the methods of all
/// three traits without importing them, and coerce to `&dyn Geometry`
/// (what the sensors take). Calling them on a concrete type needs the
/// traits in scope: `use plato_world::prelude::*;`.
///
/// Conventions of the crate's worlds: world frame with z up, metres; the
/// track starts at x = 0 and runs along +x; the ground is the plane z = 0
/// and is part of every query (signed distance, collision, rays). There is
/// no ceiling.
pub trait Scene: Geometry + Track + ObstacleListing {}

impl<T: Geometry + Track + ObstacleListing + ?Sized> Scene for T {}
