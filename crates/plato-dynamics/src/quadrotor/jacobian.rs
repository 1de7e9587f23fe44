//! The Jacobian recursion through the RK4 stages: reduced stage states,
//! their sensitivities along the 13 tangent and control directions, and the
//! stage products (fixed-size arrays, no allocation).

use nalgebra::SVector;

use super::State;

/// Reduced state of an RK4 stage: `(q, v, ω)` (position does not enter `f`).
pub(super) type Reduced = SVector<f64, 10>;
/// Number of sensitivity directions: `[dθ (3), dv (3), dω (3), du (4)]`.
pub(super) const NDIR: usize = 13;
/// Sensitivities of a reduced stage state, row-major: `s[r][c]` is the
/// derivative of reduced component `r` (q 0..4, v 4..7, ω 7..10) along
/// direction `c`. Rows are contiguous so that the stage products below are
/// vectorised axpys.
pub(super) type Sens = [[f64; NDIR]; 10];
/// Continuous-time Jacobian of the reduced derivative at a stage:
/// `a[r][j] = ∂k_r/∂z_j` (row-major) and `b[r][i] = ∂k_{4+r}/∂u_i`.
pub(super) struct StageJacobian {
    pub(super) a: [[f64; 10]; 10],
    pub(super) b: [[f64; 4]; 6],
}

/// `z + c k` on reduced vectors (a plain loop, which unrolls).
#[inline(always)]
pub(super) fn lin(z: &Reduced, c: f64, k: &Reduced) -> Reduced {
    let mut out = *z;
    for i in 0..10 {
        out[i] += c * k[i];
    }
    out
}

/// The RK4 result (before renormalisation) from the stage states
/// `z = [z₁, z₂, z₃, z₄]` (z₁ = z₀), their derivatives `k` and `p₀`:
/// `z₊ = z₀ + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`, `p₊ = p₀ + h/6 Σ wᵢ v(zᵢ)`.
#[inline(always)]
pub(super) fn rk4_result(x0: &State, z: [&Reduced; 4], k: [&Reduced; 4], h: f64) -> State {
    let c = h / 6.0;
    let mut out = State::zeros();
    for i in 0..3 {
        out[i] = x0[i] + c * (z[0][4 + i] + 2.0 * z[1][4 + i] + 2.0 * z[2][4 + i] + z[3][4 + i]);
    }
    for i in 0..10 {
        out[3 + i] = z[0][i] + c * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    out
}

/// `dst[t] += c * src[t]` over one sensitivity row.
#[inline(always)]
pub(super) fn axpy(dst: &mut [f64; NDIR], c: f64, src: &[f64; NDIR]) {
    for t in 0..NDIR {
        dst[t] += c * src[t];
    }
}

/// `Σ_col a[r][col] S[col]` over the listed columns, accumulated in
/// registers.
// Index loops with constant bounds: they unroll and vectorise reliably.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn row_combination<const N: usize>(
    a: &[f64; 10],
    s: &Sens,
    cols: [usize; N],
) -> [f64; NDIR] {
    let mut k = [0.0; NDIR];
    for col in cols {
        let c = a[col];
        for t in 0..NDIR {
            k[t] += c * s[col][t];
        }
    }
    k
}

/// Row `r` of a stage's `K = A S + [0 | B]` (the sensitivities of the stage
/// derivative). Structural zeros of `A` are skipped: q' does not depend on
/// v, v' depends on ω only through ω_z; q' receives no direct control input.
#[inline(always)]
pub(super) fn stage_row(j: &StageJacobian, s: &Sens, r: usize) -> [f64; NDIR] {
    let mut k = match r {
        0..4 => return row_combination(&j.a[r], s, [0, 1, 2, 3, 7, 8, 9]),
        4..7 => row_combination(&j.a[r], s, [0, 1, 2, 3, 4, 5, 6, 9]),
        _ => row_combination(&j.a[r], s, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
    };
    for i in 0..4 {
        k[9 + i] += j.b[r - 4][i];
    }
    k
}

/// Stage 1: the stage-2 input sensitivities `S₀ + c K₁`, using the
/// structure of `S₀` (rotation rows `½ Ξ(q)` in the `dθ` columns, identity
/// blocks for `dv` and `dω`, nothing in `du`): `K₁ = [A_q ½Ξ | A_v | A_ω |
/// B]`, about a tenth of the products of the general [`stage_next`]. The
/// sums run in the same order, so the result is the same to the bit (the
/// skipped terms are products with zero, which leave the partial sums
/// unchanged).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn stage_first(j: &StageJacobian, s0: &Sens, c: f64) -> Sens {
    let mut next = *s0;
    for r in 0..10 {
        let a = &j.a[r];
        let mut k = [0.0; NDIR];
        for t in 0..3 {
            let mut v = 0.0;
            for col in 0..4 {
                v += a[col] * s0[col][t];
            }
            k[t] = v;
        }
        // `0.0 + x`, not `x`: the general sum starts from zero (and so
        // turns a −0 into +0).
        for t in 3..9 {
            k[t] = 0.0 + a[t + 1];
        }
        if r >= 4 {
            for i in 0..4 {
                k[9 + i] = 0.0 + j.b[r - 4][i];
            }
        }
        for t in 0..NDIR {
            next[r][t] += c * k[t];
        }
    }
    next
}

/// Stages 1 to 3: the next stage's input sensitivities `S₀ + c K`.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn stage_next(j: &StageJacobian, s: &Sens, s0: &Sens, c: f64) -> Sens {
    let mut next = *s0;
    for r in 0..10 {
        let k = stage_row(j, s, r);
        for t in 0..NDIR {
            next[r][t] += c * k[t];
        }
    }
    next
}

/// Stage 4 and the RK4 combination of sensitivities:
/// `S₊ = S₀ + h/6 (K₁ + 2K₂ + 2K₃ + K₄) = (S₂ + 2S₃ + S₄ − S₀)/3 + h/6 K₄`
/// (using `S₂ = S₀ + h/2 K₁`, `S₃ = S₀ + h/2 K₂`, `S₄ = S₀ + h K₃`).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn stage_last(j: &StageJacobian, s: [&Sens; 4], h: f64) -> Sens {
    let [s0, s2, s3, s4] = s;
    let third = 1.0 / 3.0;
    let c = h / 6.0;
    let mut out = *s4;
    for r in 0..10 {
        let k = stage_row(j, s4, r);
        for t in 0..NDIR {
            out[r][t] = third * (s2[r][t] + 2.0 * s3[r][t] + s4[r][t] - s0[r][t]) + c * k[t];
        }
    }
    out
}
