//! Adam training with deterministic minibatches, and the closed-form covariance.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use faer::traits::pulp::{Arch, Simd, WithSimd};

use crate::batch::{BatchWork, Inputs};
use crate::config::{Arithmetic, TrainConfig};
use crate::covariance::covariance_from_precisions;
use crate::dataset::Dataset;
use crate::error::PolicyError;
use crate::mlp::GaussianMlp;
use crate::real::Real;

/// What a call to [`GaussianMlp::fit`] did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Epochs run.
    pub epochs: usize,
    /// Loss ([`GaussianMlp::loss`]) over the whole dataset before the first
    /// update (after the normalisation was set on a first fit).
    pub initial_loss: f64,
    /// Loss over the whole dataset after the last update.
    pub final_loss: f64,
    /// For each epoch, the mean of the per-sample losses as evaluated in its
    /// minibatches (the weights move during the epoch, so this is a running
    /// figure, not an exact full-data loss).
    pub loss_per_epoch: Vec<f64>,
}

/// Fits a [`GaussianMlp`]'s weights with Adam, one epoch at a time: the Adam
/// optimiser state (moments, step count) and the preallocated minibatch
/// workspace for one model shape and one configuration.
/// [`GaussianMlp::fit`] builds one per call; use it directly to run epochs
/// one at a time (e.g. for early stopping). (It only fits the network; the
/// PLATO training loop that collects data and calls the fit lives in
/// `plato-algos`.)
///
/// An epoch shuffles the sample indices (ChaCha8 seeded from
/// [`TrainConfig::seed`] when the fitter is built), walks them in
/// minibatches of [`TrainConfig::batch_size`] (the last one holds the
/// remainder) and takes one Adam step per minibatch. The minibatch buffers
/// (weights in the pass arithmetic, activations, gradients) are allocated
/// when the fitter is built and reused by every minibatch and epoch. Each
/// epoch first whitens the dataset's observations into a cache in the pass
/// arithmetic, from which the minibatches copy their inputs (within one
/// [`GaussianMlp::fit`], once for all its epochs: its dataset and
/// normalisation are fixed). No allocation happens inside an epoch unless
/// the dataset grew past the cache's capacity (then the cache grows once),
/// its length changed since the previous epoch (then the index permutation
/// is rebuilt once) or the batch grew (then the buffers are rebuilt once).
#[derive(Debug, Clone)]
pub struct AdamFitter<const NU: usize> {
    config: TrainConfig,
    work: Work,
    n_params: usize,
    step: i32,
    perm: Vec<usize>,
    rng: ChaCha8Rng,
    epoch: usize,
    sizes: Vec<usize>,
    /// Whether the work's input cache holds the whitened observations of
    /// the dataset of the running [`GaussianMlp::fit`] (a public
    /// [`epoch`](Self::epoch) call always whitens its dataset anew).
    inputs_cached: bool,
}

impl<const NU: usize> AdamFitter<NU> {
    /// A fitter for `model` on data like `data`. Sets the model's
    /// normalisation from `data` if it has none yet.
    ///
    /// # Errors
    /// Invalid `config` ([`PolicyError::InvalidConfig`]), dataset dimension
    /// mismatch or empty dataset, or a degenerate precision scale.
    pub fn new(
        model: &mut GaussianMlp<NU>,
        data: &Dataset<NU>,
        config: &TrainConfig,
    ) -> Result<Self, PolicyError> {
        config.validate()?;
        model.check_data(data)?;
        if !model.is_normalised() {
            model.fit_normalisation(data)?;
        }
        let n_params = model.parameter_count();
        Ok(Self {
            config: config.clone(),
            work: Work::new(
                config.arithmetic,
                &model.sizes,
                config.batch_size.min(data.len()),
            ),
            n_params,
            step: 0,
            perm: (0..data.len()).collect(),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            epoch: 0,
            sizes: model.sizes.clone(),
            inputs_cached: false,
        })
    }

    /// Epochs run so far by this fitter.
    pub fn epochs_run(&self) -> usize {
        self.epoch
    }

