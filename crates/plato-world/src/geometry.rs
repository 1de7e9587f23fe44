//! Obstacles and their analytic `f64` narrow-phase tests.
//!
//! Every obstacle is a solid standing on the ground plane `z = 0`: a vertical
//! cylinder (forest trunk) or a box rotated about the vertical axis (canyon
//! wall segment). The functions here are exact closed forms in `f64`:
//! ray–cylinder (quadratic in the horizontal plane intersected with the
//! vertical slab `[0, height]`), ray–box (slab method in the box frame),
//! point–cylinder and point–box signed distances with their gradients.
//! No parry3d code is involved at this level.
//!
//! These are the crate's own obstacle shapes (the closed [`Obstacle`] enum
//! of its worlds). The open query interface that any shape can implement is
//! the [`crate::Geometry`] trait.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::ray::{Ray, RayHit};

/// A solid vertical cylinder standing on the ground: axis through
/// `(x, y)`, occupying `z` in `[0, height]`. Units: metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalCylinder {
    /// Axis position, world x (m).
    pub x: f64,
    /// Axis position, world y (m).
    pub y: f64,
    /// Radius (m).
    pub radius: f64,
    /// Height of the flat top above the ground (m).
    pub height: f64,
}

/// A solid box rotated about the vertical axis, standing on the ground:
/// centre `(centre.x, centre.y)` in the horizontal plane, occupying `z` in
/// `[0, height]`. Its local x axis (length direction) makes the angle `yaw`
/// with world +x (counter-clockwise seen from above). Units: metres, radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallBox {
    /// Horizontal centre, world frame (m).
    pub centre: Vector2<f64>,
    /// Heading of the local x axis relative to world +x (rad).
    pub yaw: f64,
    /// Half of the length along the local x axis (m).
    pub half_length: f64,
    /// Half of the thickness along the local y axis (m).
    pub half_thickness: f64,
    /// Height of the top face above the ground (m).
    pub height: f64,
}

/// One obstacle of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Obstacle {
    /// A forest trunk.
    Cylinder(VerticalCylinder),
    /// A canyon wall segment.
    Wall(WallBox),
}

/// Interval of ray parameters inside the slab `lo <= o + t d <= hi`;
/// `None` when the ray is parallel to the slab and outside it.
#[inline(always)]
fn slab(o: f64, d: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if d == 0.0 {
        if o < lo || o > hi {
            None
        } else {
            Some((f64::NEG_INFINITY, f64::INFINITY))
        }
    } else {
        let inv = 1.0 / d;
        let t0 = (lo - o) * inv;
        let t1 = (hi - o) * inv;
        Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
    }
}

