//! Small numerical helpers of the task cost: the smoothed hinge and the
//! SO(3) rotation-vector error with its Jacobian.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Value, slope and Gauss–Newton curvature of the smoothed hinge
/// `φ_δ(s)` of width `δ > 0`:
///
/// ```text
/// φ_δ(s) = 0                 s ≤ 0
///        = s² / (2δ)         0 < s < δ      (quadratic zone)
///        = s − δ/2           s ≥ δ          (linear zone)
/// ```
///
/// `φ_δ` is C¹, lies within `δ/2` of the hinge `max(s, 0)` and equals it up
/// to the constant `δ/2` beyond the zone. The returned curvature is the
/// Gauss–Newton curvature of `φ_δ` seen as a squared residual
/// `φ = r²/2`, `r = √(2φ)`: `r'² = φ'² / (2φ)`, which is `1/δ` (exact) in the
/// quadratic zone and `1/(2s − δ)` (positive, whereas the exact second
/// derivative is 0) in the linear zone. It is continuous at `s = δ`.
#[inline]
pub(crate) fn smoothed_hinge(s: f64, delta: f64) -> (f64, f64, f64) {
    if s <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if s < delta {
        (s * s / (2.0 * delta), s / delta, 1.0 / delta)
    } else {
        (s - 0.5 * delta, 1.0, 1.0 / (2.0 * s - delta))
    }
}

/// Skew-symmetric matrix `[a]×` with `[a]× b = a × b`.
#[inline]
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation-vector error `e = Log(q*⁻¹ q)` (body frame, shortest rotation,
/// `|e| ≤ π`) and its Jacobian with respect to a body-frame perturbation
/// `q ← q ⊗ Exp(δθ)`: `∂e/∂δθ = J_r⁻¹(e)`, the inverse right Jacobian of SO(3),
///
/// ```text
/// J_r⁻¹(e) = I + ½[e]× + (1/θ² − cot(θ/2) / (2θ)) [e]×²,   θ = |e|,
/// ```
///
/// which stays finite up to `θ = π` (the coefficient tends to `1/π²`).
pub(crate) fn rotation_error(
    q: &UnitQuaternion<f64>,
    q_target: &UnitQuaternion<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let r = q_target.inverse() * q;
    let (mut w, mut v) = (r.w, r.imag());
    if w < 0.0 {
        w = -w;
        v = -v;
    }
    let n = v.norm();
    let theta = 2.0 * n.atan2(w);
    let e = if n > 1e-9 {
        v * (theta / n)
    } else {
        v * (2.0 / w)
    };
    let coef = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        1.0 / (theta * theta) - 1.0 / ((0.5 * theta).tan() * 2.0 * theta)
    };
    let s = skew(&e);
    let j = Matrix3::identity() + 0.5 * s + coef * s * s;
    (e, j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hinge_is_c1_and_close_to_the_hinge() {
        let d = 0.1;
        for i in -50..300 {
            let s = i as f64 * 1e-3;
            let (v, g, c) = smoothed_hinge(s, d);
            assert!(v >= 0.0 && (v - s.max(0.0)).abs() <= 0.5 * d + 1e-15);
            let h = 1e-7;
            let fd = (smoothed_hinge(s + h, d).0 - smoothed_hinge(s - h, d).0) / (2.0 * h);
            assert!((fd - g).abs() < 1e-5, "slope at {s}: {g} vs {fd}");
            assert!(c >= 0.0 && c <= 1.0 / d + 1e-12);
        }
        // Continuity of the curvature at the zone edge.
        let below = smoothed_hinge(d - 1e-12, d).2;
        let above = smoothed_hinge(d + 1e-12, d).2;
        assert!((below - above).abs() < 1e-6);
    }

    #[test]
    fn rotation_error_jacobian_matches_finite_differences() {
        let qt = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        for (r, p, y) in [
            (0.0, 0.0, 0.0),
            (0.4, 0.2, -1.0),
            (2.5, -0.3, 0.9),
            (0.0, 0.0, 3.0),
        ] {
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let (e, j) = rotation_error(&q, &qt);
            assert!(e.norm() <= std::f64::consts::PI + 1e-12);
            let h = 1e-6;
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = h;
                let ep = rotation_error(&(q * UnitQuaternion::from_scaled_axis(d)), &qt).0;
                let em = rotation_error(&(q * UnitQuaternion::from_scaled_axis(-d)), &qt).0;
                let col = (ep - em) / (2.0 * h);
                assert!(
                    (col - j.column(k)).norm() < 1e-6,
                    "col {k}: {col} vs {}",
                    j.column(k)
                );
            }
        }
    }

    #[test]
    fn rotation_error_of_identity_is_zero() {
        let q = UnitQuaternion::from_euler_angles(0.3, 0.1, -0.5);
        let (e, j) = rotation_error(&q, &q);
        assert!(e.norm() < 1e-12);
        assert!((j - Matrix3::identity()).norm() < 1e-12);
        // Sign of the quaternion does not matter.
        let neg = UnitQuaternion::new_unchecked(-q.into_inner());
        let (e2, _) = rotation_error(&neg, &UnitQuaternion::identity());
        let (e1, _) = rotation_error(&q, &UnitQuaternion::identity());
        assert!((e1 - e2).norm() < 1e-12);
    }
}
