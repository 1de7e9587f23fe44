//! The Gaussian MLP learner: forward pass, Jacobian, loss and gradient.

use std::cell::RefCell;

use nalgebra::{SMatrix, SVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::action::{GaussianAction, Policy};
use crate::batch::PassModel;
use crate::config::{Activation, MlpConfig};
use crate::dataset::Dataset;
use crate::error::PolicyError;
use crate::layout::layer_layout;
use crate::normalisation::Normalisation;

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

pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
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
pub(crate) fn affine(w: &[f64], b: &[f64], x: &[f64], z: &mut [f64]) {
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
        self.norm = Normalisation::from_data(data)?;
        Ok(())
    }

    /// The view of the model that the batched passes read.
    pub(crate) fn pass_model(&self) -> PassModel<'_, NU> {
        PassModel {
            activation: self.config.activation,
            norm: &self.norm,
        }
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

    pub(crate) fn check_observation(&self, observation: &[f64]) -> Result<(), PolicyError> {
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
    pub(crate) fn forward_len(&self) -> usize {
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
    pub(crate) fn forward_into(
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

    pub(crate) fn finish_action(
        &self,
        mean: SVector<f64, NU>,
    ) -> Result<GaussianAction<NU>, PolicyError> {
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
}

/// Index of the first NaN or infinite entry. The common all-finite case is
/// one branch-free pass (`v * 0` is NaN exactly for non-finite `v`).
#[inline]
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    let probe = v.iter().fold(0.0, |acc, x| acc + x * 0.0);
    if probe == 0.0 {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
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

    fn act_batch(
        &self,
        observations: &[f64],
        actions: &mut [Result<GaussianAction<NU>, PolicyError>],
    ) -> Result<(), PolicyError> {
        self.act_batch_impl(observations, actions)
    }
}
