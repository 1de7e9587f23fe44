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

use nalgebra::{Cholesky, SMatrix};
use plato_dynamics::Dynamics;

use super::{Ilqg, Pin};
use crate::boxqp::{box_qp, masked_hessian};
use crate::config::RegularisationKind;

/// `add + a b` by column axpys into a copy of `add` (one pass, no
/// temporaries; vectorises well at these sizes).
#[inline(always)]
pub(super) fn mul_add<const R: usize, const K: usize, const C: usize>(
    add: &SMatrix<f64, R, C>,
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    let mut out = *add;
    for j in 0..C {
        let mut col = [0.0f64; R];
        col.copy_from_slice(out.column(j).as_slice());
        for k in 0..K {
            let s = b[(k, j)];
            let ak = a.column(k);
            for (c, v) in col.iter_mut().zip(ak.as_slice()) {
                *c += v * s;
            }
        }
        out.column_mut(j).as_mut_slice().copy_from_slice(&col);
    }
    out
}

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

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// Riccati sweep with the box QP; writes the `b_*` buffers and `dv1`,
    /// `dv2`.
    pub(super) fn backward<D>(&mut self, dynamics: &D) -> Backward
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
    {
        let lower = dynamics.control_lower();
        let upper = dynamics.control_upper();
        let mu = self.reg;
        let kind = self.config.regularisation.kind;
        let qp_cfg = self.config.box_qp;
        let mut vx = self.term.lx;
        let mut vxx = self.term.lxx;
        symmetrise(&mut vxx);
        let mut dv1 = 0.0;
        let mut dv2 = 0.0;
        let mut qp_iterations = 0;
        let mut clamped_count = 0;
        for t in (0..self.horizon).rev() {
            let fx = &self.fx[t];
            let fu = &self.fu[t];
            let e = &self.exp[t];
            // nalgebra's `tr_mul` is slow at these sizes: transpose once and
            // use the (vectorised) column-axpy products.
            let fxt = fx.transpose();
            let fut = fu.transpose();
            let qu = e.lu + fut * vx;
            let vu = vxx * fu;
            let mut quu = mul_add(&e.luu, &fut, &vu);
            symmetrise(&mut quu);
            let qux = mul_add(&e.lux, &vu.transpose(), fx);
            if !quu.iter().all(|v| v.is_finite()) {
                return Backward::NonFinite(t);
            }
            let (quu_r, qux_r) = if mu > 0.0 {
                match kind {
                    RegularisationKind::Control => {
                        (quu + SMatrix::<f64, NU, NU>::identity() * mu, qux)
                    }
                    RegularisationKind::State => (quu + fut * fu * mu, qux + fut * fx * mu),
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
            let Some(qp) = box_qp(&quu_r, &qu, &lo, &hi, &self.sol.feedforward[t], &qp_cfg) else {
                return Backward::Indefinite(t);
            };
            qp_iterations += qp.iterations;
            let k = qp.x;
            // Feedback only on free dimensions strictly inside the box: a
            // free control sitting on its bound can only move inwards, so a
            // linear feedback on it would be clamped in the forward pass and
            // the local model would credit corrections that cannot happen
            // (first-order ascent). Such dimensions keep their feed-forward
            // step `k` but get no feedback; the gains of the others are
            // computed on the reduced free subspace.
            // Pinned controls (see `Pin`) get no feedback either.
            let mut feedback = qp.free;
            for i in 0..NU {
                if feedback[i]
                    && (u[i] <= lower[i] || u[i] >= upper[i] || self.pins[t][i] != Pin::Free)
                {
                    feedback[i] = false;
                }
            }
            let factor = if feedback == qp.free {
                qp.factor
            } else {
                match Cholesky::new(masked_hessian(&quu_r, &feedback)) {
                    Some(c) => c,
                    None => return Backward::Indefinite(t),
                }
            };
            let mut rhs = qux_r;
            let mut clamped = [false; NU];
            for i in 0..NU {
                if !feedback[i] {
                    clamped[i] = true;
                    clamped_count += 1;
                    for j in 0..NDX {
                        rhs[(i, j)] = 0.0;
                    }
                }
            }
            let gain = -factor.solve(&rhs);
            // Value update with the unregularised Q terms:
            // Vx = Qx + Kᵀ (Quu k + Qu) + Quxᵀ k,
            // Vxx = Qxx + Kᵀ Quu K + Kᵀ Qux + Quxᵀ K = Qxx + Z + Zᵀ with
            // Z = Kᵀ (½ Quu K + Qux).
            let quu_k = quu * k;
            if t > 0 {
                // (The value at knot 0 is never used.)
                let qx = e.lx + fxt * vx;
                let mut qxx = mul_add(&e.lxx, &fxt, &(vxx * fx));
                symmetrise(&mut qxx);
                let gt = gain.transpose();
                vx = qx + gt * (quu_k + qu) + qux.transpose() * k;
                let z = gt * mul_add(&qux, &(quu * 0.5), &gain);
                // Symmetric by construction: `z[(r, c)] + z[(c, r)]` is the
                // same sum either way round and `qxx` is symmetrised.
                vxx = qxx;
                for c in 0..NDX {
                    for r in 0..NDX {
                        vxx[(r, c)] += z[(r, c)] + z[(c, r)];
                    }
                }
            }
            dv1 += k.dot(&qu);
            dv2 += k.dot(&quu_k);
            self.b_gains[t] = gain;
            self.b_ff[t] = k;
            self.b_clamped[t] = clamped;
            self.b_quu[t] = quu;
            self.b_quu_reg[t] = quu_r;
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
}
