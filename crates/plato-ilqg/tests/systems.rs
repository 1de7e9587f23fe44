//! Test systems and an independent finite-horizon Riccati recursion.

use nalgebra::{SMatrix, SVector};
use plato_dynamics::Dynamics;

/// `x₊ = A x + B clamp(u) + c` on a vector space.
#[derive(Debug, Clone)]
pub struct LinearSystem<const N: usize, const M: usize> {
    pub a: SMatrix<f64, N, N>,
    pub b: SMatrix<f64, N, M>,
    pub c: SVector<f64, N>,
    pub lower: SVector<f64, M>,
    pub upper: SVector<f64, M>,
}

impl<const N: usize, const M: usize> LinearSystem<N, M> {
    pub fn unbounded(a: SMatrix<f64, N, N>, b: SMatrix<f64, N, M>, c: SVector<f64, N>) -> Self {
        Self {
            a,
            b,
            c,
            lower: SVector::repeat(f64::NEG_INFINITY),
            upper: SVector::repeat(f64::INFINITY),
        }
    }
}

impl<const N: usize, const M: usize> Dynamics<N, N, M> for LinearSystem<N, M> {
    fn dt(&self) -> f64 {
        0.1
    }
    fn step(&self, x: &SVector<f64, N>, u: &SVector<f64, M>) -> SVector<f64, N> {
        self.a * x + self.b * self.clamp_control(u) + self.c
    }
    fn step_with_jacobians(
        &self,
        x: &SVector<f64, N>,
        u: &SVector<f64, M>,
        fx: &mut SMatrix<f64, N, N>,
        fu: &mut SMatrix<f64, N, M>,
    ) -> SVector<f64, N> {
        *fx = self.a;
        *fu = self.b;
        self.step(x, u)
    }
    fn integrate(&self, x: &SVector<f64, N>, dx: &SVector<f64, N>) -> SVector<f64, N> {
        x + dx
    }
    fn difference(&self, x0: &SVector<f64, N>, x1: &SVector<f64, N>) -> SVector<f64, N> {
        x1 - x0
    }
    fn control_lower(&self) -> SVector<f64, M> {
        self.lower
    }
    fn control_upper(&self) -> SVector<f64, M> {
        self.upper
    }
    fn nominal_control(&self) -> SVector<f64, M> {
        SVector::zeros()
    }
}

/// Stage cost in absolute coordinates:
/// `½ xᵀ Lxx x + ½ uᵀ Luu u + uᵀ Lux x + lxᵀ x + luᵀ u + c`.
#[derive(Debug, Clone, Copy)]
pub struct LqStage<const N: usize, const M: usize> {
    pub lxx: SMatrix<f64, N, N>,
    pub luu: SMatrix<f64, M, M>,
    pub lux: SMatrix<f64, M, N>,
    pub lx: SVector<f64, N>,
    pub lu: SVector<f64, M>,
    pub c: f64,
}

impl<const N: usize, const M: usize> LqStage<N, M> {
    /// `½ (x − xr)ᵀ Q (x − xr) + ½ (u − ur)ᵀ R (u − ur)`.
    pub fn tracking(
        q: &SMatrix<f64, N, N>,
        r: &SMatrix<f64, M, M>,
        xr: &SVector<f64, N>,
        ur: &SVector<f64, M>,
    ) -> Self {
        Self {
            lxx: *q,
            luu: *r,
            lux: SMatrix::zeros(),
            lx: -(q * xr),
            lu: -(r * ur),
            c: 0.5 * (xr.dot(&(q * xr)) + ur.dot(&(r * ur))),
        }
    }

    /// Adds `λ/2 (u − k − Kp (x − xr))ᵀ P (u − k − Kp (x − xr))`.
    pub fn add_prior(
        &mut self,
        lambda: f64,
        k: &SVector<f64, M>,
        kp: &SMatrix<f64, M, N>,
        xr: &SVector<f64, N>,
        p: &SMatrix<f64, M, M>,
    ) {
        let m = k - kp * xr;
        let lp = p * lambda;
        self.luu += lp;
        self.lxx += kp.transpose() * lp * kp;
        self.lux -= lp * kp;
        self.lu -= lp * m;
        self.lx += kp.transpose() * (lp * m);
        self.c += 0.5 * m.dot(&(lp * m));
    }
}

