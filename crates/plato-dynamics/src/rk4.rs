//! Classical RK4 with exact Jacobians for small Euclidean systems (used by
//! [`crate::Pendulum`] and [`crate::CartPole`]).

use nalgebra::{SMatrix, SVector};

/// One RK4 step of `x' = f(x, u)` with `u` held constant, and its exact
/// Jacobians with respect to `x` and `u`. `f` returns the derivative and
/// writes `∂f/∂x`, `∂f/∂u` at the given state.
///
/// With stage sensitivities `Sᵢ = ∂zᵢ/∂(x, u)`, `Kᵢ = A(zᵢ) Sᵢ + [0 | B(zᵢ)]`,
/// `S₂ = S₁ + h/2 K₁`, `S₃ = S₁ + h/2 K₂`, `S₄ = S₁ + h K₃` and
/// `∂x₊/∂(x, u) = S₁ + h/6 (K₁ + 2K₂ + 2K₃ + K₄)`.
#[inline]
pub(crate) fn step_with_jacobians<const N: usize, const M: usize, F>(
    f: F,
    x: &SVector<f64, N>,
    h: f64,
    fx: &mut SMatrix<f64, N, N>,
    fu: &mut SMatrix<f64, N, M>,
) -> SVector<f64, N>
where
    F: Fn(&SVector<f64, N>, &mut SMatrix<f64, N, N>, &mut SMatrix<f64, N, M>) -> SVector<f64, N>,
{
    let mut a = SMatrix::<f64, N, N>::zeros();
    let mut b = SMatrix::<f64, N, M>::zeros();
    // Sensitivities of the stage state to x (sx) and to u (su).
    let sx1 = SMatrix::<f64, N, N>::identity();
    let su1 = SMatrix::<f64, N, M>::zeros();

    let k1 = f(x, &mut a, &mut b);
    let (kx1, ku1) = (a * sx1, a * su1 + b);
    let z2 = x + 0.5 * h * k1;
    let (sx2, su2) = (sx1 + 0.5 * h * kx1, su1 + 0.5 * h * ku1);

    let k2 = f(&z2, &mut a, &mut b);
    let (kx2, ku2) = (a * sx2, a * su2 + b);
    let z3 = x + 0.5 * h * k2;
    let (sx3, su3) = (sx1 + 0.5 * h * kx2, su1 + 0.5 * h * ku2);

    let k3 = f(&z3, &mut a, &mut b);
    let (kx3, ku3) = (a * sx3, a * su3 + b);
    let z4 = x + h * k3;
    let (sx4, su4) = (sx1 + h * kx3, su1 + h * ku3);

    let k4 = f(&z4, &mut a, &mut b);
    let (kx4, ku4) = (a * sx4, a * su4 + b);

    let c = h / 6.0;
    *fx = sx1 + c * (kx1 + 2.0 * kx2 + 2.0 * kx3 + kx4);
    *fu = su1 + c * (ku1 + 2.0 * ku2 + 2.0 * ku3 + ku4);
    x + c * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// One RK4 step of `x' = f(x)` (the control already bound into `f`).
#[inline]
pub(crate) fn step<const N: usize, F>(f: F, x: &SVector<f64, N>, h: f64) -> SVector<f64, N>
where
    F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(x);
    let k2 = f(&(x + 0.5 * h * k1));
    let k3 = f(&(x + 0.5 * h * k2));
    let k4 = f(&(x + h * k3));
    x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}
