//! Broad phase: a parry3d [`Bvh`] over `f32` AABBs kept near a local
//! origin, with analytic `f64` leaf tests.

use nalgebra::{Vector2, Vector3};
use parry3d::bounding_volume::Aabb;
use std::cell::Cell;

use parry3d::math::Vec3;
use parry3d::partitioning::{Bvh, BvhBuildStrategy, BvhNode, TraversalAction};
use parry3d::query::Ray as ParryRay;

use crate::geometry::Obstacle;
use crate::ray::{Ray, RayFan, RayHit};
use crate::scene::{Geometry, SignedDistance};

/// Outward inflation (m) of every leaf AABB stored in `f32`. Local
/// coordinates stay within a few hundred metres of the origin, where the
/// `f32` spacing is below 3e-5 m, so this margin makes every stored box a
/// strict superset of its obstacle.
pub const AABB_MARGIN: f64 = 1e-3;

/// A static set of obstacles with a bounding-volume hierarchy.
///
/// parry3d's [`Bvh`] holds one `f32` AABB per obstacle, expressed relative
/// to a local origin (floating origin) and inflated by [`AABB_MARGIN`]; its
/// traversals (best-first `cast_ray` / `find_best`, depth-first `traverse`;
/// no allocation) decide which obstacles to visit. Leaves are tested with
/// the exact analytic `f64` routines of [`Obstacle`] and the best
/// result is tracked in `f64`. The ground plane z = 0 is handled
/// analytically and is part of every query. The scenes use one per streamed
/// window; it is public for static obstacle sets, and implements
/// [`Geometry`] (covering all of space: it holds all of its obstacles) so
/// that the sensors can read it directly.
#[derive(Clone, Debug, Default)]
pub struct ObstacleIndex {
    obstacles: Vec<Obstacle>,
    /// Horizontal bounding circle `(x, y, radius)` of each obstacle (m).
    circles: Vec<[f64; 3]>,
    /// `(cos yaw, sin yaw)` of each wall (unused for cylinders).
    trig: Vec<[f64; 2]>,
    bvh: Bvh,
    origin: Vector2<f64>,
}

/// Most candidates gathered by [`ObstacleIndex::cast_rays`] (on the stack);
/// beyond it the rays are cast one by one.
pub const BATCH_CANDIDATES: usize = 256;

#[derive(Clone, Copy, Default)]
struct Candidate {
    index: u32,
    /// Lower bound (m) of the horizontal distance from the ray origin to the
    /// obstacle's footprint.
    near: f64,
}

/// A query sphere is valid with a finite centre and a finite radius `>= 0`
/// (invalid queries report a collision, see [`crate::Geometry::signed_distance`]).
#[inline]
fn valid_query(centre: &Vector3<f64>, radius: f64) -> bool {
    centre.x.is_finite()
        && centre.y.is_finite()
        && centre.z.is_finite()
        && radius.is_finite()
        && radius >= 0.0
}

#[inline(always)]
fn node_bounds(node: &BvhNode) -> ([f64; 3], [f64; 3]) {
    let lo = node.mins();
    let hi = node.maxs();
    (
        [lo.x as f64, lo.y as f64, lo.z as f64],
        [hi.x as f64, hi.y as f64, hi.z as f64],
    )
}

/// Squared distance from `p` to the node's box (0 inside).
#[inline(always)]
fn node_distance2(node: &BvhNode, p: &[f64; 3]) -> f64 {
    let (lo, hi) = node_bounds(node);
    let mut d2 = 0.0;
    for i in 0..3 {
        let d = (lo[i] - p[i]).max(p[i] - hi[i]).max(0.0);
        d2 += d * d;
    }
    d2
}

