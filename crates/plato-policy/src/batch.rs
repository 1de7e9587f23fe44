//! Batched forward/backward passes on preallocated buffers, generic over the
//! arithmetic type (`f64` for the exact loss and gradient and for
//! `Arithmetic::F64` training, `f32` for the default fast training).
//!
//! Layout: every batch matrix is column-major with one column per sample.
//! Products with every dimension above [`SMALL_DIM`] go through nalgebra's
//! `gemm` on strided views of the buffers, which dispatches to
//! `matrixmultiply`'s runtime-detected SIMD kernels (AVX2/AVX-512). When
//! `NU ≤ SMALL_DIM` the output layer is padded with zero rows to 8 so that
//! its products take that path too; other small products (tiny test
//! networks) use plain loops. (nalgebra's own fallback for small dynamic
//! products is avoided: with a row-strided operand it trips a debug
//! precondition in nalgebra 0.35.)

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Sub};

use nalgebra::{Dyn, MatrixView, MatrixViewMut};

use crate::config::Activation;
use crate::{Dataset, GaussianMlp};

/// Products with a dimension at most this use plain loops.
pub(crate) const SMALL_DIM: usize = 5;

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
    + 'static
{
    const ZERO: Self;
    fn of(v: f64) -> Self;
    fn to_f64(self) -> f64;
    fn tanh(self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `C ← A·B (+ C if accumulate)`; all of m, n, k above `SMALL_DIM`.
    #[allow(clippy::too_many_arguments)]
    fn gemm_big(
        m: usize,
        n: usize,
        k: usize,
        a: &[Self],
        a_rs: usize,
        a_cs: usize,
        b: &[Self],
        b_rs: usize,
        b_cs: usize,
        accumulate: bool,
        c: &mut [Self],
    );
}

macro_rules! impl_real {
    ($t:ty) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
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

            #[inline]
            fn gemm_big(
                m: usize,
                n: usize,
                k: usize,
                a: &[Self],
                a_rs: usize,
                a_cs: usize,
                b: &[Self],
                b_rs: usize,
                b_cs: usize,
                accumulate: bool,
                c: &mut [Self],
            ) {
                let av = MatrixView::<$t, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides(
                    &a[..span(m, k, a_rs, a_cs)],
                    m,
                    k,
                    a_rs,
                    a_cs,
                );
                let bv = MatrixView::<$t, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides(
                    &b[..span(k, n, b_rs, b_cs)],
                    k,
                    n,
                    b_rs,
                    b_cs,
                );
                let mut cv = MatrixViewMut::<$t, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_mut(
                    &mut c[..m * n],
                    m,
                    n,
                    1,
                    m,
                );
                cv.gemm(1.0, &av, &bv, if accumulate { 1.0 } else { 0.0 });
            }
        }
    };
}
impl_real!(f32);
impl_real!(f64);

/// Minimal slice length of a strided rows×cols operand.
#[inline]
fn span(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
    }
}

#[inline(always)]
fn act_apply<T: Real>(act: Activation, z: T) -> T {
    match act {
        Activation::Relu => {
            if z > T::ZERO {
                z
            } else {
                T::ZERO
            }
        }
        Activation::Tanh => z.tanh(),
    }
}

/// Derivative through the activation value `a = σ(z)`.
#[inline(always)]
fn act_derivative<T: Real>(act: Activation, a: T) -> T {
    match act {
        Activation::Relu => {
            if a > T::ZERO {
                T::of(1.0)
            } else {
                T::ZERO
            }
        }
        Activation::Tanh => T::of(1.0) - a * a,
    }
}

/// `C ← A·B (+ C)`, `C` m×n column-major contiguous, any sizes.
#[allow(clippy::too_many_arguments)]
fn gemm<T: Real>(
    m: usize,
    n: usize,
    k: usize,
    a: &[T],
    a_rs: usize,
    a_cs: usize,
    b: &[T],
    b_rs: usize,
    b_cs: usize,
    accumulate: bool,
    c: &mut [T],
) {
    let c = &mut c[..m * n];
    if m > SMALL_DIM && n > SMALL_DIM && k > SMALL_DIM {
        T::gemm_big(m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, accumulate, c);
        return;
    }
    if !accumulate {
        c.iter_mut().for_each(|v| *v = T::ZERO);
    }
    for (j, cj) in c.chunks_exact_mut(m).enumerate() {
        for p in 0..k {
            let bpj = b[p * b_rs + j * b_cs];
            if bpj != T::ZERO {
                for (i, ci) in cj.iter_mut().enumerate() {
                    *ci += a[i * a_rs + p * a_cs] * bpj;
                }
            }
        }
    }
}

