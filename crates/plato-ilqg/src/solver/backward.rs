//! The backward (Riccati) pass of [`Ilqg`]: a child module of `solver`, so
//! it works on the solver's private buffers directly.
//!
//! `Qxx`, `Quu` (also after regularisation) and `Vxx` are symmetrised at
//! every knot. Their products `fxᵀ V' fx` and `fuᵀ V' fu` are symmetric
//! in exact arithmetic only; the rounding leaves an antisymmetric part that
//! is carried back through every knot and, on an open-loop unstable system,
//! grows like the product of the two largest eigenvalue moduli per knot
//! (a relative gain error of 1e-4 after 100 knots at spectral radius 1.15
//! without it, 1e-14 with it).

use nalgebra::{Cholesky, SMatrix, SVector};
use plato_dynamics::Dynamics;

use super::{Ilqg, Pin};
use crate::boxqp::{box_qp, masked_hessian};
use crate::config::RegularisationKind;
use crate::cost::StageExpansion;
use crate::products::{cholesky_solve, mul, mul_add, mul_add_into};

/// How a backward pass ended.
pub(super) enum Backward {
    Ok,
    Indefinite(usize),
    NonFinite(usize),
}

/// `m ← (m + mᵀ) / 2`, exactly symmetric (each pair is averaged once).
#[inline(always)]
fn symmetrise<const N: usize>(m: &mut SMatrix<f64, N, N>) {
    for c in 0..N {
        for r in (c + 1)..N {
            let v = 0.5 * (m[(r, c)] + m[(c, r)]);
            m[(r, c)] = v;
            m[(c, r)] = v;
        }
    }
}

/// The control-side terms of the local Q-function at one knot.
struct QTerms<const NDX: usize, const NU: usize> {
    qu: SVector<f64, NU>,
    quu: SMatrix<f64, NU, NU>,
    qux: SMatrix<f64, NU, NDX>,
}

/// The step of one knot: feed-forward `k`, gain `K` (zero rows where
/// `clamped`), the regularised `Q̂uu` and the box-QP iterations.
struct KnotStep<const NDX: usize, const NU: usize> {
    k: SVector<f64, NU>,
    gain: SMatrix<f64, NU, NDX>,
    clamped: [bool; NU],
    quu_reg: SMatrix<f64, NU, NU>,
    qp_iterations: usize,
}

/// The backward pass with its arguments, for the instruction-set dispatch
/// (the sweep is inlined into each target).
struct Sweep<'a, const NX: usize, const NDX: usize, const NU: usize> {
    solver: &'a mut Ilqg<NX, NDX, NU>,
    lower: SVector<f64, NU>,
    upper: SVector<f64, NU>,
}