impl ObstacleIndex {
    /// Builds the index; `origin` is the local origin (m, world x and y)
    /// subtracted before AABBs are rounded to `f32`; choose it near the
    /// obstacles.
    pub fn new(obstacles: Vec<Obstacle>, origin: Vector2<f64>) -> Self {
        let bvh = if obstacles.is_empty() {
            Bvh::new()
        } else {
            let aabbs: Vec<Aabb> = obstacles
                .iter()
                .map(|o| {
                    let (lo, hi) = o.aabb();
                    let m = AABB_MARGIN;
                    Aabb::new(
                        Vec3::new(
                            (lo[0] - origin.x - m) as f32,
                            (lo[1] - origin.y - m) as f32,
                            (lo[2] - m) as f32,
                        ),
                        Vec3::new(
                            (hi[0] - origin.x + m) as f32,
                            (hi[1] - origin.y + m) as f32,
                            (hi[2] + m) as f32,
                        ),
                    )
                })
                .collect();
            Bvh::from_leaves(BvhBuildStrategy::Binned, &aabbs)
        };
        let circles = obstacles
            .iter()
            .map(|o| match o {
                Obstacle::Cylinder(c) => [c.x, c.y, c.radius + 1e-9],
                Obstacle::Wall(w) => [
                    w.centre.x,
                    w.centre.y,
                    w.half_length.hypot(w.half_thickness) + 1e-9,
                ],
            })
            .collect();
        let trig = obstacles
            .iter()
            .map(|o| match o {
                Obstacle::Cylinder(_) => [1.0, 0.0],
                Obstacle::Wall(w) => {
                    let (s, c) = w.yaw.sin_cos();
                    [c, s]
                }
            })
            .collect();
        Self {
            obstacles,
            circles,
            trig,
            bvh,
            origin,
        }
    }

    /// The indexed obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The local origin (m).
    pub fn origin(&self) -> Vector2<f64> {
        self.origin
    }

    /// Exact ray test of obstacle `i`.
    #[inline(always)]
    fn leaf_ray(&self, i: usize, ray: &Ray) -> Option<RayHit> {
        match &self.obstacles[i] {
            Obstacle::Cylinder(c) => c.cast_ray(ray),
            Obstacle::Wall(w) => {
                let [c, s] = self.trig[i];
                w.cast_ray_cs(c, s, ray)
            }
        }
    }

    /// Exact signed distance of `p` to obstacle `i`.
    #[inline(always)]
    fn leaf_distance(&self, i: usize, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        match &self.obstacles[i] {
            Obstacle::Cylinder(c) => c.signed_distance(p),
            Obstacle::Wall(w) => {
                let [c, s] = self.trig[i];
                w.signed_distance_cs(c, s, p)
            }
        }
    }

    #[inline(always)]
    fn local(&self, p: &Vector3<f64>) -> [f64; 3] {
        [p.x - self.origin.x, p.y - self.origin.y, p.z]
    }

