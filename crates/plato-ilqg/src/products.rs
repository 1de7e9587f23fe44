//! Fixed-size matrix products and the Cholesky solve of the backward pass,
//! written as plain loops the compiler vectorises (and, inside the
//! instruction-set dispatch, vectorises for AVX2).
//!
//! Each entry is summed in a fixed order, the order of nalgebra's own
//! fixed-size kernels that these replace, so that results are the same to
//! the bit: [`mul`] sums `Σ_k a_ik b_kj` from the first product, [`mul_add`]
//! adds the products to the addend one by one, and [`cholesky_solve`] is
//! nalgebra's forward then backward substitution. No fused multiply-adds are
//! used anywhere.

use nalgebra::{ArrayStorage, Cholesky, Const, SMatrix};

/// `a b`, each entry `((a_i0 b_0j + a_i1 b_1j) + a_i2 b_2j) + …` (`K >= 1`).
#[inline(always)]
pub(crate) fn mul<const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    // Column-major arrays: `a.data.0[k]` is column `k`.
    let (a, b) = (&a.data.0, &b.data.0);
    let mut out = [[0.0f64; R]; C];
    for (col, bj) in out.iter_mut().zip(b) {
        for (c, v) in col.iter_mut().zip(&a[0]) {
            *c = v * bj[0];
        }
        for k in 1..K {
            let s = bj[k];
            for (c, v) in col.iter_mut().zip(&a[k]) {
                *c += v * s;
            }
        }
    }
    SMatrix::from_data(ArrayStorage(out))
}

/// `add + a b`, each entry `((add_ij + a_i0 b_0j) + a_i1 b_1j) + …`, by
/// column axpys into a copy of `add` (one pass, no temporaries).
#[inline(always)]
pub(crate) fn mul_add<const R: usize, const K: usize, const C: usize>(
    add: &SMatrix<f64, R, C>,
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    let mut out = *add;
    mul_add_into(&mut out, a, b);
    out
}

/// `out += a b` in place, in [`mul_add`]'s order (the same entries to the
/// bit when `out` holds the addend): no result is copied out.
#[inline(always)]
pub(crate) fn mul_add_into<const R: usize, const K: usize, const C: usize>(
    out: &mut SMatrix<f64, R, C>,
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) {
    let (a, b) = (&a.data.0, &b.data.0);
    for (col, bj) in out.data.0.iter_mut().zip(b) {
        for (ak, s) in a.iter().zip(bj) {
            for (c, v) in col.iter_mut().zip(ak) {
                *c += v * s;
            }
        }
    }
}

/// `H⁻¹ b` for the Cholesky factor `L` of `H` (`L Lᵀ x = b`): per column,
/// forward substitution `xᵢ = bᵢ / Lᵢᵢ`, `b_r −= xᵢ L_ri` (r > i), then
/// back substitution `xᵢ = (xᵢ − Σ_{r>i} L_ri x_r) / Lᵢᵢ` with the sum
/// accumulated as nalgebra's dot product does (see [`dot_below`]).
#[inline(always)]
pub(crate) fn cholesky_solve<const N: usize, const C: usize>(
    factor: &Cholesky<f64, Const<N>>,
    b: &SMatrix<f64, N, C>,
) -> SMatrix<f64, N, C> {
    // Only the lower triangle of `l` is read (`l[i]` is column `i`).
    let l = &factor.l_dirty().data.0;
    let mut out = b.data.0;
    for x in out.iter_mut() {
        for i in 0..N {
            let coeff = x[i] / l[i][i];
            x[i] = coeff;
            for r in (i + 1)..N {
                x[r] -= coeff * l[i][r];
            }
        }
        for i in (0..N).rev() {
            let dot = dot_below(&l[i], x, i + 1);
            x[i] = (x[i] - dot) / l[i][i];
        }
    }
    SMatrix::from_data(ArrayStorage(out))
}

/// `Σ_{r ≥ from} a_r b_r` in the order of nalgebra's dot product of
/// dynamically sized columns: eight interleaved partial sums over whole
/// blocks of eight, merged into the result as `(s₀ + s₄) + (s₁ + s₅) + …`,
/// then the remaining products added one by one. Below eight terms (every
/// control dimension of this workspace) it is the plain sum from zero.
#[inline(always)]
fn dot_below<const N: usize>(a: &[f64; N], b: &[f64; N], from: usize) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut i = from;
    while N - i >= 8 {
        for (k, s) in acc.iter_mut().enumerate() {
            *s += a[i + k] * b[i + k];
        }
        i += 8;
    }
    let mut res = 0.0;
    for k in 0..4 {
        res += acc[k] + acc[k + 4];
    }
    for r in i..N {
        res += a[r] * b[r];
    }
    res
}

#[cfg(test)]
mod tests {
    use nalgebra::{Cholesky, SMatrix};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::{cholesky_solve, mul, mul_add, mul_add_into};

    fn random<const R: usize, const C: usize>(rng: &mut ChaCha8Rng) -> SMatrix<f64, R, C> {
        SMatrix::from_fn(|_, _| rng.random_range(-1.0..1.0))
    }

    fn same_bits<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) {
        for (x, y) in a.iter().zip(b.iter()) {
            assert_eq!(x.to_bits(), y.to_bits(), "{a} != {b}");
        }
    }

    fn check_products<const R: usize, const K: usize, const C: usize>(rng: &mut ChaCha8Rng) {
        let a = random::<R, K>(rng);
        let b = random::<K, C>(rng);
        let add = random::<R, C>(rng);
        same_bits(&mul(&a, &b), &(a * b));
        // nalgebra's `add + a b` as a gemm with β = 1, column by column.
        let mut expected = add;
        expected.gemm(1.0, &a, &b, 1.0);
        same_bits(&mul_add(&add, &a, &b), &expected);
        let mut in_place = add;
        mul_add_into(&mut in_place, &a, &b);
        same_bits(&in_place, &expected);
    }

    fn check_solve<const N: usize, const C: usize>(rng: &mut ChaCha8Rng) {
        let m = random::<N, N>(rng);
        let h = m * m.transpose() + SMatrix::<f64, N, N>::identity() * 0.1;
        let b = random::<N, C>(rng);
        let factor = Cholesky::new(h).expect("positive definite");
        same_bits(&cholesky_solve(&factor, &b), &factor.solve(&b));
    }

    #[test]
    fn products_match_nalgebra_to_the_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        for _ in 0..200 {
            check_products::<12, 12, 12>(&mut rng);
            check_products::<4, 12, 12>(&mut rng);
            check_products::<12, 12, 4>(&mut rng);
            check_products::<4, 12, 1>(&mut rng);
            check_products::<4, 4, 1>(&mut rng);
            check_products::<3, 1, 2>(&mut rng);
        }
    }

    #[test]
    fn cholesky_solve_matches_nalgebra_to_the_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        for _ in 0..200 {
            check_solve::<4, 12>(&mut rng);
            check_solve::<2, 4>(&mut rng);
            check_solve::<1, 3>(&mut rng);
            // Past eight terms nalgebra's dot products interleave.
            check_solve::<11, 12>(&mut rng);
            check_solve::<20, 3>(&mut rng);
        }
    }
}
