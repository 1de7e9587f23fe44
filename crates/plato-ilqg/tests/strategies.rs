//! Proptest strategies shared by the test modules.

use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;

use crate::systems::LinearSystem;

/// Matrix with entries uniform in `[-scale, scale]`.
pub fn matrix<const R: usize, const C: usize>(
    scale: f64,
) -> impl Strategy<Value = SMatrix<f64, R, C>> {
    prop::collection::vec(-scale..=scale, R * C).prop_map(|v| SMatrix::from_column_slice(&v))
}

/// Vector with entries uniform in `[-scale, scale]`.
pub fn vector<const N: usize>(scale: f64) -> impl Strategy<Value = SVector<f64, N>> {
    prop::collection::vec(-scale..=scale, N).prop_map(|v| SVector::from_column_slice(&v))
}

/// Symmetric positive-definite matrix `L Lᵀ + floor I`.
pub fn spd<const N: usize>(scale: f64, floor: f64) -> impl Strategy<Value = SMatrix<f64, N, N>> {
    matrix::<N, N>(scale).prop_map(move |l| l * l.transpose() + SMatrix::identity() * floor)
}

/// Random affine system `x₊ = (I + 0.3 E) x + B u + c`, unbounded controls.
pub fn linear_system<const N: usize, const M: usize>() -> impl Strategy<Value = LinearSystem<N, M>>
{
    linear_system_with::<N, M>(0.3)
}

/// Random affine system `x₊ = (I + spread E) x + B u + c`, `E` uniform in
/// `[-1, 1]`: small `spread` keeps the open loop close to neutral stability.
pub fn linear_system_with<const N: usize, const M: usize>(
    spread: f64,
) -> impl Strategy<Value = LinearSystem<N, M>> {
    (
        matrix::<N, N>(spread),
        matrix::<N, M>(1.0),
        vector::<N>(0.1),
    )
        .prop_map(|(e, b, c)| LinearSystem::unbounded(SMatrix::identity() + e, b, c))
}

/// A random quadratic tracking problem on a random linear system:
/// (system, Q, R, Qf, x_ref, u_ref, x0).
#[allow(clippy::type_complexity)]
pub fn lq_problem<const N: usize, const M: usize>() -> impl Strategy<
    Value = (
        LinearSystem<N, M>,
        SMatrix<f64, N, N>,
        SMatrix<f64, M, M>,
        SMatrix<f64, N, N>,
        SVector<f64, N>,
        SVector<f64, M>,
        SVector<f64, N>,
    ),
> {
    lq_problem_with::<N, M>(0.3)
}

/// [`lq_problem`] with a chosen open-loop spread (see [`linear_system_with`]).
#[allow(clippy::type_complexity)]
pub fn lq_problem_with<const N: usize, const M: usize>(
    spread: f64,
) -> impl Strategy<
    Value = (
        LinearSystem<N, M>,
        SMatrix<f64, N, N>,
        SMatrix<f64, M, M>,
        SMatrix<f64, N, N>,
        SVector<f64, N>,
        SVector<f64, M>,
        SVector<f64, N>,
    ),
> {
    (
        linear_system_with::<N, M>(spread),
        spd::<N>(1.0, 0.1),
        spd::<M>(1.0, 0.1),
        spd::<N>(2.0, 1.0),
        vector::<N>(1.0),
        vector::<M>(1.0),
        vector::<N>(2.0),
    )
}