impl VerticalCylinder {
    /// Axis-aligned bounding box `(mins, maxs)` in world coordinates (m).
    pub fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        (
            [self.x - self.radius, self.y - self.radius, 0.0],
            [self.x + self.radius, self.y + self.radius, self.height],
        )
    }

    /// Closest hit of the segment of `ray` (unit direction) with the solid
    /// cylinder. A ray starting inside reports distance 0 with normal
    /// `-direction`.
    #[inline]
    pub fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        let (origin, direction) = (&ray.origin, &ray.direction);
        let ox = origin.x - self.x;
        let oy = origin.y - self.y;
        let (dx, dy) = (direction.x, direction.y);
        let a = dx * dx + dy * dy;
        let c = ox * ox + oy * oy - self.radius * self.radius;
        let (t0r, t1r) = if a == 0.0 {
            if c > 0.0 {
                return None;
            }
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            // Roots of a t^2 + 2 b t + c = 0, computed without cancellation.
            let b = ox * dx + oy * dy;
            let disc = b * b - a * c;
            if disc < 0.0 {
                return None;
            }
            let s = disc.sqrt();
            let q = if b > 0.0 { -(b + s) } else { s - b };
            if q == 0.0 {
                (0.0, 0.0)
            } else {
                let (r0, r1) = (q / a, c / q);
                if r0 <= r1 { (r0, r1) } else { (r1, r0) }
            }
        };
        let (t0z, t1z) = slab(origin.z, direction.z, 0.0, self.height)?;
        let t_enter = t0r.max(t0z);
        let t_exit = t1r.min(t1z);
        if t_enter > t_exit || t_exit < 0.0 {
            return None;
        }
        if t_enter < 0.0 {
            return Some(RayHit::inside(ray));
        }
        if t_enter > ray.max_distance {
            return None;
        }
        let normal = if t0r >= t0z {
            let nx = ox + t_enter * dx;
            let ny = oy + t_enter * dy;
            let n = (nx * nx + ny * ny).sqrt();
            if n > 0.0 {
                Vector3::new(nx / n, ny / n, 0.0)
            } else {
                -direction
            }
        } else if direction.z < 0.0 {
            Vector3::z()
        } else {
            -Vector3::z()
        };
        Some(RayHit {
            distance: t_enter,
            normal,
        })
    }

    /// Signed distance (m) from `p` to the cylinder surface (negative
    /// inside) and its gradient with respect to `p` (unit length except on
    /// the axis, where an arbitrary unit direction is chosen).
    #[inline]
    pub fn signed_distance(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let rx = p.x - self.x;
        let ry = p.y - self.y;
        let rho = (rx * rx + ry * ry).sqrt();
        let (ex, ey) = if rho > 0.0 {
            (rx / rho, ry / rho)
        } else {
            (1.0, 0.0)
        };
        let dr = rho - self.radius;
        // Signed distance to the slab [0, height] along z.
        let (dz, sz) = if p.z - self.height >= -p.z {
            (p.z - self.height, 1.0)
        } else {
            (-p.z, -1.0)
        };
        if dr > 0.0 && dz > 0.0 {
            let d = (dr * dr + dz * dz).sqrt();
            (d, Vector3::new(ex * dr / d, ey * dr / d, sz * dz / d))
        } else if dr >= dz {
            (dr, Vector3::new(ex, ey, 0.0))
        } else {
            (dz, Vector3::new(0.0, 0.0, sz))
        }
    }
}

