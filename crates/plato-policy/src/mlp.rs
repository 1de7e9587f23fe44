//! The Gaussian MLP learner: forward pass, Jacobian, loss and gradient.

use std::cell::RefCell;

use nalgebra::{DMatrix, SMatrix, SVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::batch::BatchWork;
use crate::config::{Activation, MlpConfig};
use crate::{Dataset, GaussianAction, Policy, PolicyError};

/// A standard deviation at or below `ZERO_STD_RELATIVE · max(1, |mean|)` is
/// treated as zero: that dimension gets scale 1 (centred, not scaled).
pub const ZERO_STD_RELATIVE: f64 = 1e-8;

/// Eigenvalues of the average precision below `COVARIANCE_EIGEN_FLOOR · λ_max`
/// are raised to that value before inverting (so a never-supervised control
/// direction gets a large but finite variance).
pub const COVARIANCE_EIGEN_FLOOR: f64 = 1e-9;

/// Number of samples processed together by [`GaussianMlp::loss`] and
/// [`GaussianMlp::loss_and_gradient`].
pub(crate) const EVAL_CHUNK: usize = 256;

/// Input whitening, output scaling and precision scale, frozen at the first fit.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Normalisation<const NU: usize> {
    pub fitted: bool,
    pub input_mean: Vec<f64>,
    pub input_std: Vec<f64>,
    /// `1 / input_std`, derived.
    pub input_inv_std: Vec<f64>,
    pub output_mean: SVector<f64, NU>,
    pub output_std: SVector<f64, NU>,
    /// `c`: mean of `tr(S P S) / NU` over the first fit's data.
    pub precision_scale: f64,
}

impl<const NU: usize> Normalisation<NU> {
    fn identity(observation_dim: usize) -> Self {
        Self {
            fitted: false,
            input_mean: vec![0.0; observation_dim],
            input_std: vec![1.0; observation_dim],
            input_inv_std: vec![1.0; observation_dim],
            output_mean: SVector::zeros(),
            output_std: SVector::repeat(1.0),
            precision_scale: 1.0,
        }
    }
}

/// A conditionally Gaussian policy `π_θ(u | o) = N(μ_θ(o), Σ_θ)` whose mean is
/// a fully connected network and whose covariance is the closed-form
/// `Σ_θ = (mean of the teacher precisions)⁻¹` set by [`fit`](Self::fit).
///
/// See the [crate documentation](crate) for the exact function, loss and
/// parameter layout.
///
/// # Non-finite values
/// [`act`](Policy::act) and the Jacobian methods return
/// [`PolicyError::NonFinite`] whenever any intermediate value is NaN or
/// infinite: the whitened observation (`what = "whitened observation"`),
/// any layer's pre-activation (`what = "pre-activation"`, index counted over
/// all layers' units from the first hidden layer), the mean (`"policy
/// mean"`) or the Jacobian (`"jacobian"`). (ReLU maps NaN to 0, so an
/// overflow inside the network would otherwise come out as a finite but
/// meaningless mean.) The checks cost one pass per layer and do not allocate.
///
/// # Threading and allocation
/// [`act`](Policy::act) and [`mean_jacobian`](Self::mean_jacobian) take
/// `&self` and use a per-thread scratch buffer (a `thread_local!`
/// `RefCell<Vec<f64>>`) that grows once per thread to the largest network it
/// has evaluated; after that they do not allocate. The model itself holds no
/// interior mutability, so `GaussianMlp` is `Send + Sync` and can be shared
/// across threads by reference.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianMlp<const NU: usize> {
    pub(crate) config: MlpConfig,
    pub(crate) observation_dim: usize,
    /// `[obs_dim, hidden..., NU]`.
    pub(crate) sizes: Vec<usize>,
    /// Offset of each layer's weight block in `params` (its bias follows it).
    pub(crate) offsets: Vec<usize>,
    pub(crate) params: Vec<f64>,
    pub(crate) norm: Normalisation<NU>,
    pub(crate) covariance: SMatrix<f64, NU, NU>,
}

thread_local! {
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    SCRATCH.with(|cell| {
        let mut buf = cell.borrow_mut();
        if buf.len() < len {
            buf.resize(len, 0.0);
        }
        f(&mut buf[..len])
    })
}