    /// One pass over `data` in shuffled minibatches with one Adam step per
    /// minibatch. Returns the mean per-sample loss seen during the epoch.
    ///
    /// # Errors
    /// [`PolicyError::DimensionMismatch`] if `model` or `data` do not match
    /// the ones the fitter was built for, [`PolicyError::EmptyDataset`],
    /// and [`PolicyError::Diverged`] if a minibatch loss or gradient became
    /// non-finite. That minibatch's step is then not applied, so the
    /// parameters stay finite (the earlier steps of the epoch are kept;
    /// [`GaussianMlp::fit`] restores the parameters from before the call).
    pub fn epoch(
        &mut self,
        model: &mut GaussianMlp<NU>,
        data: &Dataset<NU>,
    ) -> Result<f64, PolicyError> {
        self.inputs_cached = false;
        self.epoch_on(model, data)
    }

    /// [`epoch`](Self::epoch), reusing the whitened inputs of the previous
    /// call: only for the epochs of one [`GaussianMlp::fit`], whose dataset
    /// and normalisation cannot change between them.
    fn epoch_on(
        &mut self,
        model: &mut GaussianMlp<NU>,
        data: &Dataset<NU>,
    ) -> Result<f64, PolicyError> {
        model.check_data(data)?;
        if model.parameter_count() != self.n_params || model.sizes != self.sizes {
            return Err(PolicyError::DimensionMismatch {
                what: "model parameters (fitter built for another model)",
                expected: self.n_params,
                found: model.parameter_count(),
            });
        }
        let n = data.len();
        if self.perm.len() != n {
            self.perm = (0..n).collect();
        } else {
            for (i, p) in self.perm.iter_mut().enumerate() {
                *p = i;
            }
        }
        let bsz = self.config.batch_size.min(n);
        if self.work.cap() < bsz {
            // Larger batch buffers; the Adam moments are kept.
            match &mut self.work {
                Work::F64(w, _) => *w = BatchWork::new(&model.sizes, bsz),
                Work::F32(w, _) => *w = BatchWork::new(&model.sizes, bsz),
            }
            // The new buffers hold no input cache.
            self.inputs_cached = false;
        }
        self.perm.shuffle(&mut self.rng);
        if !self.inputs_cached {
            self.work.cache_inputs(model, data);
            self.inputs_cached = true;
        }
        let total = match &mut self.work {
            Work::F64(w, mo) => run_epoch(
                model,
                data,
                &self.perm,
                &self.config,
                w,
                mo,
                &mut self.step,
                self.epoch,
            )?,
            Work::F32(w, mo) => run_epoch(
                model,
                data,
                &self.perm,
                &self.config,
                w,
                mo,
                &mut self.step,
                self.epoch,
            )?,
        };
        if model.params.iter().any(|p| !p.is_finite()) {
            return Err(PolicyError::Diverged { epoch: self.epoch });
        }
        self.epoch += 1;
        Ok(total / n as f64)
    }
}

/// Adam's first and second moments, in the pass arithmetic (model layout).
#[derive(Debug, Clone)]
struct Moments<T> {
    m: Vec<T>,
    v: Vec<T>,
}

impl<T: Real> Moments<T> {
    fn new(n: usize) -> Self {
        Self {
            m: vec![T::ZERO; n],
            v: vec![T::ZERO; n],
        }
    }
}

/// Batch buffers and Adam moments in the configured arithmetic.
#[derive(Debug, Clone)]
enum Work {
    F64(BatchWork<f64>, Moments<f64>),
    F32(BatchWork<f32>, Moments<f32>),
}

impl Work {
    fn new(arithmetic: Arithmetic, sizes: &[usize], cap: usize) -> Self {
        match arithmetic {
            Arithmetic::F64 => {
                let w = BatchWork::new(sizes, cap);
                let n = w.parameter_len();
                Work::F64(w, Moments::new(n))
            }
            Arithmetic::F32 => {
                let w = BatchWork::new(sizes, cap);
                let n = w.parameter_len();
                Work::F32(w, Moments::new(n))
            }
        }
    }

    fn cap(&self) -> usize {
        match self {
            Work::F64(w, _) => w.cap,
            Work::F32(w, _) => w.cap,
        }
    }

