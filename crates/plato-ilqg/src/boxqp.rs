//! Projected-Newton QP under box constraints (Tassa, Mansard & Todorov 2014,
//! "Control-limited differential dynamic programming").

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use crate::config::BoxQpConfig;

/// Result of [`box_qp`].
#[derive(Debug, Clone)]
pub struct BoxQpSolution<const N: usize> {
    /// Minimiser `x` of `½ xᵀ H x + gᵀ x` subject to `lower <= x <= upper`.
    pub x: SVector<f64, N>,
    /// `true` for the free dimensions, `false` for those clamped at a bound
    /// with the gradient pushing outwards.
    pub free: [bool; N],
    /// Cholesky factor of `H` restricted to the free subspace: `H` with the
    /// rows and columns of clamped dimensions replaced by those of the
    /// identity. Solving with a right-hand side whose clamped entries are zero
    /// gives the free-subspace solution padded with zeros.
    pub factor: Cholesky<f64, Const<N>>,
    /// Newton iterations used (0 when the unconstrained minimiser is
    /// feasible).
    pub iterations: usize,
}

/// `H` with the rows and columns of clamped dimensions replaced by the
/// identity's.
#[inline]
pub(crate) fn masked_hessian<const N: usize>(
    h: &SMatrix<f64, N, N>,
    free: &[bool; N],
) -> SMatrix<f64, N, N> {
    let mut m = *h;
    for i in 0..N {
        if !free[i] {
            for j in 0..N {
                m[(i, j)] = 0.0;
                m[(j, i)] = 0.0;
            }
            m[(i, i)] = 1.0;
        }
    }
    m
}

#[inline]
fn masked_vector<const N: usize>(v: &SVector<f64, N>, free: &[bool; N]) -> SVector<f64, N> {
    let mut m = *v;
    for i in 0..N {
        if !free[i] {
            m[i] = 0.0;
        }
    }
    m
}

#[inline]
fn clamp<const N: usize>(
    x: &SVector<f64, N>,
    lower: &SVector<f64, N>,
    upper: &SVector<f64, N>,
) -> SVector<f64, N> {
    let mut y = *x;
    for i in 0..N {
        y[i] = y[i].max(lower[i]).min(upper[i]);
    }
    y
}

#[inline]
fn objective<const N: usize>(
    h: &SMatrix<f64, N, N>,
    g: &SVector<f64, N>,
    x: &SVector<f64, N>,
) -> f64 {
    x.dot(&(h * x * 0.5 + g))
}

/// Minimises `½ xᵀ H x + gᵀ x` subject to `lower <= x <= upper` by projected
/// Newton steps on the free subspace with an Armijo projected line search,
/// warm-started at `x0` (clamped into the box).
///
/// If `H` is positive definite and the unconstrained minimiser `−H⁻¹ g` is
/// feasible, it is returned at once. Returns `None` if `H` restricted to the
/// free subspace is not positive definite (the caller raises its
/// regularisation). Bounds may be infinite; `lower <= upper` is assumed.
pub fn box_qp<const N: usize>(
    h: &SMatrix<f64, N, N>,
    g: &SVector<f64, N>,
    lower: &SVector<f64, N>,
    upper: &SVector<f64, N>,
    x0: &SVector<f64, N>,
    config: &BoxQpConfig,
) -> Option<BoxQpSolution<N>> {
    const ARMIJO: f64 = 0.1;
    const BACKTRACK: f64 = 0.5;
    const MIN_STEP: f64 = 1e-12;
    let all_free = [true; N];
    let mut factored: Option<([bool; N], Cholesky<f64, Const<N>>)> = None;
    if let Some(chol) = Cholesky::new(*h) {
        let x = -chol.solve(g);
        if (0..N).all(|i| x[i] >= lower[i] && x[i] <= upper[i]) {
            return Some(BoxQpSolution {
                x,
                free: all_free,
                factor: chol,
                iterations: 0,
            });
        }
        factored = Some((all_free, chol));
    }
    let start = if x0.iter().all(|v| v.is_finite()) {
        *x0
    } else {
        SVector::zeros()
    };
    let mut x = clamp(&start, lower, upper);
    let mut value = objective(h, g, &x);
    let mut iterations = 0;
    for _ in 0..config.max_iterations {
        let grad = g + h * x;
        let free = free_set(&x, &grad, lower, upper);
        if free.iter().all(|f| !f) {
            break;
        }
        let chol = match &factored {
            Some((set, chol)) if *set == free => *chol,
            _ => {
                let chol = Cholesky::new(masked_hessian(h, &free))?;
                factored = Some((free, chol));
                chol
            }
        };
        let grad_free = masked_vector(&grad, &free);
        if grad_free.norm() <= config.gradient_tolerance {
            break;
        }
        iterations += 1;
        let dir = -chol.solve(&grad_free);
        let full = x + dir;
        if (0..N).all(|i| full[i] >= lower[i] && full[i] <= upper[i]) {
            // The full Newton step is the exact minimiser on the free
            // subspace: accept it without a (roundoff-limited) decrease test.
            let v = objective(h, g, &full);
            x = full;
            value = v;
            continue;
        }
        let mut step = 1.0;
        let mut accepted = None;
        while step >= MIN_STEP {
            let candidate = clamp(&(x + dir * step), lower, upper);
            let v = objective(h, g, &candidate);
            if v - value <= ARMIJO * grad.dot(&(candidate - x)) {
                accepted = Some((candidate, v));
                break;
            }
            step *= BACKTRACK;
        }
        let Some((candidate, v)) = accepted else {
            break;
        };
        let improvement = value - v;
        x = candidate;
        value = v;
        if improvement <= 1e-14 * value.abs().max(1e-300) {
            break;
        }
    }
    let grad = g + h * x;
    let free = free_set(&x, &grad, lower, upper);
    let factor = match factored {
        Some((set, chol)) if set == free => chol,
        _ => Cholesky::new(masked_hessian(h, &free))?,
    };
    Some(BoxQpSolution {
        x,
        free,
        factor,
        iterations,
    })
}

#[inline]
fn free_set<const N: usize>(
    x: &SVector<f64, N>,
    grad: &SVector<f64, N>,
    lower: &SVector<f64, N>,
    upper: &SVector<f64, N>,
) -> [bool; N] {
    let mut free = [true; N];
    for i in 0..N {
        if (x[i] <= lower[i] && grad[i] > 0.0) || (x[i] >= upper[i] && grad[i] < 0.0) {
            free[i] = false;
        }
    }
    free
}
