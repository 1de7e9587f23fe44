//! Quaternion and rotation helpers on raw `(w, x, y, z)` 4-vectors.
//!
//! Internal to the crate: the state vectors store quaternions scalar-first,
//! while nalgebra's `Quaternion::coords` is scalar-last, so the hot paths work
//! on plain `Vector4` values in the state's order.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Matrix4x3, Vector3, Vector4};

/// Hamilton product `a ⊗ b` of scalar-first quaternions.
#[inline]
pub(crate) fn mul(a: &Vector4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )
}

/// Conjugate `q*`.
#[inline]
pub(crate) fn conj(q: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(q[0], -q[1], -q[2], -q[3])
}

/// Vector part of a quaternion.
#[inline]
pub(crate) fn vec_part(q: &Vector4<f64>) -> Vector3<f64> {
    Vector3::new(q[1], q[2], q[3])
}

/// Quaternion exponential of the rotation vector `phi` (radians):
/// `exp(phi / 2) = (cos(|phi|/2), sin(|phi|/2) phi/|phi|)`.
#[inline]
pub(crate) fn exp_rotation(phi: &Vector3<f64>) -> Vector4<f64> {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    // sin(theta/2)/theta, with its Taylor series near zero.
    let (c, s) = if theta < 1e-4 {
        (1.0 - theta2 / 8.0, 0.5 - theta2 / 48.0)
    } else {
        let half = 0.5 * theta;
        (half.cos(), half.sin() / theta)
    };
    Vector4::new(c, s * phi[0], s * phi[1], s * phi[2])
}

/// Rotation vector of a unit quaternion (radians), on the short arc: `q` and
/// `-q` give the same answer, of norm at most π.
#[inline]
pub(crate) fn log_rotation(q: &Vector4<f64>) -> Vector3<f64> {
    let (w, v) = if q[0] < 0.0 {
        (-q[0], -vec_part(q))
    } else {
        (q[0], vec_part(q))
    };
    let n = v.norm();
    // 2 atan2(n, w) / n, which tends to 2 / w as n -> 0.
    let factor = if n < f64::EPSILON {
        2.0 / w.max(f64::MIN_POSITIVE)
    } else {
        2.0 * n.atan2(w) / n
    };
    v * factor
}

/// Robust normalisation: divides by the largest magnitude first so that tiny
/// or huge (finite) quaternions do not underflow or overflow. Returns `None`
/// for an all-zero or non-finite quaternion.
#[inline]
pub(crate) fn normalize(q: &Vector4<f64>) -> Option<Vector4<f64>> {
    let m = q.amax();
    if !(m > 0.0 && m.is_finite()) {
        return None;
    }
    let s = q / m;
    Some(s / s.norm())
}

/// `R(q)` in homogeneous form `(w² − |u|²) I + 2 u uᵀ + 2 w [u]×`: the
/// body-to-world rotation for a unit `q`, and `|q|²` times it otherwise.
#[inline]
pub(crate) fn rotation(q: &Vector4<f64>) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let (wx, wy, wz) = (w * x, w * y, w * z);
    let ww = w * w;
    Matrix3::new(
        ww + xx - yy - zz,
        2.0 * (xy - wz),
        2.0 * (xz + wy),
        2.0 * (xy + wz),
        ww - xx + yy - zz,
        2.0 * (yz - wx),
        2.0 * (xz - wy),
        2.0 * (yz + wx),
        ww - xx - yy + zz,
    )
}

/// Skew-symmetric cross-product matrix: `skew(a) b = a × b`.
#[inline]
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// `Ξ(q)`: `q ⊗ (0, ω) = Ξ(q) ω`.
#[inline]
pub(crate) fn xi(q: &Vector4<f64>) -> Matrix4x3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    Matrix4x3::new(-x, -y, -z, w, -z, y, z, w, -x, -y, x, w)
}

/// `Ω(ω)`: `q ⊗ (0, ω) = Ω(ω) q`.
#[inline]
pub(crate) fn omega_right(w: &Vector3<f64>) -> Matrix4<f64> {
    let (a, b, c) = (w[0], w[1], w[2]);
    Matrix4::new(
        0.0, -a, -b, -c, //
        a, 0.0, c, -b, //
        b, -c, 0.0, a, //
        c, b, -a, 0.0,
    )
}

/// `Im(q* ⊗ p) = G(q) p`, the 3 × 4 map from a quaternion perturbation `p`
/// at `q` to (half) the body-frame rotation vector.
#[inline]
pub(crate) fn im_conj_left(q: &Vector4<f64>) -> Matrix3x4<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    Matrix3x4::new(-x, w, z, -y, -y, -z, w, x, -z, y, -x, w)
}

