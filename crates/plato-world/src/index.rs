//! Broad phase: a parry3d [`Bvh`] over `f32` AABBs kept near a local
//! origin, with analytic `f64` leaf tests.

use nalgebra::{Vector2, Vector3};
use parry3d::bounding_volume::Aabb;
use std::cell::Cell;

use parry3d::math::Vec3;
use parry3d::partitioning::{Bvh, BvhBuildStrategy, BvhNode, TraversalAction};
use parry3d::query::Ray;

use crate::geometry::Obstacle;
use crate::scene::{RayHit, SignedDistance};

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
/// the exact analytic `f64` routines of [`crate::geometry`] and the best
/// result is tracked in `f64`. The ground plane z = 0 is handled
/// analytically and is part of every query. The scenes use one per streamed
/// window; it is public for static obstacle sets.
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
    /// Azimuth (rad, approximate, see [`fast_atan2`]) of the footprint's
    /// bounding-circle centre seen from the ray origin.
    theta: f64,
    /// Upper bound (rad) of the angular half-width of the bounding circle.
    half: f64,
}

/// Slack (rad) added to angular culling tests: well above twice the error
/// bound of [`fast_atan2`] (1e-5 rad).
const ANGLE_SLACK: f64 = 1e-4;

/// Polynomial `atan2` with absolute error below 2e-5 rad, result in
/// `[-pi, pi]`; used only for conservative culling.
#[inline(always)]
pub(crate) fn fast_atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if mx == 0.0 {
        return 0.0;
    }
    let t = mn / mx;
    let s = t * t;
    // Abramowitz & Stegun 4.4.49 on [0, 1]: |error| <= 1e-5 (2e-5 after
    // the octant reduction in f64).
    let mut r =
        t * (0.999_866 + s * (-0.330_299_5 + s * (0.180_141 + s * (-0.085_133 + s * 0.020_835_1))));
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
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
    fn leaf_ray(
        &self,
        i: usize,
        origin: &Vector3<f64>,
        direction: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<RayHit> {
        match &self.obstacles[i] {
            Obstacle::Cylinder(c) => c.cast_ray(origin, direction, max_distance),
            Obstacle::Wall(w) => {
                let [c, s] = self.trig[i];
                w.cast_ray_cs(c, s, origin, direction, max_distance)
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

    /// See [`crate::Scene::signed_distance`].
    ///
    /// Best-first search with parry's [`Bvh::find_best`] (node cost: `f32`
    /// distance to the inflated box, bounded by the ground distance), leaf
    /// cost the exact `f64` distance. When the centre penetrates an obstacle
    /// an exhaustive depth-first pass over the boxes containing it returns
    /// the deepest penetration.
    pub fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        if !(centre.x.is_finite() && centre.y.is_finite() && centre.z.is_finite()) {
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

    /// See [`crate::Scene::collides`].
    pub fn collides(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        if !(centre.x.is_finite() && centre.y.is_finite() && centre.z.is_finite()) {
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

    /// See [`crate::Scene::cast_ray`].
    ///
    /// parry's best-first [`Bvh::cast_ray`] (SIMD `f32` slab tests on the
    /// inflated boxes) drives the search; every leaf is tested with the exact
    /// `f64` routine and the closest `f64` hit is kept.
    pub fn cast_ray(
        &self,
        origin: &Vector3<f64>,
        direction: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<RayHit> {
        let finite = origin.iter().chain(direction.iter()).all(|v| v.is_finite());
        if !finite || max_distance.is_nan() || max_distance < 0.0 {
            return None;
        }
        if origin.z <= 0.0 {
            return Some(RayHit {
                distance: 0.0,
                normal: -direction,
            });
        }
        let (best_t, best) = ground_hit(origin, direction, max_distance);
        let best = Cell::new((best_t, best));
        let p = self.local(origin);
        let ray = Ray::new(
            Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
            Vec3::new(direction.x as f32, direction.y as f32, direction.z as f32),
        );
        let max_f32 = ((best_t.min(1e30)) as f32) * (1.0 + 1e-6) + 1e-4;
        let _ = self.bvh.cast_ray(&ray, max_f32, |leaf, _| {
            let (bt, b) = best.get();
            let h = self.leaf_ray(leaf as usize, origin, direction, bt)?;
            if b.is_none() || h.distance < bt {
                best.set((h.distance, Some(h)));
            }
            Some(h.distance as f32)
        });
        best.get().1
    }

    /// Casts several rays from one origin (see [`crate::Scene::cast_rays`]).
    ///
    /// One traversal gathers the obstacles whose boxes meet the bounding box
    /// of all ray segments (at most [`BATCH_CANDIDATES`], else the rays are
    /// cast one by one) and sorts them by the azimuth of their horizontal
    /// bounding circle. Each ray visits only the candidates whose circle can
    /// contain its azimuth (binary search, conservative angular bounds) and
    /// not farther than its closest hit so far, and tests them with the
    /// exact `f64` routine. No allocation.
    pub fn cast_rays(
        &self,
        origin: &Vector3<f64>,
        directions: &[Vector3<f64>],
        max_distance: f64,
        out: &mut [Option<RayHit>],
    ) {
        let n_rays = directions.len().min(out.len());
        let finite = origin.iter().all(|v| v.is_finite());
        if !finite || max_distance.is_nan() || max_distance < 0.0 || origin.z <= 0.0 {
            for (d, o) in directions.iter().zip(out.iter_mut()) {
                *o = self.cast_ray(origin, d, max_distance);
            }
            return;
        }
        // Bounding box of all segments (local frame), clipped at the ground.
        let p = self.local(origin);
        let mut lo = p;
        let mut hi = p;
        for d in &directions[..n_rays] {
            let (t, _) = ground_hit(origin, d, max_distance);
            let t = if t.is_finite() { t } else { 0.0 };
            for k in 0..3 {
                let e = p[k] + d[k] * t;
                lo[k] = lo[k].min(e);
                hi[k] = hi[k].max(e);
            }
        }
        let mut cand = [Candidate::default(); BATCH_CANDIDATES];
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
                let rho = (dx * dx + dy * dy).sqrt();
                // asin(R / rho) <= (R / rho) / sqrt(1 - (R / rho)^2).
                let sr = c[2] / rho;
                let half = if sr < 0.99 {
                    sr / (1.0 - sr * sr).sqrt()
                } else {
                    std::f64::consts::PI
                };
                cand[n] = Candidate {
                    index: i,
                    near: rho - c[2],
                    theta: fast_atan2(dy, dx),
                    half,
                };
                n += 1;
            }
            TraversalAction::Continue
        });
        if overflow {
            for (d, o) in directions.iter().zip(out.iter_mut()) {
                *o = self.cast_ray(origin, d, max_distance);
            }
            return;
        }
        let cand = &mut cand[..n];
        cand.sort_unstable_by(|a, b| a.theta.total_cmp(&b.theta));
        let amax = cand.iter().fold(0.0_f64, |m, c| m.max(c.half)) + ANGLE_SLACK;
        for (d, o) in directions.iter().zip(out.iter_mut()) {
            if !d.iter().all(|v| v.is_finite()) {
                *o = None;
                continue;
            }
            let (mut best_t, mut best) = ground_hit(origin, d, max_distance);
            let a = (d.x * d.x + d.y * d.y).sqrt();
            let mut test = |c: &Candidate| {
                if c.near > best_t * a + 1e-9 {
                    return;
                }
                if let Some(h) = self.leaf_ray(c.index as usize, origin, d, best_t)
                    && (best.is_none() || h.distance < best_t)
                {
                    best_t = h.distance;
                    best = Some(h);
                }
            };
            if a < 1e-9 {
                // (Nearly) vertical: only footprints near the origin count.
                for c in cand.iter() {
                    if c.near <= 1e-6 {
                        test(c);
                    }
                }
                *o = best;
                continue;
            }
            let phi = fast_atan2(d.y, d.x);
            let visit = |c: &Candidate, test: &mut dyn FnMut(&Candidate)| {
                let mut dth = phi - c.theta;
                if dth > std::f64::consts::PI {
                    dth -= std::f64::consts::TAU;
                } else if dth < -std::f64::consts::PI {
                    dth += std::f64::consts::TAU;
                }
                if dth.abs() <= c.half + ANGLE_SLACK {
                    test(c);
                }
            };
            if amax >= 1.0 {
                for c in cand.iter() {
                    visit(c, &mut test);
                }
            } else {
                // Candidates sorted by azimuth: visit [phi - amax, phi + amax]
                // (wrapped around ±pi).
                use std::f64::consts::{PI, TAU};
                let range = |lo: f64, hi: f64| {
                    let i0 = cand.partition_point(|c| c.theta < lo);
                    let i1 = cand.partition_point(|c| c.theta <= hi);
                    i0..i1.max(i0)
                };
                let (lo, hi) = (phi - amax, phi + amax);
                for c in &cand[range(lo, hi)] {
                    visit(c, &mut test);
                }
                if lo < -PI {
                    for c in &cand[range(lo + TAU, PI + 1.0)] {
                        visit(c, &mut test);
                    }
                }
                if hi > PI {
                    for c in &cand[range(-PI - 1.0, hi - TAU)] {
                        visit(c, &mut test);
                    }
                }
            }
            *o = best;
        }
    }
}

/// The ground hit of a ray starting above the ground: `(t, hit)` with
/// `t = max_distance` and no hit when the ground is not reached.
#[inline(always)]
fn ground_hit(
    origin: &Vector3<f64>,
    direction: &Vector3<f64>,
    max_distance: f64,
) -> (f64, Option<RayHit>) {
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

#[cfg(test)]
mod tests {
    use super::fast_atan2;

    #[test]
    fn fast_atan2_error_is_below_2e_5() {
        let mut worst: f64 = 0.0;
        for i in 0..100_000 {
            let a = -std::f64::consts::PI + i as f64 * std::f64::consts::TAU / 100_000.0;
            for r in [1e-3, 1.0, 1e3] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-5, "{worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }
}
