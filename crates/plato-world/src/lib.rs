//! # plato-world
//!
//! Endless, streamed, deterministic obstacle worlds for the PLATO quadrotor
//! experiments, with the geometric queries an MPC teacher needs (signed
//! distance with gradient, collision) and the sensors a learned policy sees
//! (a laser fan and a low-resolution camera).
//!
//! Scope: three worlds ([`Forest`], [`Canyon`], [`Switching`]) behind the
//! object-safe [`Scene`] trait; [`Sensor`]s ([`Laser`], [`Camera`]) and the
//! [`ObservationBuilder`]; pictures ([`svg::top_down`],
//! [`camera_frame_pgm`]). Not in scope: dynamics, costs, learning.
//!
//! ## Conventions
//!
//! - Units: metres, radians, seconds.
//! - World frame: z up; the track starts at x = 0 and runs along +x; the
//!   ground is the plane z = 0 and counts as an obstacle in every query
//!   (signed distance, collision, rays). There is no ceiling.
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
//! segment k a hash of `(seed, k)`). The same seed gives the same obstacles
//! whatever the query order or advance pattern. [`Scene::advance`] keeps the
//! window `[x - behind, x + ahead]` (default 10 m / 40 m, see
//! [`StreamingConfig`]) indexed and drops the rest.
//!
//! ## What parry3d does and what is analytic
//!
//! parry3d 0.31 works in `f32` (glam). It provides the broad phase only: a
//! [`parry3d::partitioning::Bvh`] over one AABB per obstacle, stored
//! relative to a local origin at the streamed window's centre (floating
//! origin) and inflated by [`index::AABB_MARGIN`] (1 mm, far above the
//! `f32` spacing of local coordinates). Single rays use its best-first
//! `Bvh::cast_ray` (SIMD slab tests), signed distances its best-first
//! `Bvh::find_best` bounded by the ground distance; collision tests, the
//! candidate gathering of [`Scene::cast_rays`] (used by the sensors: one
//! traversal per fan, then per-ray culling by bounding circles) and the
//! penetration case use its allocation-free depth-first `Bvh::traverse`.
//! Every leaf test is an exact analytic `f64` routine ([`geometry`]):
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
//! 32) and the batch buffers live on the stack. [`Scene::advance`]
//! allocates when the window moves to a new chunk (about 0.1 ms per 10 m).
//!
//! ## Example
//!
//! ```
//! use nalgebra::{UnitQuaternion, Vector3};
//! use plato_world::{
//!     Forest, ForestConfig, Kinematics, Laser, LaserConfig, ObservationBuilder, Scene,
//! };
//! use rand::SeedableRng;
//!
//! let mut forest = Forest::new(ForestConfig { seed: 7, ..Default::default() }).unwrap();
//! // A safe start at x = 1 m, 1.5 m high, 0.5 m from every obstacle.
//! let start = forest.free_position(1.0, 1.5, 0.5).unwrap();
//! forest.advance(&start);
//! let sd = forest.signed_distance(&start, 0.23);
//! assert!(sd.distance >= 0.5 - 0.23 - 1e-9);
//!
//! let obs = ObservationBuilder::new(Laser::new(LaserConfig::default()).unwrap());
//! assert_eq!(obs.dim(), 40);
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
#![warn(missing_docs)]

pub mod canyon;
pub mod error;
pub mod forest;
pub mod geometry;
pub mod index;
pub mod pictures;
pub mod scene;
pub mod sensors;
pub mod switching;
mod track;

pub use canyon::{Canyon, CanyonConfig, MAX_CANYON_SEGMENTS};
pub use error::WorldError;
pub use forest::{Forest, ForestConfig};
pub use geometry::{Obstacle, VerticalCylinder, WallBox};
pub use index::ObstacleIndex;
pub use pictures::{camera_frame_pgm, svg};
pub use scene::{RayHit, Scene, SignedDistance, StreamingConfig, TrackPoint};
pub use sensors::{
    AnySensor, Camera, CameraConfig, Kinematics, Laser, LaserConfig, ObservationBuilder,
    PROPRIOCEPTIVE_DIM, ProprioceptiveNoise, Sensor, SensorConfig,
};
pub use switching::{Switching, SwitchingConfig};

use serde::{Deserialize, Serialize};

track::impl_scene!(Forest);
track::impl_scene!(Canyon);
track::impl_scene!(Switching);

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
    /// Validates and builds the world.
    pub fn build(&self) -> Result<Box<dyn Scene + Send + Sync>, WorldError> {
        Ok(match self {
            WorldConfig::Forest(c) => Box::new(Forest::new(*c)?),
            WorldConfig::Canyon(c) => Box::new(Canyon::new(*c)?),
            WorldConfig::Switching(c) => Box::new(Switching::new(*c)?),
        })
    }
}