/// Result of [`riccati`]: `u_t = K_t x_t + kk_t`, and `Quu_t`.
pub struct Riccati<const N: usize, const M: usize> {
    pub gains: Vec<SMatrix<f64, M, N>>,
    pub offsets: Vec<SVector<f64, M>>,
    pub quu: Vec<SMatrix<f64, M, M>>,
    pub p0: SMatrix<f64, N, N>,
    pub px0: SVector<f64, N>,
    pub c0: f64,
}

impl<const N: usize, const M: usize> Riccati<N, M> {
    /// Optimal cost from `x0`.
    pub fn cost(&self, x0: &SVector<f64, N>) -> f64 {
        0.5 * x0.dot(&(self.p0 * x0)) + self.px0.dot(x0) + self.c0
    }

    /// Optimal trajectory from `x0`.
    pub fn rollout(
        &self,
        sys: &LinearSystem<N, M>,
        x0: &SVector<f64, N>,
    ) -> (Vec<SVector<f64, N>>, Vec<SVector<f64, M>>) {
        let mut xs = vec![*x0];
        let mut us = Vec::new();
        for t in 0..self.gains.len() {
            let x = xs[t];
            let u = self.gains[t] * x + self.offsets[t];
            us.push(u);
            xs.push(sys.a * x + sys.b * u + sys.c);
        }
        (xs, us)
    }
}

/// Finite-horizon Riccati recursion with affine terms, written independently
/// of the solver (absolute coordinates, plain inverse).
pub fn riccati<const N: usize, const M: usize>(
    sys: &LinearSystem<N, M>,
    stages: &[LqStage<N, M>],
    terminal_q: &SMatrix<f64, N, N>,
    terminal_ref: &SVector<f64, N>,
) -> Riccati<N, M> {
    let (a, b, cd) = (sys.a, sys.b, sys.c);
    let mut p = *terminal_q;
    let mut px = -(terminal_q * terminal_ref);
    let mut c = 0.5 * terminal_ref.dot(&(terminal_q * terminal_ref));
    let t_len = stages.len();
    let mut gains = vec![SMatrix::zeros(); t_len];
    let mut offsets = vec![SVector::zeros(); t_len];
    let mut quus = vec![SMatrix::zeros(); t_len];
    for t in (0..t_len).rev() {
        let s = &stages[t];
        let pc = p * cd + px;
        // Symmetrised: rounding makes `Aᵀ P A` slightly asymmetric, and on an
        // unstable system an antisymmetric error grows like ρ(A)² per knot.
        let qxx = symmetric(&(s.lxx + a.transpose() * p * a));
        let quu = symmetric(&(s.luu + b.transpose() * p * b));
        let qux = s.lux + b.transpose() * p * a;
        let qx = s.lx + a.transpose() * pc;
        let qu = s.lu + b.transpose() * pc;
        let q0 = s.c + 0.5 * cd.dot(&(p * cd)) + px.dot(&cd) + c;
        let inv = quu.try_inverse().expect("Quu invertible");
        let k = -inv * qux;
        let kk = -inv * qu;
        p = symmetric(&(qxx + qux.transpose() * k));
        px = qx + qux.transpose() * kk;
        c = q0 + 0.5 * qu.dot(&kk);
        gains[t] = k;
        offsets[t] = kk;
        quus[t] = quu;
    }
    Riccati {
        gains,
        offsets,
        quu: quus,
        p0: p,
        px0: px,
        c0: c,
    }
}

/// `(m + mᵀ) / 2`.
pub fn symmetric<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (m + m.transpose()) * 0.5
}

/// Largest absolute difference relative to the largest magnitude of `b`.
pub fn rel_diff<const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
) -> f64 {
    (a - b).amax() / b.amax().max(1e-300)
}
