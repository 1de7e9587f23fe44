//! Independent brute-force references: written differently from the crate
//! (candidate enumeration and closest points instead of slab intervals).

use nalgebra::{Vector2, Vector3};
use plato_world::{Obstacle, VerticalCylinder, WallBox};

/// A reference hit: distance (or None) and the margin (m) of the ray to the
/// nearest configuration where the hit/miss answer could flip.
#[derive(Debug, Clone, Copy)]
pub struct RefHit {
    pub distance: Option<f64>,
    pub margin: f64,
}

fn take(best: &mut Option<f64>, t: f64) {
    if best.is_none_or(|b| t < b) {
        *best = Some(t);
    }
}

/// Ray against a solid finite vertical cylinder: candidates are the side
/// entry (closest approach of the horizontal projection, then half-chord)
/// and the top cap crossing.
pub fn ray_cylinder(o: &Vector3<f64>, d: &Vector3<f64>, max: f64, c: &VerticalCylinder) -> RefHit {
    let rel = Vector2::new(o.x - c.x, o.y - c.y);
    let dxy = Vector2::new(d.x, d.y);
    let rho0 = rel.norm();
    let mut margin = f64::INFINITY;
    if rho0 < c.radius && o.z > 0.0 && o.z < c.height {
        let m = (c.radius - rho0).min(o.z).min(c.height - o.z);
        return RefHit {
            distance: Some(0.0),
            margin: m,
        };
    }
    let mut best = None;
    let a = dxy.norm_squared();
    if a > 0.0 {
        let tc = -rel.dot(&dxy) / a;
        let closest = rel + dxy * tc;
        let delta = closest.norm();
        margin = margin.min((delta - c.radius).abs());
        if delta <= c.radius {
            let half = ((c.radius * c.radius - delta * delta) / a).sqrt();
            let t = tc - half;
            if t >= 0.0 {
                let z = o.z + t * d.z;
                margin = margin
                    .min(z.abs())
                    .min((z - c.height).abs())
                    .min((t - max).abs());
                if z >= 0.0 && z <= c.height && t <= max {
                    take(&mut best, t);
                }
            }
        }
    }
    if d.z < 0.0 && o.z >= c.height {
        let t = (c.height - o.z) / d.z;
        let p = rel + dxy * t;
        margin = margin.min((p.norm() - c.radius).abs()).min((t - max).abs());
        if p.norm() <= c.radius && t <= max {
            take(&mut best, t);
        }
    }
    RefHit {
        distance: best,
        margin,
    }
}

/// World -> box frame (x along the box, y across, z up from the ground).
fn to_box(b: &WallBox, p: &Vector3<f64>) -> Vector3<f64> {
    let (s, c) = b.yaw.sin_cos();
    let r = Vector2::new(p.x - b.centre.x, p.y - b.centre.y);
    Vector3::new(c * r.x + s * r.y, -s * r.x + c * r.y, p.z)
}

fn dir_to_box(b: &WallBox, d: &Vector3<f64>) -> Vector3<f64> {
    let (s, c) = b.yaw.sin_cos();
    Vector3::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z)
}

/// Ray against a solid box: enumerate its six faces.
pub fn ray_box(o: &Vector3<f64>, d: &Vector3<f64>, max: f64, b: &WallBox) -> RefHit {
    let lo = to_box(b, o);
    let ld = dir_to_box(b, d);
    let lower = [-b.half_length, -b.half_thickness, 0.0];
    let upper = [b.half_length, b.half_thickness, b.height];
    let inside_margin = (0..3)
        .map(|i| (lo[i] - lower[i]).min(upper[i] - lo[i]))
        .fold(f64::INFINITY, f64::min);
    if inside_margin > 0.0 {
        return RefHit {
            distance: Some(0.0),
            margin: inside_margin,
        };
    }
    let mut best = None;
    let mut margin = f64::INFINITY;
    for axis in 0..3 {
        if ld[axis] == 0.0 {
            continue;
        }
        for plane in [lower[axis], upper[axis]] {
            let t = (plane - lo[axis]) / ld[axis];
            if t < 0.0 {
                continue;
            }
            let p = lo + ld * t;
            let mut m = f64::INFINITY;
            for k in 0..3 {
                if k != axis {
                    m = m.min((p[k] - lower[k]).min(upper[k] - p[k]));
                }
            }
            margin = margin.min(m.abs()).min((t - max).abs());
            if m >= 0.0 && t <= max {
                take(&mut best, t);
            }
        }
    }
    RefHit {
        distance: best,
        margin,
    }
}

/// Ray against everything (ground included).
pub fn ray_scene(o: &Vector3<f64>, d: &Vector3<f64>, max: f64, obstacles: &[Obstacle]) -> RefHit {
    let mut best = None;
    let mut margin = f64::INFINITY;
    if d.z < 0.0 {
        let t = -o.z / d.z;
        margin = margin.min((t - max).abs());
        if t <= max {
            take(&mut best, t);
        }
    }
    for ob in obstacles {
        let h = match ob {
            Obstacle::Cylinder(c) => ray_cylinder(o, d, max, c),
            Obstacle::Wall(b) => ray_box(o, d, max, b),
        };
        margin = margin.min(h.margin);
        if let Some(t) = h.distance {
            take(&mut best, t);
        }
    }
    RefHit {
        distance: best,
        margin,
    }
}

/// Signed distance from a point to a solid cylinder via the closest point.
pub fn sd_cylinder(p: &Vector3<f64>, c: &VerticalCylinder) -> f64 {
    let rel = Vector2::new(p.x - c.x, p.y - c.y);
    let rho = rel.norm();
    let inside = rho <= c.radius && p.z >= 0.0 && p.z <= c.height;
    if inside {
        -(c.radius - rho).min(p.z).min(c.height - p.z)
    } else {
        let qr = rho.min(c.radius);
        let qz = p.z.clamp(0.0, c.height);
        ((rho - qr).powi(2) + (p.z - qz).powi(2)).sqrt()
    }
}

/// Signed distance from a point to a solid box via the closest point.
pub fn sd_box(p: &Vector3<f64>, b: &WallBox) -> f64 {
    let l = to_box(b, p);
    let lower = [-b.half_length, -b.half_thickness, 0.0];
    let upper = [b.half_length, b.half_thickness, b.height];
    let inside = (0..3).all(|i| l[i] >= lower[i] && l[i] <= upper[i]);
    if inside {
        -(0..3)
            .map(|i| (l[i] - lower[i]).min(upper[i] - l[i]))
            .fold(f64::INFINITY, f64::min)
    } else {
        let mut d2 = 0.0;
        for i in 0..3 {
            let q = l[i].clamp(lower[i], upper[i]);
            d2 += (l[i] - q).powi(2);
        }
        d2.sqrt()
    }
}

/// Brute-force scene signed distance of a point (ground included) and the
/// gap between the smallest and the second smallest candidate.
pub fn sd_scene(p: &Vector3<f64>, obstacles: &[Obstacle]) -> (f64, f64) {
    let mut best = p.z;
    let mut second = f64::INFINITY;
    for ob in obstacles {
        let d = match ob {
            Obstacle::Cylinder(c) => sd_cylinder(p, c),
            Obstacle::Wall(b) => sd_box(p, b),
        };
        if d < best {
            second = best;
            best = d;
        } else if d < second {
            second = d;
        }
    }
    (best, second - best)
}