/// `z ← b + W x` for one sample, `W` column-major `out × in`; skips zero inputs.
#[inline]
fn affine(w: &[f64], b: &[f64], x: &[f64], z: &mut [f64]) {
    let out = b.len();
    z.copy_from_slice(b);
    // Four columns per sweep over z (fewer loads and stores of z).
    let mut cols = w.chunks_exact(4 * out);
    let mut xs = x.chunks_exact(4);
    for (c4, x4) in (&mut cols).zip(&mut xs) {
        let (c0, rest) = c4.split_at(out);
        let (c1, rest) = rest.split_at(out);
        let (c2, c3) = rest.split_at(out);
        let (x0, x1, x2, x3) = (x4[0], x4[1], x4[2], x4[3]);
        for ((((zi, a), b), c), d) in z.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
            *zi += x0 * a + x1 * b + x2 * c + x3 * d;
        }
    }
    for (col, &xj) in cols.remainder().chunks_exact(out).zip(xs.remainder()) {
        if xj != 0.0 {
            for (zi, wi) in z.iter_mut().zip(col) {
                *zi += xj * wi;
            }
        }
    }
}

pub(crate) fn layer_layout(sizes: &[usize]) -> (Vec<usize>, usize) {
    let mut offsets = Vec::with_capacity(sizes.len().saturating_sub(1));
    let mut n = 0;
    for w in sizes.windows(2) {
        offsets.push(n);
        n += w[0] * w[1] + w[1];
    }
    (offsets, n)
}

impl<const NU: usize> GaussianMlp<NU> {
    /// A freshly initialised network for observations of length
    /// `observation_dim` (weights He- or Xavier-initialised from
    /// `config.seed`, biases zero, identity normalisation until the first
    /// fit, identity covariance).
    ///
    /// # Errors
    /// [`PolicyError::InvalidConfig`] if `observation_dim` is 0 or above 2²⁰,
    /// `NU` is 0, or `config` fails [`MlpConfig::validate`].
    pub fn new(observation_dim: usize, config: MlpConfig) -> Result<Self, PolicyError> {
        config.validate()?;
        crate::config::check_dimensions::<NU>(observation_dim)?;
        let mut sizes = Vec::with_capacity(config.hidden.len() + 2);
        sizes.push(observation_dim);
        sizes.extend_from_slice(&config.hidden);
        sizes.push(NU);
        let (offsets, n_params) = layer_layout(&sizes);
        let mut params = vec![0.0; n_params];
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let n_layers = sizes.len() - 1;
        for l in 0..n_layers {
            let (fan_in, fan_out) = (sizes[l], sizes[l + 1]);
            let var = match (config.activation, l + 1 == n_layers) {
                (Activation::Relu, false) => 2.0 / fan_in as f64,
                (Activation::Relu, true) => 1.0 / fan_in as f64,
                (Activation::Tanh, _) => 2.0 / (fan_in + fan_out) as f64,
            };
            let sd = var.sqrt();
            let off = offsets[l];
            for w in &mut params[off..off + fan_in * fan_out] {
                let z: f64 = StandardNormal.sample(&mut rng);
                *w = sd * z;
            }
        }
        Ok(Self {
            norm: Normalisation::identity(observation_dim),
            config,
            observation_dim,
            sizes,
            offsets,
            params,
            covariance: SMatrix::identity(),
        })
    }

    /// The architecture this network was built with.
    pub fn config(&self) -> &MlpConfig {
        &self.config
    }

    /// Layer widths `[observation_dim, hidden..., NU]`.
    pub fn layer_sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// All weights and biases, flat. Layer by layer from the input: the
    /// weight matrix `W_l` (`out × in`, column-major), then the bias `b_l`.
    pub fn parameters(&self) -> &[f64] {
        &self.params
    }

    /// Number of weights and biases.
    pub fn parameter_count(&self) -> usize {
        self.params.len()
    }

