//! Strided matrix products on flat buffers.
//!
//! Large products go through nalgebra's `gemm` on views, which dispatches to
//! `matrixmultiply`'s runtime-detected AVX2/AVX-512 kernels. When any
//! dimension is at most [`SMALL_DIM`] nalgebra would fall back to its own
//! loop (which, with a row-strided left operand, trips a debug precondition
//! in nalgebra 0.35), so those products use the plain loops below.

use nalgebra::{Dyn, MatrixView, MatrixViewMut};

/// Products with a dimension at most this use the plain loops.
pub(crate) const SMALL_DIM: usize = 5;

/// `C ← A·B + beta·C` with `A` (m×k, strides `a_rs`, `a_cs`), `B` (k×n,
/// strides `b_rs`, `b_cs`) and `C` (m×n, column-major, contiguous, the first
/// `m·n` entries of `c`). `beta` is 0 or 1; with 0, `C` is not read.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn gemm(
    m: usize,
    n: usize,
    k: usize,
    a: &[f64],
    a_rs: usize,
    a_cs: usize,
    b: &[f64],
    b_rs: usize,
    b_cs: usize,
    beta: f64,
    c: &mut [f64],
) {
    let c = &mut c[..m * n];
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if beta == 0.0 {
            c.iter_mut().for_each(|v| *v = 0.0);
        }
        return;
    }
    if m > SMALL_DIM && n > SMALL_DIM && k > SMALL_DIM {
        let av = MatrixView::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides(
            &a[..span(m, k, a_rs, a_cs)],
            m,
            k,
            a_rs,
            a_cs,
        );
        let bv = MatrixView::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides(
            &b[..span(k, n, b_rs, b_cs)],
            k,
            n,
            b_rs,
            b_cs,
        );
        let mut cv =
            MatrixViewMut::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_mut(c, m, n, 1, m);
        cv.gemm(1.0, &av, &bv, beta);
        return;
    }
    if beta == 0.0 {
        c.iter_mut().for_each(|v| *v = 0.0);
    }
    if a_rs == 1 {
        // Column axpy: C[:, j] += A[:, p] · B[p, j].
        for (j, cj) in c.chunks_exact_mut(m).enumerate() {
            for p in 0..k {
                let bpj = b[p * b_rs + j * b_cs];
                if bpj != 0.0 {
                    let ap = &a[p * a_cs..p * a_cs + m];
                    for (ci, ai) in cj.iter_mut().zip(ap) {
                        *ci += ai * bpj;
                    }
                }
            }
        }
    } else {
        // Row-strided A (a transpose): dot products.
        for (j, cj) in c.chunks_exact_mut(m).enumerate() {
            for (i, ci) in cj.iter_mut().enumerate() {
                let mut s = 0.0;
                for p in 0..k {
                    s += a[i * a_rs + p * a_cs] * b[p * b_rs + j * b_cs];
                }
                *ci += s;
            }
        }
    }
}

/// Minimal slice length of a strided rows×cols operand.
#[inline]
pub(crate) fn span(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
    }
}