/// Preallocated buffers for batched passes of one network shape.
///
/// The output layer is padded to `rows = 8` rows when `NU ≤ SMALL_DIM`
/// (zero weights, zero gradient rows), so that its three products also take
/// the SIMD `gemm` path; the padding never reaches the model's parameters.
#[derive(Debug, Clone)]
pub(crate) struct BatchWork<T> {
    pub cap: usize,
    sizes: Vec<usize>,
    /// Rows of each layer's (padded) weight matrix.
    rows: Vec<usize>,
    /// Model-layout offsets of each layer.
    offsets: Vec<usize>,
    /// Padded-layout offsets of each layer (weights, then `rows` biases).
    poffsets: Vec<usize>,
    /// The parameters converted to `T`, padded layout.
    weights: Vec<T>,
    /// Gradient of one pass, padded layout.
    pgrad: Vec<T>,
    /// `acts[l]`: `rows[l-1] × cap` (`sizes[0] × cap` for the whitened input).
    acts: Vec<Vec<T>>,
    g0: Vec<T>,
    g1: Vec<T>,
    /// Per layer `(offset, padded offset, fan_in, out, rows)`.
    layout: Vec<(usize, usize, usize, usize, usize)>,
}

impl<T: Real> BatchWork<T> {
    pub fn new(sizes: &[usize], cap: usize) -> Self {
        let cap = cap.max(1);
        let n_layers = sizes.len() - 1;
        let nu = sizes[n_layers];
        let mut rows: Vec<usize> = sizes[1..].to_vec();
        if nu <= SMALL_DIM {
            rows[n_layers - 1] = 8;
        }
        let (offsets, _) = crate::mlp::layer_layout(sizes);
        let mut poffsets = Vec::with_capacity(n_layers);
        let mut np = 0;
        for l in 0..n_layers {
            poffsets.push(np);
            np += rows[l] * sizes[l] + rows[l];
        }
        let max_w = sizes.iter().chain(&rows).copied().max().unwrap_or(1);
        let layout = (0..n_layers)
            .map(|l| (offsets[l], poffsets[l], sizes[l], sizes[l + 1], rows[l]))
            .collect();
        let mut acts = vec![vec![T::ZERO; sizes[0] * cap]];
        acts.extend(rows.iter().map(|&r| vec![T::ZERO; r * cap]));
        Self {
            cap,
            sizes: sizes.to_vec(),
            rows,
            offsets,
            poffsets,
            weights: vec![T::ZERO; np],
            pgrad: vec![T::ZERO; np],
            acts,
            g0: vec![T::ZERO; max_w * cap],
            g1: vec![T::ZERO; max_w * cap],
            layout,
        }
    }

    /// Adds the padded gradient of the last pass into `grad` (model layout).
    pub fn add_gradient_to(&self, grad: &mut [T]) {
        for l in 0..self.sizes.len() - 1 {
            let (fan_in, out, r) = (self.sizes[l], self.sizes[l + 1], self.rows[l]);
            let (off, poff) = (self.offsets[l], self.poffsets[l]);
            let dst = &mut grad[off..off + fan_in * out + out];
            let src = &self.pgrad[poff..poff + fan_in * r + r];
            let (dw, db) = dst.split_at_mut(out * fan_in);
            let (sw, sb) = src.split_at(r * fan_in);
            for (dcol, scol) in dw.chunks_exact_mut(out).zip(sw.chunks_exact(r)) {
                for (d, s) in dcol.iter_mut().zip(scol) {
                    *d += *s;
                }
            }
            for (d, s) in db.iter_mut().zip(sb) {
                *d += *s;
            }
        }
    }

    /// The padded gradient of the last pass, the padded `T` weights, and
    /// per layer `(model offset, padded offset, fan_in, out, padded rows)`.
    #[allow(clippy::type_complexity)]
    pub fn gradient_weights_layout(
        &mut self,
    ) -> (&[T], &mut [T], &[(usize, usize, usize, usize, usize)]) {
        (&self.pgrad, &mut self.weights, &self.layout)
    }

