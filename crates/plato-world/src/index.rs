//! Broad phase: a parry3d [`Bvh`] over `f32` AABBs kept near a local
//! origin, with analytic `f64` leaf tests.

use nalgebra::{Vector2, Vector3};
use parry3d::bounding_volume::Aabb;
use parry3d::math::Vec3;
use parry3d::partitioning::{Bvh, BvhBuildStrategy, BvhNode, TraversalAction};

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
/// depth-first [`Bvh::traverse`] (fixed-size stack, no allocation) drives
/// pruning, with node tests done in `f64`. Leaves are tested with the exact
/// analytic `f64` routines of [`crate::geometry`]. The ground plane z = 0 is
/// handled analytically and is part of every query.
#[derive(Clone, Debug, Default)]
pub struct ObstacleIndex {
    obstacles: Vec<Obstacle>,
    bvh: Bvh,
    origin: Vector2<f64>,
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

/// A ray prepared for slab tests against node boxes.
struct LocalRay {
    origin: [f64; 3],
    inv_dir: [f64; 3],
    zero: [bool; 3],
}

impl LocalRay {
    fn new(origin: [f64; 3], dir: &Vector3<f64>) -> Self {
        let d = [dir.x, dir.y, dir.z];
        let mut inv_dir = [0.0; 3];
        let mut zero = [false; 3];
        for i in 0..3 {
            zero[i] = d[i] == 0.0;
            inv_dir[i] = if zero[i] { 0.0 } else { 1.0 / d[i] };
        }
        Self {
            origin,
            inv_dir,
            zero,
        }
    }

    /// Whether the ray enters the node box at some t in `[0, t_max]`.
    #[inline(always)]
    fn hits(&self, node: &BvhNode, t_max: f64) -> bool {
        let (lo, hi) = node_bounds(node);
        let mut t0 = 0.0_f64;
        let mut t1 = t_max;
        for i in 0..3 {
            if self.zero[i] {
                if self.origin[i] < lo[i] || self.origin[i] > hi[i] {
                    return false;
                }
            } else {
                let a = (lo[i] - self.origin[i]) * self.inv_dir[i];
                let b = (hi[i] - self.origin[i]) * self.inv_dir[i];
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
        }
        t0 <= t1
    }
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
        Self {
            obstacles,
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

    #[inline(always)]
    fn local(&self, p: &Vector3<f64>) -> [f64; 3] {
        [p.x - self.origin.x, p.y - self.origin.y, p.z]
    }

    /// See [`crate::Scene::signed_distance`].
    pub fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        if !(centre.x.is_finite() && centre.y.is_finite() && centre.z.is_finite()) {
            return SignedDistance {
                distance: f64::NEG_INFINITY,
                gradient: Vector3::z(),
            };
        }
        // Ground plane first: it bounds the search radius.
        let mut best = centre.z;
        let mut gradient = Vector3::z();
        let p = self.local(centre);
        let obstacles = &self.obstacles;
        self.bvh.traverse(|node: &BvhNode| {
            let d2 = node_distance2(node, &p);
            // Every obstacle inside the node is at least sqrt(d2) away.
            let prune = if best > 0.0 {
                d2 > best * best
            } else {
                d2 > 0.0
            };
            if prune {
                return TraversalAction::Prune;
            }
            if let Some(i) = node.leaf_data() {
                let (d, g) = obstacles[i as usize].signed_distance(centre);
                if d < best {
                    best = d;
                    gradient = g;
                }
            }
            TraversalAction::Continue
        });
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
        let obstacles = &self.obstacles;
        self.bvh.traverse(|node: &BvhNode| {
            if node_distance2(node, &p) > r2 {
                return TraversalAction::Prune;
            }
            if let Some(i) = node.leaf_data()
                && obstacles[i as usize].signed_distance(centre).0 <= radius
            {
                hit = true;
                return TraversalAction::EarlyExit;
            }
            TraversalAction::Continue
        });
        hit
    }

    /// See [`crate::Scene::cast_ray`].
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
        let mut best_t = max_distance;
        let mut best: Option<RayHit> = None;
        if origin.z <= 0.0 {
            return Some(RayHit {
                distance: 0.0,
                normal: -direction,
            });
        }
        if direction.z < 0.0 {
            let t = -origin.z / direction.z;
            if t <= best_t {
                best_t = t;
                best = Some(RayHit {
                    distance: t,
                    normal: Vector3::z(),
                });
            }
        }
        let ray = LocalRay::new(self.local(origin), direction);
        let obstacles = &self.obstacles;
        self.bvh.traverse(|node: &BvhNode| {
            if !ray.hits(node, best_t) {
                return TraversalAction::Prune;
            }
            if let Some(i) = node.leaf_data()
                && let Some(h) = obstacles[i as usize].cast_ray(origin, direction, best_t)
                && (best.is_none() || h.distance < best_t)
            {
                best_t = h.distance;
                best = Some(h);
                if best_t == 0.0 {
                    return TraversalAction::EarlyExit;
                }
            }
            TraversalAction::Continue
        });
        best
    }
}