impl<const NX: usize, const NDX: usize, const NU: usize> pulp::WithSimd for Sweep<'_, NX, NDX, NU> {
    type Output = Backward;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Backward {
        self.solver.sweep(&self.lower, &self.upper)
    }
}

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// Riccati sweep with the box QP; writes the `b_*` buffers and `dv1`,
    /// `dv2`. Compiled for AVX2 too, and run that way where the CPU has it
    /// (the same arithmetic: see [`crate::products`]).
    pub(super) fn backward<D>(&mut self, dynamics: &D) -> Backward
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        pulp::Arch::new().dispatch(Sweep {
            lower: dynamics.control_lower(),
            upper: dynamics.control_upper(),
            solver: self,
        })
    }

    #[inline(always)]
    fn sweep(&mut self, lower: &SVector<f64, NU>, upper: &SVector<f64, NU>) -> Backward {
        let mut vx = self.term.lx;
        let mut vxx = self.term.lxx;
        symmetrise(&mut vxx);
        let mut dv1 = 0.0;
        let mut dv2 = 0.0;
        let mut qp_iterations = 0;
        let mut clamped_count = 0;
        for t in (0..self.horizon).rev() {
            // Transposed once: the products below are then column axpys.
            let fxt = self.fx[t].transpose();
            let fut = self.fu[t].transpose();
            let q = self.q_terms(t, &fut, &vx, &vxx);
            if !q.quu.iter().all(|v| v.is_finite()) {
                return Backward::NonFinite(t);
            }
            let Some(step) = self.knot_step(t, &q, &fut, lower, upper) else {
                return Backward::Indefinite(t);
            };
            qp_iterations += step.qp_iterations;
            clamped_count += step.clamped.iter().filter(|c| **c).count();
            let quu_k = mul(&q.quu, &step.k);
            if t > 0 {
                // (The value at knot 0 is never used.)
                self.value_update(t, &fxt, &q, &step, &quu_k, &mut vx, &mut vxx);
            }
            dv1 += step.k.dot(&q.qu);
            dv2 += step.k.dot(&quu_k);
            self.b_gains[t] = step.gain;
            self.b_ff[t] = step.k;
            self.b_clamped[t] = step.clamped;
            self.b_quu[t] = q.quu;
            self.b_quu_reg[t] = step.quu_reg;
        }
        if !(dv1.is_finite() && dv2.is_finite() && vxx.iter().all(|v| v.is_finite())) {
            // Locate the first knot with a non-finite expansion for the error.
            let knot = (0..self.horizon)
                .find(|&t| !self.b_ff[t].iter().all(|v| v.is_finite()))
                .unwrap_or(0);
            return Backward::NonFinite(knot);
        }
        self.dv1 = dv1;
        self.dv2 = dv2;
        self.sol.stats.box_qp_iterations = qp_iterations;
        self.sol.stats.clamped = clamped_count;
        Backward::Ok
    }

    /// `Qu = lu + fuᵀ V'x`, `Quu = luu + fuᵀ V'xx fu` (symmetrised),
    /// `Qux = lux + fuᵀ V'xx fx` at knot `t`.
    #[inline(always)]
    fn q_terms(
        &self,
        t: usize,
        fut: &SMatrix<f64, NU, NDX>,
        vx: &SVector<f64, NDX>,
        vxx: &SMatrix<f64, NDX, NDX>,
    ) -> QTerms<NDX, NU> {
        let e: &StageExpansion<NDX, NU> = &self.exp[t];
        let qu = e.lu + mul(fut, vx);
        let vu = mul(vxx, &self.fu[t]);
        let mut quu = mul_add(&e.luu, fut, &vu);
        symmetrise(&mut quu);
        let qux = mul_add(&e.lux, &vu.transpose(), &self.fx[t]);
        QTerms { qu, quu, qux }
    }

    /// Regularisation, box QP and feedback gain at knot `t`; `None` if a
    /// Hessian is not positive definite.
    #[inline(always)]
    fn knot_step(
        &self,
        t: usize,
        q: &QTerms<NDX, NU>,
        fut: &SMatrix<f64, NU, NDX>,
        lower: &SVector<f64, NU>,
        upper: &SVector<f64, NU>,
    ) -> Option<KnotStep<NDX, NU>> {
        let mu = self.reg;
        let (quu, qux) = (q.quu, q.qux);
        let (quu_r, qux_r) = if mu > 0.0 {
            match self.config.regularisation.kind {
                RegularisationKind::Control => (quu + SMatrix::<f64, NU, NU>::identity() * mu, qux),
                RegularisationKind::State => {
                    let (fu, fx) = (&self.fu[t], &self.fx[t]);
                    (quu + fut * fu * mu, qux + fut * fx * mu)
                }
            }
        } else {
            (quu, qux)
        };
        let mut quu_r = quu_r;
        symmetrise(&mut quu_r);
        let u = &self.sol.controls[t];
        let mut lo = lower - u;
        let mut hi = upper - u;
        // A pinned control is held at its bound (a box of zero width).
        for i in 0..NU {
            match self.pins[t][i] {
                Pin::Free => {}
                Pin::Lower => hi[i] = lo[i],
                Pin::Upper => lo[i] = hi[i],
            }
        }
        let qp = box_qp(
            &quu_r,
            &q.qu,
            &lo,
            &hi,
            &self.sol.feedforward[t],
            &self.config.box_qp,
        )?;
        // Feedback only on free dimensions strictly inside the box: a
        // free control sitting on its bound can only move inwards, so a
        // linear feedback on it would be clamped in the forward pass and
        // the local model would credit corrections that cannot happen
        // (first-order ascent). Such dimensions keep their feed-forward
        // step `k` but get no feedback; the gains of the others are
        // computed on the reduced free subspace. Pinned controls (see
        // `Pin`) get no feedback either.
        let mut feedback = qp.free;
        for i in 0..NU {
            if feedback[i] && (u[i] <= lower[i] || u[i] >= upper[i] || self.pins[t][i] != Pin::Free)
            {
                feedback[i] = false;
            }
        }
        let factor = if feedback == qp.free {
            qp.factor
        } else {
            Cholesky::new(masked_hessian(&quu_r, &feedback))?
        };
        let mut rhs = qux_r;
        let mut clamped = [false; NU];
        for i in 0..NU {
            if !feedback[i] {
                clamped[i] = true;
                for j in 0..NDX {
                    rhs[(i, j)] = 0.0;
                }
            }
        }
        Some(KnotStep {
            k: qp.x,
            gain: -cholesky_solve(&factor, &rhs),
            clamped,
            quu_reg: quu_r,
            qp_iterations: qp.iterations,
        })
    }

    /// The value at knot `t` from the unregularised Q terms:
    /// `Vx = Qx + Kᵀ (Quu k + Qu) + Quxᵀ k`,
    /// `Vxx = Qxx + Kᵀ Quu K + Kᵀ Qux + Quxᵀ K = Qxx + Z + Zᵀ` with
    /// `Z = Kᵀ (½ Quu K + Qux)`; `vx`, `vxx` hold the next knot's value on
    /// entry.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn value_update(
        &self,
        t: usize,
        fxt: &SMatrix<f64, NDX, NDX>,
        q: &QTerms<NDX, NU>,
        step: &KnotStep<NDX, NU>,
        quu_k: &SVector<f64, NU>,
        vx: &mut SVector<f64, NDX>,
        vxx: &mut SMatrix<f64, NDX, NDX>,
    ) {
        let e = &self.exp[t];
        let qx = e.lx + mul(fxt, vx);
        // `Qxx = lxx + fxᵀ V'xx fx`, built in `vxx` (V'xx is read first).
        let vxx_fx = mul(vxx, &self.fx[t]);
        *vxx = e.lxx;
        mul_add_into(vxx, fxt, &vxx_fx);
        symmetrise(vxx);
        let gt = step.gain.transpose();
        *vx = qx + mul(&gt, &(quu_k + q.qu)) + mul(&q.qux.transpose(), &step.k);
        let z = mul(&gt, &mul_add(&q.qux, &(q.quu * 0.5), &step.gain));
        // Symmetric by construction: `z[(r, c)] + z[(c, r)]` is the same sum
        // either way round and `Qxx` is symmetrised.
        for c in 0..NDX {
            for r in 0..NDX {
                vxx[(r, c)] += z[(r, c)] + z[(c, r)];
            }
        }
    }
}
