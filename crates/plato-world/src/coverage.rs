//! Where the queries see every obstacle: a box ([`Coverage`]) and, for a
//! streamed world, the window along the track ([`StreamedWindow`]).

use nalgebra::Vector3;

use crate::ray::Ray;

/// The axis-aligned box (m, world frame, bounds inclusive) inside which a
/// geometry's queries see every obstacle: a ray segment or a sphere inside
/// it is answered exactly ([`crate::Geometry::coverage`]). Bounds may be
/// infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// Lower corner (m).
    pub lo: Vector3<f64>,
    /// Upper corner (m).
    pub hi: Vector3<f64>,
}

impl Coverage {
    /// The box `[lo, hi]` (m).
    pub fn new(lo: Vector3<f64>, hi: Vector3<f64>) -> Self {
        Self { lo, hi }
    }

    /// All of space (infinite bounds): the coverage of a geometry that
    /// holds all of its obstacles.
    pub fn everywhere() -> Self {
        Self::new(
            Vector3::repeat(f64::NEG_INFINITY),
            Vector3::repeat(f64::INFINITY),
        )
    }

    /// Whether `p` lies in the box. A NaN coordinate is not excluded (the
    /// queries keep their own fallback for non-finite input).
    #[inline(always)]
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let (lo, hi) = (&self.lo, &self.hi);
        !((p.x < lo.x || p.x > hi.x) || (p.y < lo.y || p.y > hi.y) || (p.z < lo.z || p.z > hi.z))
    }

    /// Whether the whole segment of `ray` lies in the box (the box is
    /// convex: its two ends suffice).
    #[inline]
    pub fn contains_ray(&self, ray: &Ray) -> bool {
        self.contains(&ray.origin) && self.contains(&ray.end())
    }

    /// The largest length (m, at most `ray.max_distance`) for which the
    /// segment of `ray` stays in the box: 0 when the origin is outside it.
    pub fn reach(&self, ray: &Ray) -> f64 {
        let (p, w) = (&ray.origin, &ray.direction);
        if !self.contains(p) {
            return 0.0;
        }
        let mut reach = ray.max_distance;
        for k in 0..3 {
            if w[k] < 0.0 {
                reach = reach.min((p[k] - self.lo[k]) / -w[k]);
            } else if w[k] > 0.0 {
                reach = reach.min((self.hi[k] - p[k]) / w[k]);
            }
        }
        reach.max(0.0)
    }
}

/// The x range (m) a streamed world keeps indexed around the vehicle
/// ([`crate::Track::window`]): every obstacle whose x extent meets
/// `[x_min, x_max]` is seen by the queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamedWindow {
    /// Back edge of the window (m).
    pub x_min: f64,
    /// Front edge of the window (m).
    pub x_max: f64,
}

impl StreamedWindow {
    /// Length of the window (m).
    pub fn length(&self) -> f64 {
        self.x_max - self.x_min
    }

    /// The window as a [`Coverage`]: `x` in `[x_min, x_max]`, unbounded in
    /// y and z.
    pub fn coverage(&self) -> Coverage {
        Coverage::new(
            Vector3::new(self.x_min, f64::NEG_INFINITY, f64::NEG_INFINITY),
            Vector3::new(self.x_max, f64::INFINITY, f64::INFINITY),
        )
    }
}
