//! Batched forward/backward passes on preallocated buffers, generic over the
//! arithmetic type (`f64` for the exact loss and gradient and for
//! `Arithmetic::F64` training, `f32` for the default fast training).
//!
//! Layout: every batch matrix is column-major with one column per sample,
//! and the parameters are in the model's layout (per layer the column-major
//! `out × fan_in` weight matrix, then the bias). The three matrix products
//! of each layer (`Z = W X` forward, `∂W = G Xᵀ` and `H = Wᵀ G` backward) go
//! through [`product`](crate::matmul::product), writing into the
//! preallocated buffers of a [`BatchWork`], so in steady state a pass does
//! not allocate.

use crate::config::Activation;
use crate::dataset::Dataset;
use crate::layout::{LayerSpan, layer_spans};
use crate::matmul::{product, view};
use crate::normalisation::Normalisation;
use crate::real::{Real, act_apply, act_derivative};

/// What a pass needs of the model besides its weights: the hidden-layer
/// activation and the normalisation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PassModel<'a, const NU: usize> {
    pub activation: Activation,
    pub norm: &'a Normalisation<NU>,
}

/// The workspace of batched passes for one network shape and at most `cap`
/// samples per pass: the parameters in `T`, the gradient of the last pass,
/// every layer's activations and two gradient buffers, all allocated once
/// here and reused by every pass.
#[derive(Debug, Clone)]
pub(crate) struct BatchWork<T> {
    pub cap: usize,
    layers: Vec<LayerSpan>,
    /// The parameters converted to `T` (model layout).
    weights: Vec<T>,
    /// Gradient of the last pass (model layout).
    grad: Vec<T>,
    /// `acts[l]`: `sizes[l] × cap` (`acts[0]` the whitened input).
    acts: Vec<Vec<T>>,
    g0: Vec<T>,
    g1: Vec<T>,
    /// The whitened observations of a whole dataset (one column per
    /// sample), when [`cache_inputs`](Self::cache_inputs) filled them.
    inputs: Vec<T>,
}

/// Where a pass takes its whitened inputs from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Inputs {
    /// Whitens the samples' observations in the pass.
    Whiten,
    /// Copies them from [`BatchWork::cache_inputs`]'s columns (the same
    /// values: the same expression, computed once per dataset).
    Cached,
}

impl<T: Real> BatchWork<T> {
    pub fn new(sizes: &[usize], cap: usize) -> Self {
        let cap = cap.max(1);
        let layers = layer_spans(sizes);
        let n_params = layers.last().map_or(0, |s| s.biases().end);
        let max_w = sizes.iter().copied().max().unwrap_or(1);
        Self {
            cap,
            layers,
            weights: vec![T::ZERO; n_params],
            grad: vec![T::ZERO; n_params],
            acts: sizes.iter().map(|&s| vec![T::ZERO; s * cap]).collect(),
            g0: vec![T::ZERO; max_w * cap],
            g1: vec![T::ZERO; max_w * cap],
            inputs: Vec::new(),
        }
    }

    /// Whitens every observation of `data` once into the input cache that
    /// passes with [`Inputs::Cached`] read (reusing its allocation).
    pub fn cache_inputs<const NU: usize>(&mut self, norm: &Normalisation<NU>, data: &Dataset<NU>) {
        self.inputs.clear();
        self.inputs
            .resize(data.len() * data.observation_dim(), T::ZERO);
        whiten(&mut self.inputs, norm, data, 0..data.len());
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
    /// With [`Inputs::Cached`] the inputs come from the cache of the same
    /// `data` and normalisation. (Always inlined, so that it is compiled for
    /// the instruction set its caller dispatched to.)
    #[inline(always)]
    pub fn pass<const NU: usize>(
        &mut self,
        model: PassModel<'_, NU>,
        data: &Dataset<NU>,
        idx: &[usize],
        grad_scale: Option<f64>,
        inputs: Inputs,
    ) -> f64 {
        debug_assert!(idx.len() <= self.cap);
        debug_assert_eq!(self.layers.last().map(|s| s.out), Some(NU));
        match inputs {
            Inputs::Whiten => whiten(&mut self.acts[0], model.norm, data, idx.iter().copied()),
            Inputs::Cached => {
                let d = data.observation_dim();
                debug_assert_eq!(self.inputs.len(), data.len() * d);
                for (col, &i) in self.acts[0].chunks_exact_mut(d).zip(idx) {
                    col.copy_from_slice(&self.inputs[i * d..(i + 1) * d]);
                }
            }
        }
        self.forward(model.activation, idx.len());
        let n_layers = self.layers.len();
        let y = &self.acts[n_layers][..NU * idx.len()];
        let total = output_loss(model.norm, data, idx, y, grad_scale, &mut self.g0);
        if grad_scale.is_some() {
            self.backward(model.activation, idx.len());
        }
        total
    }

    /// Forward through every layer: `Z = W X`, then the bias (and the
    /// activation on hidden layers), into `acts[1..]`.
    #[inline(always)]
    fn forward(&mut self, act: Activation, bsz: usize) {
        let n_layers = self.layers.len();
        for (l, span) in self.layers.iter().enumerate() {
            let (fan_in, out) = (span.fan_in, span.out);
            let w = view(&self.weights[span.weights()], out, fan_in);
            let b = &self.weights[span.biases()];
            let (lo, hi) = self.acts.split_at_mut(l + 1);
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
    }

    /// Backward from the output gradient in `g0`. `g` holds ∂/∂Z of layer
    /// l. The bias gradient of the output layer is the row sum of its G;
    /// that of a hidden layer is accumulated while its G is formed.
    #[inline(always)]
    fn backward(&mut self, act: Activation, bsz: usize) {
        let Self {
            layers,
            weights,
            grad,
            acts,
            g0,
            g1,
            ..
        } = self;
        let n_layers = layers.len();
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
    }
}

/// The whitened observations of samples `idx`, one column each, into `x0`.
#[inline(always)]
fn whiten<T: Real, const NU: usize>(
    x0: &mut [T],
    norm: &Normalisation<NU>,
    data: &Dataset<NU>,
    idx: impl Iterator<Item = usize>,
) {
    let d = data.observation_dim();
    let obs = data.observations_flat();
    for (col, i) in x0.chunks_exact_mut(d).zip(idx) {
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

/// The summed loss (in `f64`) of the network outputs `y` (`NU × |idx|`) on
/// samples `idx`, and with `Some(scale)` the output gradient
/// `scale · ∂ℓ/∂ŷ` into `gout`.
#[inline(always)]
fn output_loss<T: Real, const NU: usize>(
    norm: &Normalisation<NU>,
    data: &Dataset<NU>,
    idx: &[usize],
    y: &[T],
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
    let gout = &mut gout[..NU * idx.len()];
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
    total
}
