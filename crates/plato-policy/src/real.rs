//! The arithmetic type of the batched passes: `f64` (exact loss and
//! gradient, `Arithmetic::F64` training) or `f32` (the default training).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Sub, SubAssign};

use std::marker::PhantomData;

use pulp::{Arch, Simd, WithSimd};

/// Arithmetic type of the batched passes.
pub(crate) trait Real:
    Copy
    + Default
    + PartialEq
    + PartialOrd
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    fn of(v: f64) -> Self;
    fn to_f64(self) -> f64;
    fn tanh(self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
}

macro_rules! impl_real {
    ($t:ty) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn tanh(self) -> Self {
                <$t>::tanh(self)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
        }
    };
}
impl_real!(f32);
impl_real!(f64);

/// The SIMD vectors of `T` for the instruction set `S` that pulp's runtime
/// dispatch chose, and the few operations the kernels use on them.
pub(crate) trait Lanes: Real {
    /// A vector of `T` (e.g. eight `f32` under AVX2).
    type V<S: Simd>: Copy;
    /// Number of `T` in a vector.
    fn lanes<S: Simd>() -> usize;
    /// `x` as vectors (unaligned) and the remaining scalars.
    fn vectors<S: Simd>(x: &[Self]) -> (&[Self::V<S>], &[Self]);
    /// `x` as mutable vectors and the remaining scalars.
    fn vectors_mut<S: Simd>(x: &mut [Self]) -> (&mut [Self::V<S>], &mut [Self]);
    fn splat<S: Simd>(simd: S, x: Self) -> Self::V<S>;
    /// `a · b + c`, fused (one rounding).
    fn mul_add<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>, c: Self::V<S>) -> Self::V<S>;
    fn vadd<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>) -> Self::V<S>;
    fn vsub<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>) -> Self::V<S>;
    fn vmul<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>) -> Self::V<S>;
    /// `a` where `a > 0`, else 0 (also for NaN): ReLU.
    fn relu<S: Simd>(simd: S, a: Self::V<S>) -> Self::V<S>;
    /// `g` where `a > 0`, else 0: `g` times the ReLU derivative at the
    /// activation `a` (0 at the kink).
    fn relu_mask<S: Simd>(simd: S, g: Self::V<S>, a: Self::V<S>) -> Self::V<S>;
}

macro_rules! impl_lanes {
    ($t:ty, $v:ident, $lanes:ident, $as:ident, $as_mut:ident, $splat:ident, $fma:ident, $add:ident,
     $sub:ident, $mul:ident, $gt:ident, $select:ident) => {
        impl Lanes for $t {
            type V<S: Simd> = S::$v;
            #[inline(always)]
            fn lanes<S: Simd>() -> usize {
                S::$lanes
            }
            #[inline(always)]
            fn vectors<S: Simd>(x: &[Self]) -> (&[Self::V<S>], &[Self]) {
                S::$as(x)
            }
            #[inline(always)]
            fn vectors_mut<S: Simd>(x: &mut [Self]) -> (&mut [Self::V<S>], &mut [Self]) {
                S::$as_mut(x)
            }
            #[inline(always)]
            fn splat<S: Simd>(simd: S, x: Self) -> Self::V<S> {
                simd.$splat(x)
            }
            #[inline(always)]
            fn mul_add<S: Simd>(
                simd: S,
                a: Self::V<S>,
                b: Self::V<S>,
                c: Self::V<S>,
            ) -> Self::V<S> {
                simd.$fma(a, b, c)
            }
            #[inline(always)]
            fn vadd<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>) -> Self::V<S> {
                simd.$add(a, b)
            }
            #[inline(always)]
            fn vsub<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>) -> Self::V<S> {
                simd.$sub(a, b)
            }
            #[inline(always)]
            fn vmul<S: Simd>(simd: S, a: Self::V<S>, b: Self::V<S>) -> Self::V<S> {
                simd.$mul(a, b)
            }
            #[inline(always)]
            fn relu<S: Simd>(simd: S, a: Self::V<S>) -> Self::V<S> {
                let zero = simd.$splat(0.0);
                simd.$select(simd.$gt(a, zero), a, zero)
            }
            #[inline(always)]
            fn relu_mask<S: Simd>(simd: S, g: Self::V<S>, a: Self::V<S>) -> Self::V<S> {
                let zero = simd.$splat(0.0);
                simd.$select(simd.$gt(a, zero), g, zero)
            }
        }
    };
}
impl_lanes!(
    f32,
    f32s,
    F32_LANES,
    as_simd_f32s,
    as_mut_simd_f32s,
    splat_f32s,
    mul_add_e_f32s,
    add_f32s,
    sub_f32s,
    mul_f32s,
    greater_than_f32s,
    select_f32s
);
impl_lanes!(
    f64,
    f64s,
    F64_LANES,
    as_simd_f64s,
    as_mut_simd_f64s,
    splat_f64s,
    mul_add_e_f64s,
    add_f64s,
    sub_f64s,
    mul_f64s,
    greater_than_f64s,
    select_f64s
);

/// [`Lanes::lanes`] of `T` under the instruction set pulp's dispatch picks.
struct LaneCount<T>(PhantomData<T>);

impl<T: Lanes> WithSimd for LaneCount<T> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> usize {
        T::lanes::<S>()
    }
}

/// The SIMD width of `T` that pulp's runtime dispatch runs the passes with
/// on this CPU (8 `f32` or 4 `f64` under AVX2).
pub(crate) fn dispatched_lanes<T: Lanes>() -> usize {
    Arch::new().dispatch(LaneCount::<T>(PhantomData))
}