    /// Whitens `data`'s observations with `model`'s normalisation into the
    /// buffers' input cache.
    fn cache_inputs<const NU: usize>(&mut self, model: &GaussianMlp<NU>, data: &Dataset<NU>) {
        match self {
            Work::F64(w, _) => w.cache_inputs(&model.norm, data),
            Work::F32(w, _) => w.cache_inputs(&model.norm, data),
        }
    }
}

/// True if every entry is finite: `x · 0` is NaN exactly for NaN and ±∞,
/// and eight independent accumulators keep the pass vectorised.
#[inline(always)]
fn all_finite<T: Real>(v: &[T]) -> bool {
    let mut acc = [T::ZERO; 8];
    let mut chunks = v.chunks_exact(8);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += *x * T::ZERO;
        }
    }
    for (a, x) in acc.iter_mut().zip(chunks.remainder()) {
        *a += *x * T::ZERO;
    }
    acc.iter().all(|a| *a == T::ZERO)
}

/// Adam moments smaller than this are set to zero (see [`adam_update`]).
const MOMENT_FLUSH: f64 = 1e-30;

/// Adam update of one contiguous run of weights, in the pass arithmetic.
#[inline(always)]
fn adam_update<T: Real>(
    w: &mut [T],
    g: &[T],
    m: &mut [T],
    v: &mut [T],
    wd: T,
    (b1, b2, lr_t, eps_t): (T, T, T, T),
) {
    let (c1, c2) = (T::of(1.0) - b1, T::of(1.0) - b2);
    // Moments below `MOMENT_FLUSH` are set to zero: the first moment of a
    // weight whose gradient has become zero (a dead ReLU unit) decays
    // geometrically into subnormal numbers, on which x86 arithmetic is ~100×
    // slower. At that size they cannot move a weight (the step is at most
    // α·1e-30/ε).
    let tiny = T::of(MOMENT_FLUSH);
    for (((wi, &gi), mi), vi) in w.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        let gi = gi + wd * *wi;
        let mn = b1 * *mi + c1 * gi;
        let vn = b2 * *vi + c2 * gi * gi;
        *mi = if mn.abs() < tiny { T::ZERO } else { mn };
        *vi = if vn < tiny { T::ZERO } else { vn };
        *wi -= lr_t * *mi / (vi.sqrt() + eps_t);
    }
}

/// One epoch over the permutation `perm`; returns the summed per-sample
/// loss. The weights live in `work` (in `T`) during the epoch and are
/// written back to the model at its end, or when an error stops it.
#[allow(clippy::too_many_arguments)]
fn run_epoch<const NU: usize, T: Real>(
    model: &mut GaussianMlp<NU>,
    data: &Dataset<NU>,
    perm: &[usize],
    cfg: &TrainConfig,
    work: &mut BatchWork<T>,
    moments: &mut Moments<T>,
    step: &mut i32,
    epoch: usize,
) -> Result<f64, PolicyError> {
    work.load_weights(&model.params);
    let result = Arch::new().dispatch(EpochSteps {
        model,
        data,
        perm,
        cfg,
        work,
        moments,
        step,
        epoch,
    });
    work.store_weights(&mut model.params);
    result
}

/// The arguments of [`epoch_steps`], run through pulp's runtime CPU dispatch
/// (`faer::traits::pulp`, the SIMD layer faer itself uses): the epoch's own
/// loops (Adam update, bias and activation passes, loss) are then compiled
/// for AVX2 + FMA where the CPU has it instead of the SSE2 baseline of an
/// `x86_64` build. Only the vector width changes (no fused multiply-adds,
/// no reassociation), so the results are the same bit for bit.
struct EpochSteps<'a, const NU: usize, T> {
    model: &'a GaussianMlp<NU>,
    data: &'a Dataset<NU>,
    perm: &'a [usize],
    cfg: &'a TrainConfig,
    work: &'a mut BatchWork<T>,
    moments: &'a mut Moments<T>,
    step: &'a mut i32,
    epoch: usize,
}

