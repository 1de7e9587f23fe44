//! Batched forward/backward passes on preallocated buffers, generic over the
//! arithmetic type (`f64` for the exact loss and gradient and for
//! `Arithmetic::F64` training, `f32` for the default fast training).
//!
//! Layout: every batch matrix is column-major with one column per sample,
//! and the parameters are in the model's layout (per layer the column-major
//! `out × fan_in` weight matrix, then the bias). The three matrix products
//! of each layer (`Z = W X` forward, `∂W = G Xᵀ` and `H = Wᵀ G` backward) go
//! through `faer::linalg::matmul::matmul` with `Par::Seq` (callers
//! parallelise over seeds, not inside a product), writing into the
//! preallocated buffers of a [`BatchWork`] with `Accum::Replace`. faer packs
//! its operands into a per-thread buffer that it allocates on the first
//! large product of each thread, so in steady state a pass does not
//! allocate.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Sub, SubAssign};

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::config::Activation;
use crate::{Dataset, GaussianMlp};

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
    + faer::traits::ComplexField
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

/// The column-major `rows × cols` matrix stored in `data[..rows * cols]`.
#[inline]
fn view<T>(data: &[T], rows: usize, cols: usize) -> MatRef<'_, T> {
    MatRef::from_column_major_slice(&data[..rows * cols], rows, cols)
}

/// `C ← A B` into the column-major `C` stored in `c[..a.nrows() * b.ncols()]`,
/// sequential.
#[inline]
fn product<T: Real>(c: &mut [T], a: MatRef<'_, T>, b: MatRef<'_, T>) {
    let (m, n) = (a.nrows(), b.ncols());
    let dst = MatMut::from_column_major_slice_mut(&mut c[..m * n], m, n);
    matmul(dst, Accum::Replace, a, b, T::ONE, Par::Seq);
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
        Activation::Tanh => Real::tanh(z),
    }
}

/// Derivative through the activation value `a = σ(z)`.
#[inline(always)]
fn act_derivative<T: Real>(act: Activation, a: T) -> T {
    match act {
        Activation::Relu => {
            if a > T::ZERO {
                T::ONE
            } else {
                T::ZERO
            }
        }
        Activation::Tanh => T::ONE - a * a,
    }
}

/// One layer's place in the parameter vector: the weight block
/// `offset..offset + fan_in * out` (column-major `out × fan_in`), then the
/// bias `out` entries long.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct LayerSpan {
    pub offset: usize,
    pub fan_in: usize,
    pub out: usize,
}

impl LayerSpan {
    /// Range of the weights in the parameter vector.
    pub fn weights(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.fan_in * self.out
    }

    /// Range of the biases in the parameter vector.
    pub fn biases(&self) -> std::ops::Range<usize> {
        let end = self.offset + self.fan_in * self.out;
        end..end + self.out
    }
}

/// The workspace of batched passes for one network shape and at most `cap`
/// samples per pass: the parameters in `T`, the gradient of the last pass,
/// every layer's activations and two gradient buffers, all allocated once
/// here and reused by every pass.
#[derive(Debug, Clone)]
pub(crate) struct BatchWork<T> {
    pub cap: usize,
    sizes: Vec<usize>,
    layers: Vec<LayerSpan>,
    /// The parameters converted to `T` (model layout).
    weights: Vec<T>,
    /// Gradient of the last pass (model layout).
    grad: Vec<T>,
    /// `acts[l]`: `sizes[l] × cap` (`acts[0]` the whitened input).
    acts: Vec<Vec<T>>,
    g0: Vec<T>,
    g1: Vec<T>,
}

impl<T: Real> BatchWork<T> {
    pub fn new(sizes: &[usize], cap: usize) -> Self {
        let cap = cap.max(1);
        let (offsets, n_params) = crate::mlp::layer_layout(sizes);
        let layers = offsets
            .iter()
            .zip(sizes.windows(2))
            .map(|(&offset, w)| LayerSpan {
                offset,
                fan_in: w[0],
                out: w[1],
            })
            .collect();
        let max_w = sizes.iter().copied().max().unwrap_or(1);
        Self {
            cap,
            sizes: sizes.to_vec(),
            layers,
            weights: vec![T::ZERO; n_params],
            grad: vec![T::ZERO; n_params],
            acts: sizes.iter().map(|&s| vec![T::ZERO; s * cap]).collect(),
            g0: vec![T::ZERO; max_w * cap],
            g1: vec![T::ZERO; max_w * cap],
        }
    }

    /// Adds the gradient of the last pass into `grad` (model layout).
    pub fn add_gradient_to(&self, grad: &mut [T]) {
        for (d, s) in grad.iter_mut().zip(&self.grad) {
            *d += *s;
        }
    }