    /// See [`crate::Geometry::signed_distance`].
    ///
    /// Best-first search with parry's [`Bvh::find_best`] (node cost: `f32`
    /// distance to the inflated box, bounded by the ground distance), leaf
    /// cost the exact `f64` distance. When the centre penetrates an obstacle
    /// an exhaustive depth-first pass over the boxes containing it returns
    /// the deepest penetration.
    pub fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        if !valid_query(centre, radius) {
            return SignedDistance {
                distance: f64::NEG_INFINITY,
                gradient: Vector3::z(),
            };
        }
        // Ground plane first: it bounds the search radius.
        let best = Cell::new((centre.z, Vector3::z()));
        if centre.z > 0.0 {
            let p = self.local(centre);
            let pf = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            let bound = (centre.z as f32) * (1.0 + 1e-6) + 1e-6;
            let _ = self.bvh.find_best(
                bound,
                |node: &BvhNode, _| {
                    (node.mins() - pf)
                        .max(pf - node.maxs())
                        .max(Vec3::ZERO)
                        .length()
                },
                |leaf, _| {
                    let (d, g) = self.leaf_distance(leaf as usize, centre);
                    if d < best.get().0 {
                        best.set((d, g));
                    }
                    Some(d.max(0.0) as f32)
                },
            );
        }
        let (mut best, mut gradient) = best.get();
        if best <= 0.0 {
            // Penetrating (or below ground): visit every box containing p.
            let p = self.local(centre);
            self.bvh.traverse(|node: &BvhNode| {
                if node_distance2(node, &p) > 0.0 {
                    return TraversalAction::Prune;
                }
                if let Some(i) = node.leaf_data() {
                    let (d, g) = self.leaf_distance(i as usize, centre);
                    if d < best {
                        best = d;
                        gradient = g;
                    }
                }
                TraversalAction::Continue
            });
        }
        SignedDistance {
            distance: best - radius,
            gradient,
        }
    }

    /// See [`crate::Geometry::collides`].
    pub fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        if !valid_query(centre, radius) {
            return true;
        }
        if centre.z <= radius {
            return true;
        }
        let p = self.local(centre);
        let r2 = radius * radius;
        let mut hit = false;
        self.bvh.traverse(|node: &BvhNode| {
            if node_distance2(node, &p) > r2 {
                return TraversalAction::Prune;
            }
            if let Some(i) = node.leaf_data()
                && self.leaf_distance(i as usize, centre).0 <= radius
            {
                hit = true;
                return TraversalAction::EarlyExit;
            }
            TraversalAction::Continue
        });
        hit
    }

    /// See [`crate::Geometry::cast_ray`].
    ///
    /// parry's best-first [`Bvh::cast_ray`] (SIMD `f32` slab tests on the
    /// inflated boxes) drives the search; every leaf is tested with the exact
    /// `f64` routine and the closest `f64` hit is kept.
    pub fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        let (origin, direction) = (&ray.origin, &ray.direction);
        let finite = origin.iter().chain(direction.iter()).all(|v| v.is_finite());
        if !finite || ray.max_distance.is_nan() || ray.max_distance < 0.0 {
            return None;
        }
        if origin.z <= 0.0 {
            return Some(RayHit::inside(ray));
        }
        let (best_t, best) = ground_hit(ray);
        let best = Cell::new((best_t, best));
        let p = self.local(origin);
        let parry_ray = ParryRay::new(
            Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
            Vec3::new(direction.x as f32, direction.y as f32, direction.z as f32),
        );
        let max_f32 = ((best_t.min(1e30)) as f32) * (1.0 + 1e-6) + 1e-4;
        let _ = self.bvh.cast_ray(&parry_ray, max_f32, |leaf, _| {
            let (bt, b) = best.get();
            let h = self.leaf_ray(leaf as usize, &Ray::new(*origin, *direction, bt))?;
            if b.is_none() || h.distance < bt {
                best.set((h.distance, Some(h)));
            }
            Some(h.distance as f32)
        });
        best.get().1
    }

    /// Casts every ray of a fan (see [`crate::Geometry::cast_rays`]).
    ///
    /// One traversal gathers the obstacles whose boxes meet the bounding box
    /// of all ray segments (at most [`BATCH_CANDIDATES`], else the rays are
    /// cast one by one), sorted by a lower bound of their horizontal
    /// distance; each ray then tests them in that order with a bounding-
    /// circle rejection and the exact `f64` routine, stopping once the
    /// remaining candidates are beyond its closest hit. No allocation.
    pub fn cast_rays(&self, fan: &RayFan<'_>, out: &mut [Option<RayHit>]) {
        let origin = &fan.origin;
        let finite = origin.iter().all(|v| v.is_finite());
        let max_distance = fan.max_distance;
        if !finite || max_distance.is_nan() || max_distance < 0.0 || origin.z <= 0.0 {
            return self.cast_one_by_one(fan, out);
        }
        let mut cand = [Candidate::default(); BATCH_CANDIDATES];
        let Some(n) = self.gather_candidates(fan, out.len(), &mut cand) else {
            return self.cast_one_by_one(fan, out);
        };
        let cand = &mut cand[..n];
        cand.sort_unstable_by(|a, b| a.near.total_cmp(&b.near));
        for (d, o) in fan.directions.iter().zip(out.iter_mut()) {
            *o = if d.iter().all(|v| v.is_finite()) {
                self.cast_among(cand, &fan.ray(d))
            } else {
                None
            };
        }
    }

    /// [`ObstacleIndex::cast_ray`] of each ray of the fan.
    fn cast_one_by_one(&self, fan: &RayFan<'_>, out: &mut [Option<RayHit>]) {
        for (ray, o) in fan.rays().zip(out.iter_mut()) {
            *o = self.cast_ray(&ray);
        }
    }

    /// Writes into `cand` the obstacles whose boxes meet the bounding box of
    /// the first `n_out` segments of the fan (origin finite and above the
    /// ground), with the lower bound of their horizontal distance; returns
    /// their number, or `None` beyond [`BATCH_CANDIDATES`].
    fn gather_candidates(
        &self,
        fan: &RayFan<'_>,
        n_out: usize,
        cand: &mut [Candidate; BATCH_CANDIDATES],
    ) -> Option<usize> {
        let origin = &fan.origin;
        let n_rays = fan.directions.len().min(n_out);
        // Bounding box of all segments (local frame), clipped at the ground.
        let p = self.local(origin);
        let mut lo = p;
        let mut hi = p;
        for d in &fan.directions[..n_rays] {
            let (t, _) = ground_hit(&fan.ray(d));
            let t = if t.is_finite() { t } else { 0.0 };
            for k in 0..3 {
                let e = p[k] + d[k] * t;
                lo[k] = lo[k].min(e);
                hi[k] = hi[k].max(e);
            }
        }
        let mut n = 0;
        let mut overflow = false;
        let circles = &self.circles;
        self.bvh.traverse(|node: &BvhNode| {
            let (nlo, nhi) = node_bounds(node);
            if (0..3).any(|k| nlo[k] > hi[k] || nhi[k] < lo[k]) {
                return TraversalAction::Prune;
            }
            if let Some(i) = node.leaf_data() {
                if n == BATCH_CANDIDATES {
                    overflow = true;
                    return TraversalAction::EarlyExit;
                }
                let c = circles[i as usize];
                let (dx, dy) = (c[0] - origin.x, c[1] - origin.y);
                let near = (dx * dx + dy * dy).sqrt() - c[2];
                cand[n] = Candidate { index: i, near };
                n += 1;
            }
            TraversalAction::Continue
        });
        (!overflow).then_some(n)
    }

    /// Closest hit of `ray` (finite, origin above the ground) among the
    /// sorted candidates `cand` and the ground.
    #[inline]
    fn cast_among(&self, cand: &[Candidate], ray: &Ray) -> Option<RayHit> {
        let (origin, d) = (&ray.origin, &ray.direction);
        let (mut best_t, mut best) = ground_hit(ray);
        let a = (d.x * d.x + d.y * d.y).sqrt();
        for c in cand {
            if c.near > best_t * a + 1e-9 {
                break;
            }
            let circle = self.circles[c.index as usize];
            let rx = circle[0] - origin.x;
            let ry = circle[1] - origin.y;
            let reach = circle[2] * a;
            if (rx * d.y - ry * d.x).abs() > reach || rx * d.x + ry * d.y < -reach {
                continue;
            }
            let shortened = Ray::new(*origin, *d, best_t);
            if let Some(h) = self.leaf_ray(c.index as usize, &shortened)
                && (best.is_none() || h.distance < best_t)
            {
                best_t = h.distance;
                best = Some(h);
            }
        }
        best
    }
}

impl Geometry for ObstacleIndex {
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        ObstacleIndex::signed_distance(self, centre, radius)
    }

    fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        ObstacleIndex::cast_ray(self, ray)
    }

    fn cast_rays(&self, fan: &RayFan<'_>, out: &mut [Option<RayHit>]) {
        ObstacleIndex::cast_rays(self, fan, out)
    }

    fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        ObstacleIndex::collides(self, centre, radius)
    }
}

/// The ground hit of a ray starting above the ground: `(t, hit)` with
/// `t = max_distance` and no hit when the ground is not reached.
#[inline(always)]
fn ground_hit(ray: &Ray) -> (f64, Option<RayHit>) {
    let (origin, direction, max_distance) = (&ray.origin, &ray.direction, ray.max_distance);
    if direction.z < 0.0 {
        let t = -origin.z / direction.z;
        if t <= max_distance {
            return (
                t,
                Some(RayHit {
                    distance: t,
                    normal: Vector3::z(),
                }),
            );
        }
    }
    (max_distance, None)
}
