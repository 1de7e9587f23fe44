//! # plato-world
//!
//! Endless, streamed, deterministic obstacle worlds for the PLATO quadrotor
//! experiments, with the geometric queries an MPC teacher needs (signed
//! distance with gradient, collision) and the sensors a learned policy sees
//! (a laser fan and a low-resolution camera).
//!
//! Scope: one streamed world type, [`World`], with three layouts (a forest,
//! a canyon, their alternation: [`WorldConfig`]) behind the object-safe
//! [`Scene`] trait; [`Sensor`]s ([`Laser`], [`Camera`]) and the
//! [`ObservationBuilder`] over the open geometric core [`Geometry`]; the
//! proprioceptive layout and its Jacobian ([`Proprioception`]); pictures
//! ([`svg::top_down`], [`camera_frame_pgm`]). Not in scope: dynamics,
//! costs, learning.
//!
//! ## Traits
//!
//! - [`Geometry`], the open core: [`Geometry::signed_distance`] of a
//!   sphere and [`Geometry::cast_ray`] of a [`Ray`] are required;
//!   [`Geometry::cast_rays`] (a [`RayFan`]), [`Geometry::collides`] (from
//!   the signed distance) and [`Geometry::coverage`] (a [`Coverage`] box,
//!   all of space by default) have defaults. The sensors and the
//!   observation builder take `&dyn Geometry`, so any shape works (example
//!   below).
//! - [`Track`]: an endless world along +x streamed around the vehicle
//!   ([`Track::advance`], [`Track::window`], [`Track::track_point`],
//!   [`Track::free_position`]).
//! - [`ObstacleListing`]: the obstacles as the closed [`Obstacle`] enum
//!   (pictures, oracle maps).
//! - [`Scene`]: `Geometry + Track + ObstacleListing`, blanket-implemented
//!   ([`World`] is one). Methods of all three can be called on `&dyn Scene`
//!   / `Box<dyn Scene>` without imports; on concrete types,
//!   `use plato_world::prelude::*;`.
//!
//! ## Conventions
//!
//! - Units: metres, radians, seconds.
//! - World frame: z up; the track starts at x = 0 and runs along +x; the
//!   ground is the plane z = 0 and counts as an obstacle in every query
//!   (signed distance, collision, rays) of the crate's worlds. There is no
//!   ceiling.
//! - Body frame: x forward, y left, z up; orientations rotate body vectors
//!   into the world frame.
//! - Obstacles are solids standing on the ground: vertical cylinders (trees)
//!   and boxes rotated about z (canyon wall segments), see [`Obstacle`].
//!
//! ## Streaming and determinism
//!
//! Obstacles are generated from the seed only: the forest per tile from
//! `(seed, tile index)` with a canonical cross-tile rule, the canyon
//! sequentially (segment k from segment k-1, with the random increment of
//! segment k a hash of `(seed, k)`), the switching world's canyon sections
//! chained through their exit points. The same seed gives the same
//! obstacles whatever the query order or advance pattern. [`Track::advance`]
//! keeps the window `[x - behind, x + ahead]` (default 10 m / 40 m, see
//! [`StreamingConfig`]; the [`StreamedWindow`]) indexed and drops the rest.
//! The sequential worlds are long but finite, so that a query costs bounded
//! work wherever it is: the canyon ends after [`MAX_CANYON_SEGMENTS`]
//! segments, the switching world after [`SwitchingConfig::section_pairs`]
//! sections (both beyond 700 km at the defaults).
//!
//! ## Sensors and the streamed window
//!
//! A ray leaving the streamed window would silently miss the obstacles
//! beyond it, so the window is exposed to the sensors as
//! [`Geometry::coverage`] (`x` in [`Track::window`], unbounded in y
//! and z) and every reading checks its whole ray fan, at full range from
//! the current pose, against it: [`Sensor::sense`] and
//! [`ObservationBuilder::build`] return [`WorldError::BeyondCoverage`]
//! (naming the range field and the range allowed from this pose) instead of
//! an incomplete reading. The check compares both ends of each ray with the
//! box; it allocates nothing and does not change the readings.
//!
//! The orientation-free guarantee is [`StreamingConfig::check_sensor_range`]:
//! with `behind` and `ahead` at least the sensor's [`Sensor::max_range`] and
//! the world advanced to the sensor's position, every reading is complete
//! in every orientation (e.g. a 360° laser of up to 10 m under the default
//! 10 m / 40 m window). A sensor longer than `behind` (the default camera:
//! 20 m) is fine looking forward but is refused when it turns to look more
//! than `behind` back.
//!
//! ## What parry3d does and what is analytic
//!
//! parry3d 0.31 works in `f32` (glam). It provides the broad phase only: a
//! [`parry3d::partitioning::Bvh`] over one AABB per obstacle, stored
//! relative to a local origin at the streamed window's centre (floating
//! origin) and inflated by [`AABB_MARGIN`] (1 mm, far above the
//! `f32` spacing of local coordinates). Single rays use its best-first
//! `Bvh::cast_ray` (SIMD slab tests), signed distances its best-first
//! `Bvh::find_best` bounded by the ground distance; collision tests, the
//! candidate gathering of [`Geometry::cast_rays`] (used by the sensors: one
//! traversal per fan, then per-ray culling by bounding circles) and the
//! penetration case use its allocation-free depth-first `Bvh::traverse`.
//! Every leaf test is an exact analytic `f64` routine (the methods of
//! [`Obstacle`], [`VerticalCylinder`] and [`WallBox`]):
//! ray–vertical-cylinder (quadratic in the horizontal plane intersected with
//! the slab `0 <= z <= height`), ray–box (slab method in the box frame),
//! point–cylinder and point–box signed distance with gradient; the ground
//! plane is analytic too. The closest hit / distance is tracked in `f64`, so
//! `f32` only ever decides which boxes to visit, conservatively. Results are
//! therefore exact to `f64` rounding at any distance from the origin (tested
//! at x = 1 km and 10 km), with no GJK phantom hits on grazing rays (tested
//! down to 1e-8 m from tangency).
//!
//! Hot queries (`signed_distance`, `collides`, `cast_ray`, `cast_rays`,
//! [`Sensor::sense`], [`ObservationBuilder::build`]) do not allocate: parry's
//! traversal stack is a fixed-size inline array (spilling only beyond depth
//! 32) and the batch buffers live on the stack. [`Track::advance`]
//! allocates when the window moves to a new chunk (about 0.1 ms per 10 m).
//!
//! ## Example: a streamed forest
//!
//! ```
//! use nalgebra::{UnitQuaternion, Vector3};
//! use plato_world::prelude::*;
//! use plato_world::{ForestConfig, Kinematics, Laser, LaserConfig, ObservationBuilder, World};
//! use rand::SeedableRng;
//!
//! let mut forest = World::new(ForestConfig { seed: 7, ..Default::default() }).unwrap();
//! // A safe start at x = 1 m, 1.5 m high, 0.5 m from every obstacle.
//! let start = forest.free_position(1.0, 1.5, 0.5).unwrap();
//! forest.advance(&start);
//! let sd = forest.signed_distance(&start, 0.23);
//! assert!(sd.distance >= 0.5 - 0.23 - 1e-9);
//!
//! let obs = ObservationBuilder::new(Laser::new(LaserConfig::default()).unwrap());
//! assert_eq!(obs.dim(), 40);
//! // The default window (10 m behind, 40 m ahead) covers the 5 m laser in
//! // every orientation.
//! forest.config().streaming().check_sensor_range(obs.sensor().max_range()).unwrap();
//! let state = Kinematics {
//!     position: start,
//!     orientation: UnitQuaternion::identity(),
//!     linear_velocity: Vector3::new(2.0, 0.0, 0.0),
//!     angular_velocity: Vector3::zeros(),
//! };
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let mut o = vec![0.0; obs.dim()];
//! obs.build(&forest, &state, &[], &mut rng, &mut o).unwrap();
//! assert!(o[10..].iter().all(|&r| (0.0..=5.0).contains(&r)));
//! ```
//!
//! ## Example: your own shapes
//!
//! The core is open: two methods make any shape readable by the sensors.
//! Here a flat world of discs (infinitely tall vertical cylinders, no
//! ground) read by a three-beam laser:
//!
//! ```
//! use nalgebra::{UnitQuaternion, Vector3};
//! use plato_world::prelude::*;
//! use plato_world::{Laser, LaserConfig, Ray, RayHit, SignedDistance};
//! use rand::SeedableRng;
//!
//! /// Discs `(x, y, radius)` in the horizontal plane (m).
//! struct Discs(Vec<[f64; 3]>);
//!
//! impl Geometry for Discs {
//!     fn signed_distance(&self, c: &Vector3<f64>, radius: f64) -> SignedDistance {
//!         let mut best = SignedDistance { distance: f64::INFINITY, gradient: Vector3::x() };
//!         for &[x, y, r] in &self.0 {
//!             let d = Vector3::new(c.x - x, c.y - y, 0.0);
//!             let n = d.norm();
//!             if n - r - radius < best.distance {
//!                 best = SignedDistance { distance: n - r - radius, gradient: d / n };
//!             }
//!         }
//!         best
//!     }
//!
//!     fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
//!         let (o, d) = (&ray.origin, &ray.direction);
//!         let mut best: Option<RayHit> = None;
//!         for &[x, y, r] in &self.0 {
//!             // |o + t d - centre|^2 = r^2 in the horizontal plane.
//!             let (ox, oy) = (o.x - x, o.y - y);
//!             let a = d.x * d.x + d.y * d.y;
//!             let b = ox * d.x + oy * d.y;
//!             let disc = b * b - a * (ox * ox + oy * oy - r * r);
//!             if a == 0.0 || disc < 0.0 {
//!                 continue;
//!             }
//!             let t = (-b - disc.sqrt()) / a;
//!             if (0.0..=ray.max_distance).contains(&t) && best.is_none_or(|h| t < h.distance) {
//!                 let p = ray.at(t);
//!                 let normal = Vector3::new(p.x - x, p.y - y, 0.0) / r;
//!                 best = Some(RayHit { distance: t, normal });
//!             }
//!         }
//!         best
//!     }
//! }
//!
//! let world = Discs(vec![[3.0, 0.0, 1.0]]);
//! assert!(!world.collides(&Vector3::zeros(), 0.5)); // the default, from the distance
//! let laser = Laser::new(LaserConfig { beams: 3, ..Default::default() }).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut ranges = [0.0; 3];
//! let level = UnitQuaternion::identity();
//! laser.sense(&world, &Vector3::zeros(), &level, &mut rng, &mut ranges).unwrap();
//! // Right and left see nothing within 5 m; straight ahead the disc at 2 m.
//! assert_eq!(ranges, [5.0, 2.0, 5.0]);
//! ```
#![warn(missing_docs)]