impl<const NU: usize, T: Real> WithSimd for EpochSteps<'_, NU, T> {
    type Output = Result<f64, PolicyError>;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Self::Output {
        epoch_steps(
            self.model,
            self.data,
            self.perm,
            self.cfg,
            self.work,
            self.moments,
            self.step,
            self.epoch,
        )
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn epoch_steps<const NU: usize, T: Real>(
    model: &GaussianMlp<NU>,
    data: &Dataset<NU>,
    perm: &[usize],
    cfg: &TrainConfig,
    work: &mut BatchWork<T>,
    moments: &mut Moments<T>,
    step: &mut i32,
    epoch: usize,
) -> Result<f64, PolicyError> {
    let n = perm.len();
    let mut total = 0.0;
    let mut start = 0;
    while start < n {
        let end = (start + cfg.batch_size).min(n);
        let idx = &perm[start..end];
        let scale = 1.0 / idx.len() as f64;
        let batch_loss = work.pass(model.pass_model(), data, idx, Some(scale), Inputs::Cached);
        let (pg, pw, layers) = work.gradient_weights_layers();
        if !(batch_loss.is_finite() && all_finite(pg)) {
            return Err(PolicyError::Diverged { epoch });
        }
        total += batch_loss;
        *step = step.saturating_add(1);
        // Adam with the bias corrections folded into the step size and
        // epsilon (Kingma & Ba, end of section 2):
        // θ ← θ − α √(1−β₂ᵗ)/(1−β₁ᵗ) · m / (√v + ε √(1−β₂ᵗ)),
        // on the `T` weights; weight decay on the weights, not the biases.
        let bc1 = 1.0 - cfg.beta1.powi(*step);
        let bc2 = (1.0 - cfg.beta2.powi(*step)).sqrt();
        let hyper = (
            T::of(cfg.beta1),
            T::of(cfg.beta2),
            T::of(cfg.learning_rate * bc2 / bc1),
            T::of(cfg.epsilon * bc2),
        );
        let wd = T::of(cfg.weight_decay);
        let (m, v) = (&mut moments.m, &mut moments.v);
        for span in layers {
            for (range, decay) in [(span.weights(), wd), (span.biases(), T::ZERO)] {
                adam_update(
                    &mut pw[range.clone()],
                    &pg[range.clone()],
                    &mut m[range.clone()],
                    &mut v[range],
                    decay,
                    hyper,
                );
            }
        }
        start = end;
    }
    Ok(total)
}

impl<const NU: usize> GaussianMlp<NU> {
    /// Trains the mean network on `data` and then sets the covariance in
    /// closed form ([`covariance_from_precisions`]).
    ///
    /// On the first call the normalisation is computed from `data` and
    /// frozen; later calls warm-start from the current weights and keep it
    /// (the Adam moments start from zero on each call, as a fresh Caffe
    /// solver would). See the crate docs for the exact loss.
    ///
    /// # Errors
    /// Invalid `config`, mismatched or empty data, degenerate precisions, or
    /// [`PolicyError::Diverged`]; on divergence the parameters are restored
    /// to their values before the call.
    pub fn fit(
        &mut self,
        data: &Dataset<NU>,
        config: &TrainConfig,
    ) -> Result<TrainReport, PolicyError> {
        config.validate()?;
        self.check_data(data)?;
        let covariance = covariance_from_precisions(data)?;
        let mut fitter = AdamFitter::new(self, data, config)?;
        let backup = self.params.clone();
        let initial_loss = self.loss(data)?;
        let epochs = config.epochs_for(data.len());
        let mut loss_per_epoch = Vec::with_capacity(epochs);
        for _ in 0..epochs {
            match fitter.epoch_on(self, data) {
                Ok(l) => loss_per_epoch.push(l),
                Err(e) => {
                    self.params.copy_from_slice(&backup);
                    return Err(e);
                }
            }
        }
        let final_loss = self.loss(data)?;
        if !final_loss.is_finite() {
            self.params.copy_from_slice(&backup);
            return Err(PolicyError::Diverged {
                epoch: epochs.saturating_sub(1),
            });
        }
        self.covariance = covariance;
        Ok(TrainReport {
            epochs,
            initial_loss,
            final_loss,
            loss_per_epoch,
        })
    }
}
