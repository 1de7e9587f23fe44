//! Batched forward/backward passes on preallocated buffers, generic over the
//! arithmetic type (`f64` for the exact loss and gradient and for
//! `Arithmetic::F64` training, `f32` for the default fast training).
//!
//! Layout: every batch matrix is column-major with one column per sample.
//! The workspace keeps its own copy of the parameters in `T` with every
//! layer's row dimension padded to a multiple of the SIMD width (per layer
//! the `ld × fan_in` weight matrix, `ld = ⌈out / lanes⌉ · lanes`, then the
//! bias, `ld` long; the padding is zero and stays zero: its gradient is
//! zero), and so are the hidden activations and the gradient buffers. The
//! three matrix products of each layer (`Z = W X` forward, `∂W = G Xᵀ` and
//! `H = Wᵀ G` backward) go through [`gemm`], with the bias and activation
//! (forward) and the activation derivative and the bias gradient
//! (backward) applied to each tile in registers. Every buffer is allocated
//! when the workspace is built, so a pass does not allocate.

use pulp::Simd;

use crate::config::Activation;
use crate::dataset::Dataset;
use crate::kernels::{AOperand, BOperand, Finish, gemm, pack_len};
use crate::layout::{LayerSpan, layer_spans};
use crate::normalisation::Normalisation;
use crate::real::{Lanes, Real};

/// What a pass needs of the model besides its weights: the hidden-layer
/// activation and the normalisation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PassModel<'a, const NU: usize> {
    pub activation: Activation,
    pub norm: &'a Normalisation<NU>,
}

/// One layer's place in the workspace's padded parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WorkSpan {
    offset: usize,
    fan_in: usize,
    out: usize,
    /// Padded row count (leading dimension) of the weights and the bias.
    ld: usize,
}

impl WorkSpan {
    /// Range of the (padded) weights.
    pub fn weights(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.ld * self.fan_in
    }

    /// Range of the (padded) biases.
    pub fn biases(&self) -> std::ops::Range<usize> {
        let end = self.offset + self.ld * self.fan_in;
        end..end + self.ld
    }
}

/// The workspace of batched passes for one network shape and at most `cap`
/// samples per pass: the parameters in `T` (padded), the gradient of the
/// last pass, every layer's activations, two gradient buffers and the
/// kernels' packing buffer, all allocated once here and reused by every pass.
#[derive(Debug, Clone)]
pub(crate) struct BatchWork<T> {
    pub cap: usize,
    /// The model's layout of each layer.
    model_layers: Vec<LayerSpan>,
    /// The padded layout of each layer.
    layers: Vec<WorkSpan>,
    /// The parameters converted to `T` (padded layout).
    weights: Vec<T>,
    /// Gradient of the last pass (padded layout).
    grad: Vec<T>,
    /// `acts[l]`: `ld_l × cap` (`acts[0]` the whitened input, `ld_0 = d`;
    /// `ld_l` the padded width of layer `l` otherwise).
    acts: Vec<Vec<T>>,
    g0: Vec<T>,
    g1: Vec<T>,
    /// The packing buffer of [`gemm`].
    pack: Vec<T>,
}

/// `n` rounded up to a multiple of `lanes`.
fn padded(n: usize, lanes: usize) -> usize {
    n.div_ceil(lanes) * lanes
}

impl<T: Lanes> BatchWork<T> {
    /// A workspace for layer widths `sizes`, at most `cap` samples per
    /// pass, rows padded to multiples of `lanes` (the SIMD width of `T`
    /// that the passes will run with).
    pub fn new(sizes: &[usize], cap: usize, lanes: usize) -> Self {
        let cap = cap.max(1);
        let lanes = lanes.max(1);
        let model_layers = layer_spans(sizes);
        let mut layers = Vec::with_capacity(model_layers.len());
        let mut n = 0;
        for s in &model_layers {
            let ld = padded(s.out, lanes);
            layers.push(WorkSpan {
                offset: n,
                fan_in: s.fan_in,
                out: s.out,
                ld,
            });
            n += ld * s.fan_in + ld;
        }
        let lds: Vec<usize> = sizes
            .iter()
            .enumerate()
            .map(|(l, &s)| if l == 0 { s } else { padded(s, lanes) })
            .collect();
        let max_ld = lds.iter().copied().max().unwrap_or(1);
        Self {
            cap,
            model_layers,
            layers,
            weights: vec![T::ZERO; n],
            grad: vec![T::ZERO; n],
            acts: lds.iter().map(|&ld| vec![T::ZERO; ld * cap]).collect(),
            g0: vec![T::ZERO; max_ld * cap],
            g1: vec![T::ZERO; max_ld * cap],
            pack: vec![T::ZERO; pack_len(max_ld.max(cap), lanes)],
        }
    }