mod canyon;
mod coverage;
mod error;
mod forest;
mod geometry;
mod hash;
mod index;
mod layout;
mod observation;
mod pictures;
mod proprioception;
mod ray;
mod scene;
mod sensors;
mod streaming;
mod switching;
mod world;

pub use canyon::{CanyonConfig, MAX_CANYON_SEGMENTS};
pub use coverage::{Coverage, StreamedWindow};
pub use error::WorldError;
pub use forest::{ForestConfig, RSA_ATTEMPTS_PER_AREA, SPACING_RATIO, TILE_LENGTH_IN_SPACINGS};
pub use geometry::{Obstacle, VerticalCylinder, WallBox};
pub use index::{AABB_MARGIN, BATCH_CANDIDATES, ObstacleIndex};
pub use observation::ObservationBuilder;
pub use pictures::{camera_frame_pgm, svg};
pub use proprioception::{Kinematics, Proprioception, ProprioceptiveNoise};
pub use ray::{Ray, RayFan, RayHit};
pub use scene::{Geometry, ObstacleListing, Scene, SignedDistance, Track, TrackPoint};
pub use sensors::{
    AnySensor, Camera, CameraConfig, Laser, LaserConfig, Sensor, SensorConfig, gaussian,
};
pub use streaming::StreamingConfig;
pub use switching::SwitchingConfig;
pub use world::{World, WorldConfig};

/// The traits whose methods are called on concrete worlds and sensors:
/// `use plato_world::prelude::*;`. (On `&dyn Scene` and `Box<dyn Scene>`
/// the methods of [`Geometry`], [`Track`] and [`ObstacleListing`] are
/// callable without it.)
pub mod prelude {
    pub use crate::scene::{Geometry, ObstacleListing, Scene, Track};
    pub use crate::sensors::Sensor;
}

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