/// `∂(R(q) a)/∂q` (`sign = 1`) or `∂(R(q)ᵀ a)/∂q` (`sign = −1`) for fixed
/// `a` (homogeneous `R`), a 3 × 4 matrix: the `w` column is
/// `2 (w a ± u × a)` and the `u` block `2 ((u·a) I + u aᵀ − a uᵀ) ∓ 2 w [a]×`.
#[inline(always)]
fn d_rotate_signed(q: &Vector4<f64>, a: &Vector3<f64>, sign: f64) -> Matrix3x4<f64> {
    let w = q[0];
    let u = [q[1], q[2], q[3]];
    let a = [a[0], a[1], a[2]];
    let ua = u[0] * a[0] + u[1] * a[1] + u[2] * a[2];
    let uxa = [
        u[1] * a[2] - u[2] * a[1],
        u[2] * a[0] - u[0] * a[2],
        u[0] * a[1] - u[1] * a[0],
    ];
    let sk = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]];
    let sw = sign * w;
    let mut m = Matrix3x4::zeros();
    for i in 0..3 {
        m[(i, 0)] = 2.0 * (w * a[i] + sign * uxa[i]);
        for j in 0..3 {
            let diag = if i == j { ua } else { 0.0 };
            m[(i, 1 + j)] = 2.0 * (diag + u[i] * a[j] - a[i] * u[j] - sw * sk[i][j]);
        }
    }
    m
}

/// `∂(R(q) a)/∂q` for fixed `a` (homogeneous `R`), a 3 × 4 matrix.
#[inline]
pub(crate) fn d_rotate_dq(q: &Vector4<f64>, a: &Vector3<f64>) -> Matrix3x4<f64> {
    d_rotate_signed(q, a, 1.0)
}

/// `∂(R(q)ᵀ a)/∂q` for fixed `a` (homogeneous `R`), a 3 × 4 matrix.
#[inline]
pub(crate) fn d_rotate_transpose_dq(q: &Vector4<f64>, a: &Vector3<f64>) -> Matrix3x4<f64> {
    d_rotate_signed(q, a, -1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q_of(w: f64, x: f64, y: f64, z: f64) -> Vector4<f64> {
        Vector4::new(w, x, y, z).normalize()
    }

    #[test]
    fn rotation_matches_nalgebra() {
        let q = q_of(0.3, -0.5, 0.7, 0.2);
        let nq = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[0], q[1], q[2], q[3],
        ));
        let diff = rotation(&q) - nq.to_rotation_matrix().into_inner();
        assert!(diff.amax() < 1e-14, "{diff}");
    }

    #[test]
    fn product_matrices_agree_with_mul() {
        let q = Vector4::new(0.3, -0.5, 0.7, 0.2);
        let w = Vector3::new(0.4, -1.1, 2.0);
        let p = Vector4::new(0.0, w[0], w[1], w[2]);
        let direct = mul(&q, &p);
        assert!((xi(&q) * w - direct).amax() < 1e-15);
        assert!((omega_right(&w) * q - direct).amax() < 1e-15);
        let r = Vector4::new(-0.2, 0.9, 0.1, -0.4);
        let im = vec_part(&mul(&conj(&q), &r));
        assert!((im_conj_left(&q) * r - im).amax() < 1e-15);
    }

    #[test]
    fn exp_log_round_trip() {
        for phi in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-9, -2e-9, 3e-10),
            Vector3::new(0.3, -1.2, 2.0),
            Vector3::new(0.0, 3.1, 0.0),
        ] {
            let back = log_rotation(&exp_rotation(&phi));
            assert!((back - phi).amax() < 1e-12, "{phi} -> {back}");
        }
    }

    #[test]
    fn rotation_derivatives_match_finite_differences() {
        let q = Vector4::new(0.3, -0.5, 0.7, 0.2);
        let a = Vector3::new(0.4, -1.1, 2.0);
        let h = 1e-6;
        let (d, dt) = (d_rotate_dq(&q, &a), d_rotate_transpose_dq(&q, &a));
        for j in 0..4 {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let fd = (rotation(&qp) * a - rotation(&qm) * a) / (2.0 * h);
            let fdt = (rotation(&qp).transpose() * a - rotation(&qm).transpose() * a) / (2.0 * h);
            assert!((d.column(j) - fd).amax() < 1e-8);
            assert!((dt.column(j) - fdt).amax() < 1e-8);
        }
    }
}
