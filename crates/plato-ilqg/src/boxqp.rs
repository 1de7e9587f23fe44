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

/// The cached Cholesky factor of `H` on a free set.
type Factored<const N: usize> = Option<([bool; N], Cholesky<f64, Const<N>>)>;

/// The data of one box QP, borrowed.
struct Qp<'a, const N: usize> {
    h: &'a SMatrix<f64, N, N>,
    g: &'a SVector<f64, N>,
    lower: &'a SVector<f64, N>,
    upper: &'a SVector<f64, N>,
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
    let all_free = [true; N];
    let mut factored: Factored<N> = None;
    if let Some(chol) = Cholesky::new(*h) {
        let x = -chol.solve(g);
        if inside(&x, lower, upper) {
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
    let x = clamp(&start, lower, upper);
    let qp = Qp { h, g, lower, upper };
    let (x, iterations) = projected_newton(&qp, x, config, &mut factored)?;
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

/// Whether `x` lies in the box.
#[inline]
fn inside<const N: usize>(
    x: &SVector<f64, N>,
    lower: &SVector<f64, N>,
    upper: &SVector<f64, N>,
) -> bool {
    (0..N).all(|i| x[i] >= lower[i] && x[i] <= upper[i])
}

/// The projected-Newton iterations from the feasible `x`: returns the last
/// iterate and the number of Newton steps; `None` if `H` on a free set is
/// not positive definite. `factored` caches the last factorisation.
fn projected_newton<const N: usize>(
    qp: &Qp<'_, N>,
    mut x: SVector<f64, N>,
    config: &BoxQpConfig,
    factored: &mut Factored<N>,
) -> Option<(SVector<f64, N>, usize)> {
    let &Qp { h, g, lower, upper } = qp;
    let mut value = objective(h, g, &x);
    let mut iterations = 0;
    for _ in 0..config.max_iterations {
        let grad = g + h * x;
        let free = free_set(&x, &grad, lower, upper);
        if free.iter().all(|f| !f) {
            break;
        }
        let chol = match &*factored {
            Some((set, chol)) if *set == free => *chol,
            _ => {
                let chol = Cholesky::new(masked_hessian(h, &free))?;
                *factored = Some((free, chol));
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
        if inside(&full, lower, upper) {
            // The full Newton step is the exact minimiser on the free
            // subspace: accept it without a (roundoff-limited) decrease test.
            let v = objective(h, g, &full);
            x = full;
            value = v;
            continue;
        }
        let Some((candidate, v)) = projected_search(qp, &x, value, &grad, &dir) else {
            break;
        };
        let improvement = value - v;
        x = candidate;
        value = v;
        if improvement <= 1e-14 * value.abs().max(1e-300) {
            break;
        }
    }
    Some((x, iterations))
}

/// Armijo backtracking along the projected path `clamp(x + s dir)`, from
/// `s = 1` halving down to `1e-12`; the accepted point and its objective.
fn projected_search<const N: usize>(
    qp: &Qp<'_, N>,
    x: &SVector<f64, N>,
    value: f64,
    grad: &SVector<f64, N>,
    dir: &SVector<f64, N>,
) -> Option<(SVector<f64, N>, f64)> {
    const ARMIJO: f64 = 0.1;
    const BACKTRACK: f64 = 0.5;
    const MIN_STEP: f64 = 1e-12;
    let &Qp { h, g, lower, upper } = qp;
    let mut step = 1.0;
    while step >= MIN_STEP {
        let candidate = clamp(&(x + dir * step), lower, upper);
        let v = objective(h, g, &candidate);
        if v - value <= ARMIJO * grad.dot(&(candidate - x)) {
            return Some((candidate, v));
        }
        step *= BACKTRACK;
    }
    None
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
