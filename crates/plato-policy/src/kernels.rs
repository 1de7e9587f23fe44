//! The matrix products of the batched passes: register-tiled kernels on
//! column-major slices, written with pulp's SIMD vectors (safe, compiled
//! for the instruction set that pulp's runtime dispatch chose: AVX2 + FMA
//! on current x86-64).
//!
//! `C (m × n) = A (m × k) · B (k × n)`: `A` column-major or transposed
//! ([`AOperand`]), `C` column-major with leading dimension `m`, and `B`
//! read either by columns ([`BOperand::Columns`], `B = X`) or by rows
//! ([`BOperand::Rows`], `B = Xᵀ`). `m` must be a multiple of the vector
//! width (the passes pad their row dimensions to it). Every entry of `C`
//! is one chain of fused multiply-adds over `p = 0..k` in order, so the
//! result does not depend on the vector width or the tiling. A tile of
//! `MR` vectors × `NR` columns is accumulated in registers and finished
//! ([`Finish`]) before it is stored once.

use pulp::Simd;

use crate::real::Lanes;

/// Tile rows, in vectors, of the widest kernel.
const MR_MAX: usize = 2;
/// Tile columns of the kernel with `MR_MAX` row vectors (twice as many
/// with one).
const NR: usize = 4;

/// How the left operand `A` (`m × k`) is stored.
#[derive(Debug, Clone, Copy)]
pub(crate) enum AOperand<'a, T> {
    /// Column-major with leading dimension `ld`: `A(i, p) = data[i + p ld]`.
    Columns { data: &'a [T], ld: usize },
    /// The transpose of a column-major matrix with leading dimension `ld`:
    /// `A(i, p) = data[p + i ld]` for `i` below `rows`, zero below that
    /// (padding rows).
    Transposed {
        data: &'a [T],
        ld: usize,
        rows: usize,
    },
}