    /// Replaces all weights and biases (layout as [`parameters`](Self::parameters)).
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] for a wrong length,
    /// [`PolicyError::NonFinite`] for NaN/∞; the model is unchanged on error.
    pub fn set_parameters(&mut self, parameters: &[f64]) -> Result<(), PolicyError> {
        if parameters.len() != self.params.len() {
            return Err(PolicyError::DimensionMismatch {
                what: "parameters",
                expected: self.params.len(),
                found: parameters.len(),
            });
        }
        if let Some(index) = parameters.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "parameters",
                index,
            });
        }
        self.params.copy_from_slice(parameters);
        Ok(())
    }

    /// True once the normalisation has been computed (by the first
    /// [`fit`](Self::fit) or by [`fit_normalisation`](Self::fit_normalisation)).
    pub fn is_normalised(&self) -> bool {
        self.norm.fitted
    }

    /// Per-dimension input mean `m_o` (observation units).
    pub fn input_mean(&self) -> &[f64] {
        &self.norm.input_mean
    }

    /// Per-dimension input scale `s_o` (the data's standard deviation, or 1
    /// for a dimension that was constant in the data).
    pub fn input_std(&self) -> &[f64] {
        &self.norm.input_std
    }

    /// Per-control output mean `m_u` (raw control units, e.g. rad/s).
    pub fn output_mean(&self) -> SVector<f64, NU> {
        self.norm.output_mean
    }

    /// Per-control output scale `s_u` (raw control units; 1 for a control
    /// that was constant in the data).
    pub fn output_std(&self) -> SVector<f64, NU> {
        self.norm.output_std
    }

    /// The precision scale `c` (see the crate docs), 1 before normalisation.
    pub fn precision_scale(&self) -> f64 {
        self.norm.precision_scale
    }

    /// The covariance `Σ_θ` returned by [`act`](Policy::act) (raw units
    /// squared, e.g. (rad/s)²). Identity until the first fit.
    pub fn covariance(&self) -> SMatrix<f64, NU, NU> {
        self.covariance
    }

    /// Overrides the covariance (e.g. before the first fit), in raw units
    /// squared. It is stored symmetrised, `(Σ + Σᵀ)/2`.
    ///
    /// # Errors
    /// [`PolicyError::NotPositiveDefinite`] unless finite, symmetric (to a
    /// relative 1e-9) and positive definite; the model is unchanged on error.
    pub fn set_covariance(&mut self, covariance: SMatrix<f64, NU, NU>) -> Result<(), PolicyError> {
        let err = PolicyError::NotPositiveDefinite { what: "covariance" };
        if covariance.iter().any(|v| !v.is_finite()) {
            return Err(err);
        }
        let scale = covariance.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if (covariance - covariance.transpose()).amax() > 1e-9 * scale {
            return Err(err);
        }
        let sym = (covariance + covariance.transpose()) * 0.5;
        sym.cholesky().ok_or(err)?;
        self.covariance = sym;
        Ok(())
    }

    /// Computes and stores the normalisation from `data`: input mean and
    /// standard deviation per observation dimension, output mean and standard
    /// deviation per control (population statistics), and the precision
    /// scale `c = (1/N) Σ tr(S P_i S) / NU`, `S = diag(s_u)`. [`fit`](Self::fit)
    /// calls this on its first use; calling it again later re-normalises
    /// (and so changes the function the weights represent).
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`], [`PolicyError::EmptyDataset`],
    /// [`PolicyError::DegeneratePrecision`] if `c` is not positive. The
    /// model is unchanged on error.
    pub fn fit_normalisation(&mut self, data: &Dataset<NU>) -> Result<(), PolicyError> {
        self.check_data(data)?;
        let n = data.len() as f64;
        let d = self.observation_dim;
        let mut mean = vec![0.0; d];
        for o in data.observations_flat().chunks_exact(d) {
            for (m, v) in mean.iter_mut().zip(o) {
                *m += v;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n);
        let mut var = vec![0.0; d];
        for o in data.observations_flat().chunks_exact(d) {
            for ((s, v), m) in var.iter_mut().zip(o).zip(&mean) {
                *s += (v - m) * (v - m);
            }
        }
        let std: Vec<f64> = var
            .iter()
            .zip(&mean)
            .map(|(s, m)| effective_std((s / n).sqrt(), *m))
            .collect();
        let mut out_mean = SVector::<f64, NU>::zeros();
        for mu in data.means_flat().chunks_exact(NU) {
            for (m, v) in out_mean.iter_mut().zip(mu) {
                *m += v;
            }
        }
        out_mean /= n;
        let mut out_var = SVector::<f64, NU>::zeros();
        for mu in data.means_flat().chunks_exact(NU) {
            for ((s, v), m) in out_var.iter_mut().zip(mu).zip(out_mean.iter()) {
                *s += (v - m) * (v - m);
            }
        }
        let out_std =
            SVector::<f64, NU>::from_fn(|k, _| effective_std((out_var[k] / n).sqrt(), out_mean[k]));
        let mut c = 0.0;
        for p in data.precisions_flat().chunks_exact(NU * NU) {
            for k in 0..NU {
                c += out_std[k] * out_std[k] * p[k * NU + k];
            }
        }
        c /= n * NU as f64;
        if !(c.is_finite() && c > 0.0) {
            return Err(PolicyError::DegeneratePrecision);
        }
        self.norm = Normalisation {
            fitted: true,
            input_inv_std: std.iter().map(|s| 1.0 / s).collect(),
            input_mean: mean,
            input_std: std,
            output_mean: out_mean,
            output_std: out_std,
            precision_scale: c,
        };
        Ok(())
    }

    pub(crate) fn check_data(&self, data: &Dataset<NU>) -> Result<(), PolicyError> {
        if data.observation_dim() != self.observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "dataset observation_dim",
                expected: self.observation_dim,
                found: data.observation_dim(),
            });
        }
        if data.is_empty() {
            return Err(PolicyError::EmptyDataset);
        }
        Ok(())
    }

    fn check_observation(&self, observation: &[f64]) -> Result<(), PolicyError> {
        if observation.len() != self.observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "observation",
                expected: self.observation_dim,
                found: observation.len(),
            });
        }
        if let Some(index) = observation.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "observation",
                index,
            });
        }
        Ok(())
    }

    /// Scratch length of a single-sample forward pass storing all activations.
    fn forward_len(&self) -> usize {
        self.sizes.iter().sum()
    }

    /// Single-sample forward pass; `buf` holds `[x0 | a_1 | ... | a_L]`
    /// afterwards. Returns the raw-unit mean.
    ///
    /// # Errors
    /// [`PolicyError::NonFinite`] with `what = "whitened observation"` if a
    /// whitened input overflows, or `what = "pre-activation"` if a
    /// pre-activation of any layer is not finite (index counted over all
    /// layers' units from the first hidden layer, output layer last). ReLU
    /// maps NaN to 0, so without these checks an overflow inside the network
    /// could come out as a finite, meaningless mean.
    fn forward_into(
        &self,
        observation: &[f64],
        buf: &mut [f64],
    ) -> Result<SVector<f64, NU>, PolicyError> {
        let d = self.observation_dim;
        let (x0, _) = buf.split_at_mut(d);
        for (((x, o), m), s) in x0
            .iter_mut()
            .zip(observation)
            .zip(&self.norm.input_mean)
            .zip(&self.norm.input_inv_std)
        {
            *x = (o - m) * s;
        }
        if let Some(index) = first_non_finite(x0) {
            return Err(PolicyError::NonFinite {
                what: "whitened observation",
                index,
            });
        }
        let n_layers = self.sizes.len() - 1;
        let mut start = 0;
        for l in 0..n_layers {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let off = self.offsets[l];
            let w = &self.params[off..off + fan_in * fan_out];
            let b = &self.params[off + fan_in * fan_out..off + fan_in * fan_out + fan_out];
            let (done, rest) = buf.split_at_mut(start + fan_in);
            let x = &done[start..];
            let z = &mut rest[..fan_out];
            affine(w, b, x, z);
            if let Some(i) = first_non_finite(z) {
                return Err(PolicyError::NonFinite {
                    what: "pre-activation",
                    index: start + fan_in - d + i,
                });
            }
            if l + 1 < n_layers {
                let act = self.config.activation;
                z.iter_mut().for_each(|v| *v = act.apply(*v));
            }
            start += fan_in;
        }
        let y = &buf[start..start + NU];
        Ok(SVector::<f64, NU>::from_fn(|k, _| {
            self.norm.output_mean[k] + self.norm.output_std[k] * y[k]
        }))
    }

    fn finish_action(&self, mean: SVector<f64, NU>) -> Result<GaussianAction<NU>, PolicyError> {
        if let Some(index) = mean.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "policy mean",
                index,
            });
        }
        Ok(GaussianAction {
            mean,
            covariance: self.covariance,
        })
    }

    /// The action at `observation` and the Jacobian `∂μ_θ/∂o` (`NU ×
    /// observation_dim`, raw control units per observation unit) written into
    /// `out`, computed by backpropagating each output through the network
    /// (one pass per control). Used to linearise the policy (MPC-GPS).
    ///
    /// `out` must already have shape `NU × observation_dim` (it is not
    /// resized, so no allocation happens). At a ReLU kink the derivative is
    /// taken as 0.
    ///
    /// # Errors
    /// As [`act`](Policy::act), plus [`PolicyError::DimensionMismatch`] if
    /// `out` has the wrong shape.
    pub fn mean_jacobian(
        &self,
        observation: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<GaussianAction<NU>, PolicyError> {
        if out.nrows() != NU || out.ncols() != self.observation_dim {
            return Err(PolicyError::DimensionMismatch {
                what: "jacobian output (rows * cols)",
                expected: NU * self.observation_dim,
                found: out.nrows() * out.ncols(),
            });
        }
        self.mean_jacobian_to_slice(observation, out.as_mut_slice())
    }

    /// As [`mean_jacobian`](Self::mean_jacobian), writing the `NU ×
    /// observation_dim` Jacobian column-major into a slice of length
    /// `NU · observation_dim`.
    ///
    /// # Errors
    /// As [`mean_jacobian`](Self::mean_jacobian).
    pub fn mean_jacobian_to_slice(
        &self,
        observation: &[f64],
        out: &mut [f64],
    ) -> Result<GaussianAction<NU>, PolicyError> {
        self.check_observation(observation)?;
        let d = self.observation_dim;
        if out.len() != NU * d {
            return Err(PolicyError::DimensionMismatch {
                what: "jacobian output (rows * cols)",
                expected: NU * d,
                found: out.len(),
            });
        }
        let fwd = self.forward_len();
        let max_w = self.sizes.iter().copied().max().unwrap_or(1);
        let max_wt = self
            .sizes
            .windows(2)
            .map(|w| w[0] * w[1])
            .max()
            .unwrap_or(1);
        let n_layers = self.sizes.len() - 1;
        let act = self.config.activation;
        let mean = with_scratch(fwd + max_wt + 2 * NU * max_w, |buf| {
            let (acts, rest) = buf.split_at_mut(fwd);
            let mean = self.forward_into(observation, acts)?;
            let (wt, rest) = rest.split_at_mut(max_wt);
            let (ga, gb) = rest.split_at_mut(NU * max_w);
            // Reverse mode for all NU outputs at once: g_k = ∂ŷ_k/∂z_l for
            // the pre-activation z_l of layer l, starting from e_k at the
            // output. h_k = W_lᵀ g_k is formed as a sum of columns of W_lᵀ
            // (a transposed copy, so the loops are contiguous and skip the
            // zeros of g_k that ReLU produces).
            let mut g: &mut [f64] = ga;
            let mut h: &mut [f64] = gb;
            for k in 0..NU {
                let gk = &mut g[k * max_w..k * max_w + NU];
                gk.iter_mut().for_each(|v| *v = 0.0);
                gk[k] = 1.0;
            }
            let mut a_end = fwd - NU;
            for l in (0..n_layers).rev() {
                let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
                let off = self.offsets[l];
                let w = &self.params[off..off + fan_in * fan_out];
                let wt = &mut wt[..fan_in * fan_out];
                for (j, col) in w.chunks_exact(fan_out).enumerate() {
                    for (i, &v) in col.iter().enumerate() {
                        wt[i * fan_in + j] = v;
                    }
                }
                let a_start = a_end - fan_in;
                let a = &acts[a_start..a_end];
                for k in 0..NU {
                    let gk = &g[k * max_w..k * max_w + fan_out];
                    let hk = &mut h[k * max_w..k * max_w + fan_in];
                    hk.iter_mut().for_each(|v| *v = 0.0);
                    for (&gi, row) in gk.iter().zip(wt.chunks_exact(fan_in)) {
                        if gi != 0.0 {
                            for (hv, wv) in hk.iter_mut().zip(row) {
                                *hv += gi * wv;
                            }
                        }
                    }
                    if l > 0 {
                        for (hv, &av) in hk.iter_mut().zip(a) {
                            *hv *= act.derivative(av, av);
                        }
                    }
                }
                a_end = a_start;
                std::mem::swap(&mut g, &mut h);
            }
            for k in 0..NU {
                let sk = self.norm.output_std[k];
                let gk = &g[k * max_w..k * max_w + d];
                for (j, (gv, is)) in gk.iter().zip(&self.norm.input_inv_std).enumerate() {
                    out[j * NU + k] = sk * gv * is;
                }
            }
            Ok(mean)
        })?;
        if let Some(index) = out.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "jacobian",
                index,
            });
        }
        self.finish_action(mean)
    }

    /// The training objective over the whole dataset (see the crate docs):
    /// `L = (1/N) Σ_i (ŷ*_i − ŷ_i)ᵀ P̃_i (ŷ*_i − ŷ_i)` in normalised units,
    /// which equals the raw weighted loss `(1/N) Σ (μ* − μ_θ)ᵀ P (μ* − μ_θ)`
    /// divided by the precision scale `c`. Before the first fit the
    /// normalisation is the identity and `c = 1`. Weight decay is not included.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] or [`PolicyError::EmptyDataset`].
    pub fn loss(&self, data: &Dataset<NU>) -> Result<f64, PolicyError> {
        self.check_data(data)?;
        let mut work = BatchWork::<f64>::new(&self.sizes, EVAL_CHUNK.min(data.len()));
        work.load_weights(&self.params);
        let mut idx = [0usize; EVAL_CHUNK];
        let mut total = 0.0;
        let n = data.len();
        let mut start = 0;
        while start < n {
            let end = (start + EVAL_CHUNK).min(n);
            for (slot, i) in idx.iter_mut().zip(start..end) {
                *slot = i;
            }
            total += work.pass(self, data, &idx[..end - start], None);
            start = end;
        }
        Ok(total / n as f64)
    }

    /// The loss over the samples `indices` (mean over them, duplicates
    /// counted) and its gradient with respect to [`parameters`](Self::parameters),
    /// written into `grad` (overwritten). Same batched code path as training;
    /// weight decay is not included.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] for a wrong `grad` length or
    /// dataset dimension, [`PolicyError::EmptyDataset`] for empty `indices`
    /// or data, [`PolicyError::InvalidConfig`] for an index out of range.
    pub fn loss_and_gradient(
        &self,
        data: &Dataset<NU>,
        indices: &[usize],
        grad: &mut [f64],
    ) -> Result<f64, PolicyError> {
        self.check_data(data)?;
        if grad.len() != self.params.len() {
            return Err(PolicyError::DimensionMismatch {
                what: "gradient",
                expected: self.params.len(),
                found: grad.len(),
            });
        }
        if indices.is_empty() {
            return Err(PolicyError::EmptyDataset);
        }
        if let Some(&bad) = indices.iter().find(|&&i| i >= data.len()) {
            return Err(PolicyError::InvalidConfig {
                field: "indices".into(),
                value: bad.to_string(),
                expected: "indices below the dataset length",
            });
        }
        grad.iter_mut().for_each(|g| *g = 0.0);
        let mut work = BatchWork::<f64>::new(&self.sizes, EVAL_CHUNK.min(indices.len()));
        work.load_weights(&self.params);
        let scale = 1.0 / indices.len() as f64;
        let mut total = 0.0;
        for chunk in indices.chunks(EVAL_CHUNK) {
            total += work.pass(self, data, chunk, Some(scale));
            work.add_gradient_to(grad);
        }
        Ok(total * scale)
    }
}

/// Index of the first NaN or infinite entry. The common all-finite case is
/// one branch-free pass (`v * 0` is NaN exactly for non-finite `v`).
#[inline]
fn first_non_finite(v: &[f64]) -> Option<usize> {
    let probe = v.iter().fold(0.0, |acc, x| acc + x * 0.0);
    if probe == 0.0 {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
    }
}

fn effective_std(std: f64, mean: f64) -> f64 {
    if std.is_finite() && std > ZERO_STD_RELATIVE * mean.abs().max(1.0) {
        std
    } else {
        1.0
    }
}

impl<const NU: usize> Policy<NU> for GaussianMlp<NU> {
    fn observation_dim(&self) -> usize {
        self.observation_dim
    }

    fn act(&self, observation: &[f64]) -> Result<GaussianAction<NU>, PolicyError> {
        self.check_observation(observation)?;
        let mean = with_scratch(self.forward_len(), |buf| {
            self.forward_into(observation, buf)
        })?;
        self.finish_action(mean)
    }
}