    /// Length of the padded parameter layout.
    pub fn padded_len(&self) -> usize {
        self.weights.len()
    }

    /// Writes the padded `T` weights back into `params` (model layout).
    pub fn store_weights(&self, params: &mut [f64]) {
        for &(off, poff, fan_in, out, rows) in &self.layout {
            let dst = &mut params[off..off + fan_in * out + out];
            let src = &self.weights[poff..poff + fan_in * rows + rows];
            let (dw, db) = dst.split_at_mut(out * fan_in);
            let (sw, sb) = src.split_at(rows * fan_in);
            for (dcol, scol) in dw.chunks_exact_mut(out).zip(sw.chunks_exact(rows)) {
                for (d, s) in dcol.iter_mut().zip(scol) {
                    *d = s.to_f64();
                }
            }
            for (d, s) in db.iter_mut().zip(sb) {
                *d = s.to_f64();
            }
        }
    }

    /// Copies (and converts) the model parameters into the padded buffers.
    pub fn load_weights(&mut self, params: &[f64]) {
        for l in 0..self.sizes.len() - 1 {
            let (fan_in, out, rows) = (self.sizes[l], self.sizes[l + 1], self.rows[l]);
            let (off, poff) = (self.offsets[l], self.poffsets[l]);
            let src = &params[off..off + fan_in * out + out];
            let dst = &mut self.weights[poff..poff + rows * fan_in + rows];
            if rows == out {
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = T::of(*s);
                }
            } else {
                let (dw, db) = dst.split_at_mut(rows * fan_in);
                let (sw, sb) = src.split_at(out * fan_in);
                for (dcol, scol) in dw.chunks_exact_mut(rows).zip(sw.chunks_exact(out)) {
                    for (d, s) in dcol.iter_mut().zip(scol) {
                        *d = T::of(*s);
                    }
                }
                for (d, s) in db.iter_mut().zip(sb) {
                    *d = T::of(*s);
                }
            }
        }
    }

    /// Forward (and with `grad_scale`, backward) pass over samples `idx` (at
    /// most `cap`) with the loaded weights. Returns the *sum* of the
    /// per-sample losses; with `Some(scale)` leaves `scale · ∂(sum)/∂θ` in the
    /// padded gradient buffer (see [`add_gradient_to`](Self::add_gradient_to)).
    pub fn pass<const NU: usize>(
        &mut self,
        model: &GaussianMlp<NU>,
        data: &Dataset<NU>,
        idx: &[usize],
        grad_scale: Option<f64>,
    ) -> f64 {
        let bsz = idx.len();
        debug_assert!(bsz <= self.cap);
        debug_assert_eq!(self.sizes, model.sizes);
        let d = self.sizes[0];
        let n_layers = self.sizes.len() - 1;
        let act = model.config.activation;
        let norm = &model.norm;
        let obs = data.observations_flat();
        let Self {
            sizes,
            rows,
            poffsets,
            weights,
            pgrad,
            acts,
            g0,
            g1,
            ..
        } = self;

        // Whitened inputs.
        for (col, &i) in acts[0].chunks_exact_mut(d).zip(idx) {
            let o = &obs[i * d..(i + 1) * d];
            for (((x, v), m), s) in col
                .iter_mut()
                .zip(o)
                .zip(&norm.input_mean)
                .zip(&norm.input_inv_std)
            {
                *x = T::of((v - m) * s);
            }
        }

        // Forward: Z = W X, then bias (and activation on hidden layers).
        for l in 0..n_layers {
            let (fan_in, r) = (sizes[l], rows[l]);
            let poff = poffsets[l];
            let w = &weights[poff..poff + fan_in * r];
            let b = &weights[poff + fan_in * r..poff + fan_in * r + r];
            let (lo, hi) = acts.split_at_mut(l + 1);
            let x = &lo[l][..fan_in * bsz];
            let z = &mut hi[0][..r * bsz];
            gemm(r, bsz, fan_in, w, 1, r, x, 1, fan_in, false, z);
            if l + 1 < n_layers {
                for col in z.chunks_exact_mut(r) {
                    for (v, bi) in col.iter_mut().zip(b) {
                        *v = act_apply(act, *v + *bi);
                    }
                }
            } else {
                for col in z.chunks_exact_mut(r) {
                    for (v, bi) in col.iter_mut().zip(b) {
                        *v += *bi;
                    }
                }
            }
        }

        // Loss (in f64) and output gradient.
        let c = norm.precision_scale;
        let s = &norm.output_std;
        let m = &norm.output_mean;
        let means = data.means_flat();
        let precs = data.precisions_flat();
        let gscale = grad_scale;
        let r_out = rows[n_layers - 1];
        // ∂ℓ/∂ŷ_k = 2 s_k (P S (ŷ − ŷ*))_k / c, times the caller's scale.
        let inv_c = 1.0 / c;
        let gfac: [f64; NU] = std::array::from_fn(|k| 2.0 * gscale.unwrap_or(0.0) * s[k] * inv_c);
        let mut total = 0.0;
        {
            let y = &acts[n_layers][..r_out * bsz];
            let gout = &mut g0[..r_out * bsz];
            for ((&i, yj), gj) in idx
                .iter()
                .zip(y.chunks_exact(r_out))
                .zip(gout.chunks_exact_mut(r_out))
            {
                let mu = &means[i * NU..(i + 1) * NU];
                let p = &precs[i * NU * NU..(i + 1) * NU * NU];
                // Raw-unit residual S (ŷ − ŷ*) = s ⊙ ŷ + m − μ*.
                let mut rs = [0.0; NU];
                for k in 0..NU {
                    rs[k] = s[k] * yj[k].to_f64() + m[k] - mu[k];
                }
                let mut li = 0.0;
                for k in 0..NU {
                    let pk = &p[k * NU..(k + 1) * NU]; // column k = row k (symmetric)
                    let mut q = 0.0;
                    for (pj, r) in pk.iter().zip(&rs) {
                        q += pj * r;
                    }
                    li += rs[k] * q;
                    if gscale.is_some() {
                        gj[k] = T::of(gfac[k] * q);
                    }
                }
                if gscale.is_some() {
                    gj[NU..].iter_mut().for_each(|v| *v = T::ZERO);
                }
                total += li * inv_c;
            }
        }

        if gscale.is_none() {
            return total;
        }

        // Backward. `g` holds ∂/∂Z of layer l. The bias gradient of the
        // output layer is the row sum of its G; that of a hidden layer is
        // accumulated while its G is formed.
        let mut g = g0;
        let mut h = g1;
        for l in (0..n_layers).rev() {
            let (fan_in, r) = (sizes[l], rows[l]);
            let poff = poffsets[l];
            let nw = fan_in * r;
            let x = &acts[l][..fan_in * bsz];
            let gl = &g[..r * bsz];
            {
                let (gw, gb) = pgrad[poff..poff + nw + r].split_at_mut(nw);
                // dW = G Xᵀ.
                gemm(r, fan_in, bsz, gl, 1, r, x, fan_in, 1, false, gw);
                if l + 1 == n_layers {
                    gb.iter_mut().for_each(|v| *v = T::ZERO);
                    for col in gl.chunks_exact(r) {
                        for (acc, v) in gb.iter_mut().zip(col) {
                            *acc += *v;
                        }
                    }
                }
            }
            if l > 0 {
                let w = &weights[poff..poff + nw];
                let hl = &mut h[..fan_in * bsz];
                // H = Wᵀ G, then ⊙ σ'(x): the G of layer l − 1.
                gemm(fan_in, bsz, r, w, r, 1, gl, 1, r, false, hl);
                let pb = poffsets[l - 1] + sizes[l - 1] * rows[l - 1];
                let gb = &mut pgrad[pb..pb + fan_in];
                gb.iter_mut().for_each(|v| *v = T::ZERO);
                for (hj, xj) in hl.chunks_exact_mut(fan_in).zip(x.chunks_exact(fan_in)) {
                    for ((hv, &xv), acc) in hj.iter_mut().zip(xj).zip(gb.iter_mut()) {
                        *hv = *hv * act_derivative(act, xv);
                        *acc += *hv;
                    }
                }
                std::mem::swap(&mut g, &mut h);
            }
        }
        total
    }
}