/// How the right operand `B` (`k × n`) is stored.
#[derive(Debug, Clone, Copy)]
pub(crate) enum BOperand<'a, T> {
    /// Column-major with leading dimension `ld`: `B(p, j) = data[p + j ld]`.
    Columns { data: &'a [T], ld: usize },
    /// The transpose of a column-major matrix with leading dimension `ld`:
    /// `B(p, j) = data[j + p ld]`.
    Rows { data: &'a [T], ld: usize },
}

/// What is done to a finished tile of `A B` before it is stored into `C`.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Finish<'a, T> {
    /// `C = A B`.
    Plain,
    /// `C = A B + b`, `b` one entry per row (length `m`).
    Bias(&'a [T]),
    /// `C = relu(A B + b)`.
    BiasRelu(&'a [T]),
    /// `C = (A B) ⊙ [x > 0]` for `x` shaped as `C` (the ReLU derivative at
    /// the activations `x`).
    ReluMask(&'a [T]),
    /// `C = (A B) ⊙ (1 − x²)` (the tanh derivative at the activations `x`).
    TanhMask(&'a [T]),
}

/// Length of the packing buffer that [`gemm`] needs for products with at
/// most `k` terms per entry and vectors of `lanes` entries.
pub(crate) fn pack_len(k: usize, lanes: usize) -> usize {
    k * MR_MAX * lanes
}

/// `C ← finish(A B)` (see the module docs), and with `sums` the row sums
/// of the finished `C` added into `sums` (length `m`). Each block of rows
/// of `A` is first copied into `pack` (at least [`pack_len`] long), so
/// that the kernel reads it contiguously.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm<S: Simd, T: Lanes>(
    simd: S,
    c: &mut [T],
    (m, n, k): (usize, usize, usize),
    a: AOperand<'_, T>,
    b: BOperand<'_, T>,
    finish: Finish<'_, T>,
    mut sums: Option<&mut [T]>,
    pack: &mut [T],
) {
    let lanes = T::lanes::<S>();
    let rows = m / lanes;
    let mut i = 0;
    while i < rows {
        let left = rows - i;
        let mr = if left >= MR_MAX { MR_MAX } else { left };
        let i0 = i * lanes;
        let span = mr * lanes;
        let panel = &mut pack[..k * span];
        pack_rows::<S, T>(panel, a, i0, span, k);
        let a = &*panel;
        let mut j = 0;
        // Two row vectors by four columns, or one by eight: eight
        // independent accumulators either way (two FMA units, latency 4).
        let nr_max = if mr == MR_MAX { NR } else { 2 * NR };
        while j < n {
            let left = n - j;
            let nr = if left >= nr_max {
                nr_max
            } else if left >= NR {
                NR
            } else {
                left
            };
            let tile = Tile { i0, j0: j, m, k };
            let s = sums.as_deref_mut();
            match (mr, nr) {
                (2, 4) => tile.run::<S, T, 2, 4>(simd, c, a, b, finish, s),
                (2, 3) => tile.run::<S, T, 2, 3>(simd, c, a, b, finish, s),
                (2, 2) => tile.run::<S, T, 2, 2>(simd, c, a, b, finish, s),
                (2, _) => tile.run::<S, T, 2, 1>(simd, c, a, b, finish, s),
                (_, 8) => tile.run::<S, T, 1, 8>(simd, c, a, b, finish, s),
                (_, 4) => tile.run::<S, T, 1, 4>(simd, c, a, b, finish, s),
                (_, 3) => tile.run::<S, T, 1, 3>(simd, c, a, b, finish, s),
                (_, 2) => tile.run::<S, T, 1, 2>(simd, c, a, b, finish, s),
                (_, _) => tile.run::<S, T, 1, 1>(simd, c, a, b, finish, s),
            }
            j += nr;
        }
        i += mr;
    }
}

/// Copies rows `i0..i0 + span` of `A` (`k` columns) into `panel`, column
/// after column.
#[inline(always)]
fn pack_rows<S: Simd, T: Lanes>(
    panel: &mut [T],
    a: AOperand<'_, T>,
    i0: usize,
    span: usize,
    k: usize,
) {
    match a {
        AOperand::Columns { data, ld } => {
            for (dst, src) in panel.chunks_exact_mut(span).zip(data[i0..].chunks(ld)) {
                let (dv, _) = T::vectors_mut::<S>(dst);
                let (sv, _) = T::vectors::<S>(&src[..span]);
                for (d, s) in dv.iter_mut().zip(sv) {
                    *d = *s;
                }
            }
        }
        AOperand::Transposed { data, ld, rows } => {
            for r in 0..span {
                let i = i0 + r;
                if i < rows {
                    let src = &data[i * ld..][..k];
                    for (dst, s) in panel.chunks_exact_mut(span).zip(src) {
                        dst[r] = *s;
                    }
                } else {
                    for dst in panel.chunks_exact_mut(span) {
                        dst[r] = T::ZERO;
                    }
                }
            }
        }
    }
}

/// One tile of `C`: rows `i0..i0 + MR · lanes`, columns `j0..j0 + NR`.
#[derive(Debug, Clone, Copy)]
struct Tile {
    i0: usize,
    j0: usize,
    m: usize,
    k: usize,
}

impl Tile {
    /// Accumulates, finishes and stores the tile.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn run<S: Simd, T: Lanes, const MR: usize, const NC: usize>(
        self,
        simd: S,
        c: &mut [T],
        a: &[T],
        b: BOperand<'_, T>,
        finish: Finish<'_, T>,
        sums: Option<&mut [T]>,
    ) {
        let acc = match b {
            BOperand::Columns { data, ld } => {
                let cols: [&[T]; NC] =
                    std::array::from_fn(|j| &data[(self.j0 + j) * ld..][..self.k]);
                self.accumulate::<S, T, MR, NC>(simd, a, |p| std::array::from_fn(|j| cols[j][p]))
            }
            BOperand::Rows { data, ld } => self.accumulate::<S, T, MR, NC>(simd, a, |p| {
                let row = &data[p * ld + self.j0..][..NC];
                std::array::from_fn(|j| row[j])
            }),
        };
        self.store::<S, T, MR, NC>(simd, c, acc, finish, sums);
    }

    /// `Σ_p A[i0.., p] · B(p, j0 + j)` for the tile, from the packed rows
    /// `a` of the tile (`k` runs of `MR` vectors), `b_row(p)` giving the
    /// tile's `NC` entries of row `p` of `B`.
    #[inline(always)]
    fn accumulate<S: Simd, T: Lanes, const MR: usize, const NC: usize>(
        self,
        simd: S,
        a: &[T],
        b_row: impl Fn(usize) -> [T; NC],
    ) -> [[T::V<S>; MR]; NC] {
        let lanes = T::lanes::<S>();
        let zero = T::splat(simd, T::ZERO);
        let mut acc = [[zero; MR]; NC];
        let (av, _) = T::vectors::<S>(&a[..self.k * MR * lanes]);
        for (p, col) in av.chunks_exact(MR).enumerate() {
            let av: [T::V<S>; MR] = std::array::from_fn(|r| col[r]);
            let bp = b_row(p);
            for j in 0..NC {
                let bv = T::splat(simd, bp[j]);
                for r in 0..MR {
                    acc[j][r] = T::mul_add(simd, av[r], bv, acc[j][r]);
                }
            }
        }
        acc
    }

    /// Finishes the tile and stores it into `C` (and its row sums).
    #[inline(always)]
    fn store<S: Simd, T: Lanes, const MR: usize, const NC: usize>(
        self,
        simd: S,
        c: &mut [T],
        acc: [[T::V<S>; MR]; NC],
        finish: Finish<'_, T>,
        mut sums: Option<&mut [T]>,
    ) {
        let lanes = T::lanes::<S>();
        let span = MR * lanes;
        let one = T::splat(simd, T::ONE);
        for (j, acc_j) in acc.iter().enumerate() {
            let at = (self.j0 + j) * self.m + self.i0;
            let mut v = *acc_j;
            match finish {
                Finish::Plain => {}
                Finish::Bias(bias) | Finish::BiasRelu(bias) => {
                    let (bv, _) = T::vectors::<S>(&bias[self.i0..][..span]);
                    for r in 0..MR {
                        v[r] = T::vadd(simd, v[r], bv[r]);
                    }
                    if let Finish::BiasRelu(_) = finish {
                        for x in v.iter_mut() {
                            *x = T::relu(simd, *x);
                        }
                    }
                }
                Finish::ReluMask(x) => {
                    let (xv, _) = T::vectors::<S>(&x[at..][..span]);
                    for r in 0..MR {
                        v[r] = T::relu_mask(simd, v[r], xv[r]);
                    }
                }
                Finish::TanhMask(x) => {
                    let (xv, _) = T::vectors::<S>(&x[at..][..span]);
                    for r in 0..MR {
                        let d = T::vsub(simd, one, T::vmul(simd, xv[r], xv[r]));
                        v[r] = T::vmul(simd, v[r], d);
                    }
                }
            }
            let (cv, _) = T::vectors_mut::<S>(&mut c[at..][..span]);
            cv[..MR].copy_from_slice(&v);
            if let Some(s) = sums.as_deref_mut() {
                let (sv, _) = T::vectors_mut::<S>(&mut s[self.i0..][..span]);
                for r in 0..MR {
                    sv[r] = T::vadd(simd, sv[r], v[r]);
                }
            }
        }
    }
}
