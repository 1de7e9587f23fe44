//! The matrix products of the batched passes, on column-major slices,
//! through `faer::linalg::matmul::matmul` with `Par::Seq` (callers
//! parallelise over seeds, not inside a product). faer packs its operands
//! into a per-thread buffer that it allocates on the first large product of
//! each thread, so in steady state a product does not allocate.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::real::Real;

/// The column-major `rows × cols` matrix stored in `data[..rows * cols]`.
#[inline]
pub(crate) fn view<T>(data: &[T], rows: usize, cols: usize) -> MatRef<'_, T> {
    MatRef::from_column_major_slice(&data[..rows * cols], rows, cols)
}

/// `C ← A B` into the column-major `C` stored in `c[..a.nrows() * b.ncols()]`,
/// sequential.
#[inline]
pub(crate) fn product<T: Real>(c: &mut [T], a: MatRef<'_, T>, b: MatRef<'_, T>) {
    let (m, n) = (a.nrows(), b.ncols());
    let dst = MatMut::from_column_major_slice_mut(&mut c[..m * n], m, n);
    matmul(dst, Accum::Replace, a, b, T::ONE, Par::Seq);
}