impl WallBox {
    /// Unit vector of the local x axis (length direction) in the world frame.
    #[inline(always)]
    fn axes(&self) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (c, s)
    }

    /// Axis-aligned bounding box `(mins, maxs)` in world coordinates (m).
    pub fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        let (c, s) = self.axes();
        let ex = c.abs() * self.half_length + s.abs() * self.half_thickness;
        let ey = s.abs() * self.half_length + c.abs() * self.half_thickness;
        (
            [self.centre.x - ex, self.centre.y - ey, 0.0],
            [self.centre.x + ex, self.centre.y + ey, self.height],
        )
    }

    /// The four horizontal corners (m), counter-clockwise.
    pub fn corners(&self) -> [Vector2<f64>; 4] {
        let (c, s) = self.axes();
        let u = Vector2::new(c, s) * self.half_length;
        let v = Vector2::new(-s, c) * self.half_thickness;
        [
            self.centre - u - v,
            self.centre + u - v,
            self.centre + u + v,
            self.centre - u + v,
        ]
    }

    /// Closest hit of the segment of `ray` (unit direction) with the solid
    /// box. A ray starting inside reports distance 0 with normal
    /// `-direction`.
    #[inline]
    pub fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        let (c, s) = self.axes();
        self.cast_ray_cs(c, s, ray)
    }

    /// [`Self::cast_ray`] with `(cos yaw, sin yaw)` precomputed.
    #[inline]
    pub(crate) fn cast_ray_cs(&self, c: f64, s: f64, ray: &Ray) -> Option<RayHit> {
        let (origin, direction) = (&ray.origin, &ray.direction);
        let px = origin.x - self.centre.x;
        let py = origin.y - self.centre.y;
        // World -> box frame: rotate by -yaw.
        let lox = c * px + s * py;
        let loy = -s * px + c * py;
        let ldx = c * direction.x + s * direction.y;
        let ldy = -s * direction.x + c * direction.y;
        let (t0x, t1x) = slab(lox, ldx, -self.half_length, self.half_length)?;
        let (t0y, t1y) = slab(loy, ldy, -self.half_thickness, self.half_thickness)?;
        let (t0z, t1z) = slab(origin.z, direction.z, 0.0, self.height)?;
        let t_enter = t0x.max(t0y).max(t0z);
        let t_exit = t1x.min(t1y).min(t1z);
        if t_enter > t_exit || t_exit < 0.0 {
            return None;
        }
        if t_enter < 0.0 {
            return Some(RayHit::inside(ray));
        }
        if t_enter > ray.max_distance {
            return None;
        }
        let normal = if t_enter == t0x {
            let sg = if ldx > 0.0 { -1.0 } else { 1.0 };
            Vector3::new(sg * c, sg * s, 0.0)
        } else if t_enter == t0y {
            let sg = if ldy > 0.0 { -1.0 } else { 1.0 };
            Vector3::new(-sg * s, sg * c, 0.0)
        } else if direction.z < 0.0 {
            Vector3::z()
        } else {
            -Vector3::z()
        };
        Some(RayHit {
            distance: t_enter,
            normal,
        })
    }

    /// Signed distance (m) from `p` to the box surface (negative inside)
    /// and its gradient with respect to `p` (unit length; on the medial
    /// surface inside the box one of the nearest faces is chosen).
    #[inline]
    pub fn signed_distance(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let (c, s) = self.axes();
        self.signed_distance_cs(c, s, p)
    }

    /// [`Self::signed_distance`] with `(cos yaw, sin yaw)` precomputed.
    #[inline]
    pub(crate) fn signed_distance_cs(
        &self,
        c: f64,
        s: f64,
        p: &Vector3<f64>,
    ) -> (f64, Vector3<f64>) {
        let px = p.x - self.centre.x;
        let py = p.y - self.centre.y;
        let half_h = 0.5 * self.height;
        let q = [c * px + s * py, -s * px + c * py, p.z - half_h];
        let e = [self.half_length, self.half_thickness, half_h];
        let mut d = [0.0; 3];
        let mut sign = [0.0; 3];
        for i in 0..3 {
            sign[i] = if q[i] >= 0.0 { 1.0 } else { -1.0 };
            d[i] = q[i].abs() - e[i];
        }
        let outside = [d[0].max(0.0), d[1].max(0.0), d[2].max(0.0)];
        let norm2 = outside[0] * outside[0] + outside[1] * outside[1] + outside[2] * outside[2];
        let local = if norm2 > 0.0 {
            let n = norm2.sqrt();
            let g = [
                sign[0] * outside[0] / n,
                sign[1] * outside[1] / n,
                sign[2] * outside[2] / n,
            ];
            (n, g)
        } else {
            let mut k = 0;
            if d[1] > d[k] {
                k = 1;
            }
            if d[2] > d[k] {
                k = 2;
            }
            let mut g = [0.0; 3];
            g[k] = sign[k];
            (d[k], g)
        };
        let (dist, g) = local;
        // Box frame -> world: rotate by +yaw.
        (
            dist,
            Vector3::new(c * g[0] - s * g[1], s * g[0] + c * g[1], g[2]),
        )
    }
}

impl Obstacle {
    /// Axis-aligned bounding box `(mins, maxs)` in world coordinates (m).
    pub fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Obstacle::Cylinder(c) => c.aabb(),
            Obstacle::Wall(w) => w.aabb(),
        }
    }

    /// Closest hit of the segment of `ray` (unit direction).
    #[inline]
    pub fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        match self {
            Obstacle::Cylinder(c) => c.cast_ray(ray),
            Obstacle::Wall(w) => w.cast_ray(ray),
        }
    }

    /// Signed distance (m) from the point `p` to the surface and its gradient.
    #[inline]
    pub fn signed_distance(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        match self {
            Obstacle::Cylinder(c) => c.signed_distance(p),
            Obstacle::Wall(w) => w.signed_distance(p),
        }
    }

    /// Longitudinal extent `[min x, max x]` of the obstacle (m).
    pub fn x_range(&self) -> (f64, f64) {
        let (lo, hi) = self.aabb();
        (lo[0], hi[0])
    }
}