    /// The gradient of the last pass, the `T` weights, and each layer's span.
    pub fn gradient_weights_layers(&mut self) -> (&[T], &mut [T], &[LayerSpan]) {
        (&self.grad, &mut self.weights, &self.layers)
    }

    /// Number of parameters.
    pub fn parameter_len(&self) -> usize {
        self.weights.len()
    }

    /// Writes the `T` weights back into `params`.
    pub fn store_weights(&self, params: &mut [f64]) {
        for (d, s) in params.iter_mut().zip(&self.weights) {
            *d = s.to_f64();
        }
    }

    /// Copies (and converts) the model parameters into the `T` weights.
    pub fn load_weights(&mut self, params: &[f64]) {
        for (d, s) in self.weights.iter_mut().zip(params) {
            *d = T::of(*s);
        }
    }

    /// Forward (and with `grad_scale`, backward) pass over samples `idx` (at
    /// most `cap`) with the loaded weights. Returns the *sum* of the
    /// per-sample losses; with `Some(scale)` leaves `scale · ∂(sum)/∂θ` in the
    /// gradient buffer (see [`add_gradient_to`](Self::add_gradient_to)).
    /// (Always inlined, so that it is compiled for the instruction set its
    /// caller dispatched to.)
    #[inline(always)]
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
        let n_layers = self.layers.len();
        let act = model.config.activation;
        let norm = &model.norm;
        let obs = data.observations_flat();
        let Self {
            layers,
            weights,
            grad,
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
        for (l, span) in layers.iter().enumerate() {
            let (fan_in, out) = (span.fan_in, span.out);
            let w = view(&weights[span.weights()], out, fan_in);
            let b = &weights[span.biases()];
            let (lo, hi) = acts.split_at_mut(l + 1);
            let x = view(&lo[l], fan_in, bsz);
            let z = &mut hi[0][..out * bsz];
            product(z, w, x);
            if l + 1 < n_layers {
                for col in z.chunks_exact_mut(out) {
                    for (v, bi) in col.iter_mut().zip(b) {
                        *v = act_apply(act, *v + *bi);
                    }
                }
            } else {
                for col in z.chunks_exact_mut(out) {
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
        // ∂ℓ/∂ŷ_k = 2 s_k (P S (ŷ − ŷ*))_k / c, times the caller's scale.
        let inv_c = 1.0 / c;
        let gfac: [f64; NU] =
            std::array::from_fn(|k| 2.0 * grad_scale.unwrap_or(0.0) * s[k] * inv_c);
        let mut total = 0.0;
        {
            let y = &acts[n_layers][..NU * bsz];
            let gout = &mut g0[..NU * bsz];
            for ((&i, yj), gj) in idx
                .iter()
                .zip(y.chunks_exact(NU))
                .zip(gout.chunks_exact_mut(NU))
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
                    if grad_scale.is_some() {
                        gj[k] = T::of(gfac[k] * q);
                    }
                }
                total += li * inv_c;
            }
        }

        if grad_scale.is_none() {
            return total;
        }

        // Backward. `g` holds ∂/∂Z of layer l. The bias gradient of the
        // output layer is the row sum of its G; that of a hidden layer is
        // accumulated while its G is formed.
        let mut g = g0;
        let mut h = g1;
        for (l, span) in layers.iter().enumerate().rev() {
            let (fan_in, out) = (span.fan_in, span.out);
            let x = &acts[l][..fan_in * bsz];
            let gl = &g[..out * bsz];
            // ∂W = G Xᵀ.
            product(
                &mut grad[span.weights()],
                view(gl, out, bsz),
                view(x, fan_in, bsz).transpose(),
            );
            if l + 1 == n_layers {
                let gb = &mut grad[span.biases()];
                gb.iter_mut().for_each(|v| *v = T::ZERO);
                for col in gl.chunks_exact(out) {
                    for (acc, v) in gb.iter_mut().zip(col) {
                        *acc += *v;
                    }
                }
            }
            if l > 0 {
                let hl = &mut h[..fan_in * bsz];
                // H = Wᵀ G, then ⊙ σ'(x): the G of layer l − 1.
                product(
                    hl,
                    view(&weights[span.weights()], out, fan_in).transpose(),
                    view(gl, out, bsz),
                );
                let gb = &mut grad[layers[l - 1].biases()];
                gb.iter_mut().for_each(|v| *v = T::ZERO);
                for (hj, xj) in hl.chunks_exact_mut(fan_in).zip(x.chunks_exact(fan_in)) {
                    for ((hv, &xv), acc) in hj.iter_mut().zip(xj).zip(gb.iter_mut()) {
                        *hv *= act_derivative(act, xv);
                        *acc += *hv;
                    }
                }
                std::mem::swap(&mut g, &mut h);
            }
        }
        total
    }
}
