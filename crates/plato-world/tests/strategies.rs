//! Shared proptest strategies and helpers.

use nalgebra::Vector3;
use proptest::prelude::*;

/// A uniformly distributed unit vector.
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0f64..1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, phi)| {
        let s = (1.0 - z * z).sqrt();
        Vector3::new(s * phi.cos(), s * phi.sin(), z)
    })
}

/// A point with x in `[x0, x1]`, |y| <= `half_width`, z in `[z0, z1]` (m).
pub fn point_in(
    x0: f64,
    x1: f64,
    half_width: f64,
    z0: f64,
    z1: f64,
) -> impl Strategy<Value = Vector3<f64>> {
    (x0..x1, -half_width..half_width, z0..z1).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A sphere radius in [0, 1] m.
pub fn radius() -> impl Strategy<Value = f64> {
    0.0f64..1.0
}

/// A world seed.
pub fn seed() -> impl Strategy<Value = u64> {
    0u64..1000
}

/// Uniform unit vector from two uniforms in [0, 1).
pub fn unit_from(u: f64, v: f64) -> Vector3<f64> {
    let z = 2.0 * u - 1.0;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f64::consts::TAU * v;
    Vector3::new(s * phi.cos(), s * phi.sin(), z)
}