    /// Adds the gradient of the last pass into `grad` (model layout).
    pub fn add_gradient_to(&self, grad: &mut [T]) {
        for (ms, ws) in self.model_layers.iter().zip(&self.layers) {
            let (src, dst) = (&self.grad[ws.weights()], &mut grad[ms.weights()]);
            for (d, s) in dst.chunks_exact_mut(ms.out).zip(src.chunks_exact(ws.ld)) {
                for (d, s) in d.iter_mut().zip(s) {
                    *d += *s;
                }
            }
            for (d, s) in grad[ms.biases()].iter_mut().zip(&self.grad[ws.biases()]) {
                *d += *s;
            }
        }
    }

    /// The gradient of the last pass, the `T` weights, and each layer's
    /// span (padded layout; the padding of both is zero).
    pub fn gradient_weights_layers(&mut self) -> (&[T], &mut [T], &[WorkSpan]) {
        (&self.grad, &mut self.weights, &self.layers)
    }

    /// Number of parameters in the padded layout.
    pub fn parameter_len(&self) -> usize {
        self.weights.len()
    }

    /// Writes the `T` weights back into `params` (model layout).
    pub fn store_weights(&self, params: &mut [f64]) {
        for (ms, ws) in self.model_layers.iter().zip(&self.layers) {
            let (src, dst) = (&self.weights[ws.weights()], &mut params[ms.weights()]);
            for (d, s) in dst.chunks_exact_mut(ms.out).zip(src.chunks_exact(ws.ld)) {
                for (d, s) in d.iter_mut().zip(s) {
                    *d = s.to_f64();
                }
            }
            for (d, s) in params[ms.biases()]
                .iter_mut()
                .zip(&self.weights[ws.biases()])
            {
                *d = s.to_f64();
            }
        }
    }

    /// Copies (and converts) the model parameters into the `T` weights.
    pub fn load_weights(&mut self, params: &[f64]) {
        for (ms, ws) in self.model_layers.iter().zip(&self.layers) {
            let (src, dst) = (&params[ms.weights()], &mut self.weights[ws.weights()]);
            for (d, s) in dst.chunks_exact_mut(ws.ld).zip(src.chunks_exact(ms.out)) {
                for (d, s) in d.iter_mut().zip(s) {
                    *d = T::of(*s);
                }
            }
            for (d, s) in self.weights[ws.biases()]
                .iter_mut()
                .zip(&params[ms.biases()])
            {
                *d = T::of(*s);
            }
        }
    }

    /// Forward (and with `grad_scale`, backward) pass over samples `idx` (at
    /// most `cap`) with the loaded weights, in the instruction set `simd`.
    /// Returns the *sum* of the per-sample losses; with `Some(scale)` leaves
    /// `scale · ∂(sum)/∂θ` in the gradient buffer (see
    /// [`add_gradient_to`](Self::add_gradient_to)). (Always inlined, so that
    /// it is compiled for the instruction set its caller dispatched to.)
    #[inline(always)]
    pub fn pass<S: Simd, const NU: usize>(
        &mut self,
        simd: S,
        model: PassModel<'_, NU>,
        data: &Dataset<NU>,
        idx: &[usize],
        grad_scale: Option<f64>,
    ) -> f64 {
        debug_assert!(idx.len() <= self.cap);
        debug_assert_eq!(self.layers.last().map(|s| s.out), Some(NU));
        whiten(&mut self.acts[0], model.norm, data, idx);
        self.forward(simd, model.activation, idx.len());
        let last = self.layers.len();
        let ld = self.layers[last - 1].ld;
        let y = &self.acts[last][..ld * idx.len()];
        let total = output_loss(model.norm, data, idx, (y, ld), grad_scale, &mut self.g0);
        if grad_scale.is_some() {
            self.backward(simd, model.activation, idx.len());
        }
        total
    }

    /// Forward through every layer: `Z = W X` plus the bias (and the
    /// activation on hidden layers), into `acts[1..]`.
    #[inline(always)]
    fn forward<S: Simd>(&mut self, simd: S, act: Activation, bsz: usize) {
        let n_layers = self.layers.len();
        for (l, span) in self.layers.iter().enumerate() {
            let w = &self.weights[span.weights()];
            let b = &self.weights[span.biases()];
            let (lo, hi) = self.acts.split_at_mut(l + 1);
            let ld_in = if l == 0 {
                span.fan_in
            } else {
                self.layers[l - 1].ld
            };
            let x = BOperand::Columns {
                data: &lo[l][..ld_in * bsz],
                ld: ld_in,
            };
            let z = &mut hi[0][..span.ld * bsz];
            let finish = match (l + 1 < n_layers, act) {
                (true, Activation::Relu) => Finish::BiasRelu(b),
                _ => Finish::Bias(b),
            };
            gemm(
                simd,
                z,
                (span.ld, bsz, span.fan_in),
                AOperand::Columns {
                    data: w,
                    ld: span.ld,
                },
                x,
                finish,
                None,
                &mut self.pack,
            );
            if l + 1 < n_layers && act == Activation::Tanh {
                z.iter_mut().for_each(|v| *v = Real::tanh(*v));
            }
        }
    }

