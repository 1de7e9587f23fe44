//! Rays as values: one ray ([`Ray`]), a fan of rays from one origin
//! ([`RayFan`]) and a hit ([`RayHit`]).

use nalgebra::Vector3;

/// The ray segment `origin + t direction`, `0 <= t <= max_distance`.
///
/// World frame, metres. `direction` must be unit length (the queries do not
/// normalise it: `t` is then the distance along the ray).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start of the ray, world frame (m).
    pub origin: Vector3<f64>,
    /// Unit direction, world frame.
    pub direction: Vector3<f64>,
    /// Length of the segment (m); hits beyond it are not reported.
    pub max_distance: f64,
}

impl Ray {
    /// The ray from `origin` along the unit `direction`, up to
    /// `max_distance` (m).
    pub fn new(origin: Vector3<f64>, direction: Vector3<f64>, max_distance: f64) -> Self {
        Self {
            origin,
            direction,
            max_distance,
        }
    }

    /// The point at distance `t` (m) along the ray.
    #[inline]
    pub fn at(&self, t: f64) -> Vector3<f64> {
        self.origin + self.direction * t
    }

    /// The far end of the segment, [`Ray::at`] `max_distance`.
    #[inline]
    pub fn end(&self) -> Vector3<f64> {
        self.at(self.max_distance)
    }
}

/// Rays of one length from one origin (a sensor's fan, world frame), cast
/// together by [`crate::Geometry::cast_rays`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayFan<'a> {
    /// Common start of the rays, world frame (m).
    pub origin: Vector3<f64>,
    /// Unit directions, world frame.
    pub directions: &'a [Vector3<f64>],
    /// Common length of the segments (m).
    pub max_distance: f64,
}

impl<'a> RayFan<'a> {
    /// The fan of `directions` (unit, world frame) from `origin`, each ray
    /// `max_distance` (m) long.
    pub fn new(origin: Vector3<f64>, directions: &'a [Vector3<f64>], max_distance: f64) -> Self {
        Self {
            origin,
            directions,
            max_distance,
        }
    }

    /// The ray of the fan along `direction`.
    #[inline]
    pub fn ray(&self, direction: &Vector3<f64>) -> Ray {
        Ray::new(self.origin, *direction, self.max_distance)
    }

    /// The rays of the fan, in the order of `directions`.
    pub fn rays(&self) -> impl Iterator<Item = Ray> + '_ {
        self.directions.iter().map(|d| self.ray(d))
    }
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

impl RayHit {
    /// The hit of a ray starting inside an obstacle: distance 0, normal
    /// `-direction`.
    #[inline]
    pub(crate) fn inside(ray: &Ray) -> Self {
        Self {
            distance: 0.0,
            normal: -ray.direction,
        }
    }
}