    /// Backward from the output gradient in `g0`. `g` holds ∂/∂Z of layer
    /// `l`. The bias gradient of the output layer is the row sum of its
    /// `G`; that of a hidden layer is summed while its `G` is formed.
    #[inline(always)]
    fn backward<S: Simd>(&mut self, simd: S, act: Activation, bsz: usize) {
        let Self {
            layers,
            weights,
            grad,
            acts,
            g0,
            g1,
            pack,
            ..
        } = self;
        let n_layers = layers.len();
        let mut g = g0;
        let mut h = g1;
        for (l, span) in layers.iter().enumerate().rev() {
            let ld_in = if l == 0 {
                span.fan_in
            } else {
                layers[l - 1].ld
            };
            let x = &acts[l][..ld_in * bsz];
            let gl = &g[..span.ld * bsz];
            // ∂W = G Xᵀ.
            let xt = BOperand::Rows { data: x, ld: ld_in };
            let dims = (span.ld, span.fan_in, bsz);
            gemm(
                simd,
                &mut grad[span.weights()],
                dims,
                AOperand::Columns {
                    data: gl,
                    ld: span.ld,
                },
                xt,
                Finish::Plain,
                None,
                pack,
            );
            if l + 1 == n_layers {
                let gb = &mut grad[span.biases()];
                gb.iter_mut().for_each(|v| *v = T::ZERO);
                for col in gl.chunks_exact(span.ld) {
                    for (acc, v) in gb.iter_mut().zip(col) {
                        *acc += *v;
                    }
                }
            }
            if l > 0 {
                // H = Wᵀ G, then ⊙ σ'(x): the G of layer l − 1.
                let gb = &mut grad[layers[l - 1].biases()];
                gb.iter_mut().for_each(|v| *v = T::ZERO);
                let finish = match act {
                    Activation::Relu => Finish::ReluMask(x),
                    Activation::Tanh => Finish::TanhMask(x),
                };
                let gop = BOperand::Columns {
                    data: gl,
                    ld: span.ld,
                };
                let hl = &mut h[..ld_in * bsz];
                gemm(
                    simd,
                    hl,
                    (ld_in, bsz, span.out),
                    AOperand::Transposed {
                        data: &weights[span.weights()],
                        ld: span.ld,
                        rows: span.fan_in,
                    },
                    gop,
                    finish,
                    Some(gb),
                    pack,
                );
                std::mem::swap(&mut g, &mut h);
            }
        }
    }
}

/// The whitened observations of samples `idx`, one column each, into `x0`.
#[inline(always)]
fn whiten<T: Real, const NU: usize>(
    x0: &mut [T],
    norm: &Normalisation<NU>,
    data: &Dataset<NU>,
    idx: &[usize],
) {
    let d = data.observation_dim();
    let obs = data.observations_flat();
    for (col, &i) in x0.chunks_exact_mut(d).zip(idx) {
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
}

/// The summed loss (in `f64`) of the network outputs `y` (`NU × |idx|`,
/// leading dimension `ld`) on samples `idx`, and with `Some(scale)` the
/// output gradient `scale · ∂ℓ/∂ŷ` into `gout` (same layout, padding rows
/// zero).
#[inline(always)]
fn output_loss<T: Real, const NU: usize>(
    norm: &Normalisation<NU>,
    data: &Dataset<NU>,
    idx: &[usize],
    (y, ld): (&[T], usize),
    grad_scale: Option<f64>,
    gout: &mut [T],
) -> f64 {
    let s = &norm.output_std;
    let m = &norm.output_mean;
    let means = data.means_flat();
    let precs = data.precisions_flat();
    // ∂ℓ/∂ŷ_k = 2 s_k (P S (ŷ − ŷ*))_k / c, times the caller's scale.
    let inv_c = 1.0 / norm.precision_scale;
    let gfac: [f64; NU] = std::array::from_fn(|k| 2.0 * grad_scale.unwrap_or(0.0) * s[k] * inv_c);
    let mut total = 0.0;
    let gout = &mut gout[..ld * idx.len()];
    for ((&i, yj), gj) in idx
        .iter()
        .zip(y.chunks_exact(ld))
        .zip(gout.chunks_exact_mut(ld))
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
        if grad_scale.is_some() {
            gj[NU..].iter_mut().for_each(|v| *v = T::ZERO);
        }
        total += li * inv_c;
    }
    total
}
