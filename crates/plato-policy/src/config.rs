//! Network architecture and training configuration.

use serde::{Deserialize, Serialize};

use crate::error::PolicyError;

/// Largest accepted hidden-layer width.
pub const MAX_WIDTH: usize = 4096;
/// Largest accepted number of hidden layers.
pub const MAX_HIDDEN_LAYERS: usize = 16;
/// Largest accepted observation dimension.
pub const MAX_OBSERVATION_DIM: usize = 1 << 20;

/// Nonlinearity applied after every hidden layer (the output layer is linear).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// `max(z, 0)`, as in the paper. Weights use He initialisation,
    /// `N(0, 2 / fan_in)`. The derivative at exactly 0 is taken as 0.
    #[default]
    Relu,
    /// `tanh(z)`. Weights use Xavier (Glorot) initialisation,
    /// `N(0, 2 / (fan_in + fan_out))`.
    Tanh,
}

impl Activation {
    /// Applies the nonlinearity.
    #[inline(always)]
    pub fn apply(self, z: f64) -> f64 {
        match self {
            Activation::Relu => z.max(0.0),
            Activation::Tanh => z.tanh(),
        }
    }

    /// Derivative expressed through the pre-activation `z` and the
    /// activation `a = apply(z)`.
    #[inline(always)]
    pub fn derivative(self, z: f64, a: f64) -> f64 {
        match self {
            Activation::Relu => {
                if z > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Tanh => 1.0 - a * a,
        }
    }
}

/// Architecture of a [`GaussianMlp`](crate::GaussianMlp).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MlpConfig {
    /// Widths of the hidden layers, input side first. Default `[40, 40]`
    /// (the paper's network). Each in `1..=4096`, at most 16 layers; an empty
    /// list gives a linear (affine) policy.
    pub hidden: Vec<usize>,
    /// Hidden-layer nonlinearity. Default ReLU.
    pub activation: Activation,
    /// Seed of the weight initialisation (ChaCha8). Default 0.
    pub seed: u64,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self {
            hidden: vec![40, 40],
            activation: Activation::Relu,
            seed: 0,
        }
    }
}

impl MlpConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), PolicyError> {
        if self.hidden.len() > MAX_HIDDEN_LAYERS {
            return Err(PolicyError::InvalidConfig {
                field: "MlpConfig::hidden.len()".into(),
                value: self.hidden.len().to_string(),
                expected: "at most 16 hidden layers",
            });
        }
        for (i, &w) in self.hidden.iter().enumerate() {
            if w == 0 || w > MAX_WIDTH {
                return Err(PolicyError::InvalidConfig {
                    field: format!("MlpConfig::hidden[{i}]"),
                    value: w.to_string(),
                    expected: "a width in 1..=4096",
                });
            }
        }
        Ok(())
    }
}

/// Arithmetic of training: the minibatch forward/backward passes, the Adam
/// moments and the working copy of the weights during an epoch.
///
/// Either way the model's parameters are stored as `f64` (written back at
/// the end of every epoch), the per-sample loss and output residuals are
/// `f64`, and [`GaussianMlp::loss`], [`GaussianMlp::loss_and_gradient`],
/// [`Policy::act`] and [`GaussianMlp::mean_jacobian`] are always `f64`.
///
/// [`GaussianMlp::loss`]: crate::GaussianMlp::loss
/// [`GaussianMlp::loss_and_gradient`]: crate::GaussianMlp::loss_and_gradient
/// [`GaussianMlp::mean_jacobian`]: crate::GaussianMlp::mean_jacobian
/// [`Policy::act`]: crate::Policy::act
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arithmetic {
    /// Activations, backpropagated gradients, Adam moments and the weights
    /// being trained in `f32`, as Caffe (the paper's framework) trains:
    /// about 1.4× faster per epoch here (single-precision SIMD products,
    /// 4-wide Adam). The minibatch gradient differs from the exact `f64` one
    /// by `f32` rounding (relative ~1e-6), and trained parameters are
    /// `f32`-representable. Default.
    #[default]
    F32,
    /// Everything in `f64` (slower; for exact reproduction of the `f64`
    /// gradient of [`GaussianMlp::loss_and_gradient`](crate::GaussianMlp::loss_and_gradient)).
    F64,
}

/// Adam and minibatch settings for [`GaussianMlp::fit`](crate::GaussianMlp::fit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// Adam step size, in `(0, 1]`. Default `1e-3`.
    pub learning_rate: f64,
    /// Adam first-moment decay, in `[0, 1)`. Default 0.9.
    pub beta1: f64,
    /// Adam second-moment decay, in `[0, 1)`. Default 0.999.
    pub beta2: f64,
    /// Adam denominator guard, in `(0, 1]`. Default `1e-8`.
    pub epsilon: f64,
    /// L2 penalty coefficient on the weights (not the biases), added to the
    /// gradient as `weight_decay * w` (Caffe's convention, not decoupled
    /// AdamW). In `[0, 1]`. Default 0.
    pub weight_decay: f64,
    /// Minibatch size, in `1..=65536`. Default 64. The last minibatch of an
    /// epoch holds the remainder.
    pub batch_size: usize,
    /// Passes over the dataset per call to `fit`, in `1..=1_000_000`.
    /// Default 20. With [`step_budget`](Self::step_budget) this is an upper
    /// bound.
    pub epochs: usize,
    /// Budget of Adam steps (minibatches) per call to `fit`, in
    /// `0..=1_000_000_000`; 0 (the default) means no budget: exactly
    /// `epochs` epochs. With a budget `B > 0`, a dataset of `n` samples gets
    /// `clamp(⌈B / ⌈n / batch_size⌉⌉, 1, epochs)` whole epochs, so the cost
    /// of a warm-started refit stays constant as the dataset grows instead
    /// of growing with it.
    pub step_budget: usize,
    /// Seed of the minibatch shuffling (ChaCha8). Default 0.
    pub seed: u64,
    /// Arithmetic of the forward/backward passes. Default [`Arithmetic::F32`].
    pub arithmetic: Arithmetic,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
            weight_decay: 0.0,
            batch_size: 64,
            epochs: 20,
            step_budget: 0,
            seed: 0,
            arithmetic: Arithmetic::F32,
        }
    }
}

fn check_f64(
    field: &'static str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    expected: &'static str,
) -> Result<(), PolicyError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(PolicyError::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            expected,
        })
    }
}

impl TrainConfig {
    /// Checks every field, naming the first bad one and its range.
    pub fn validate(&self) -> Result<(), PolicyError> {
        check_f64(
            "TrainConfig::learning_rate",
            self.learning_rate,
            |v| v > 0.0 && v <= 1.0,
            "a value in (0, 1]",
        )?;
        check_f64(
            "TrainConfig::beta1",
            self.beta1,
            |v| (0.0..1.0).contains(&v),
            "a value in [0, 1)",
        )?;
        check_f64(
            "TrainConfig::beta2",
            self.beta2,
            |v| (0.0..1.0).contains(&v),
            "a value in [0, 1)",
        )?;
        check_f64(
            "TrainConfig::epsilon",
            self.epsilon,
            |v| v > 0.0 && v <= 1.0,
            "a value in (0, 1]",
        )?;
        check_f64(
            "TrainConfig::weight_decay",
            self.weight_decay,
            |v| (0.0..=1.0).contains(&v),
            "a value in [0, 1]",
        )?;
        if self.batch_size == 0 || self.batch_size > 65536 {
            return Err(PolicyError::InvalidConfig {
                field: "TrainConfig::batch_size".into(),
                value: self.batch_size.to_string(),
                expected: "a size in 1..=65536",
            });
        }
        if self.epochs == 0 || self.epochs > 1_000_000 {
            return Err(PolicyError::InvalidConfig {
                field: "TrainConfig::epochs".into(),
                value: self.epochs.to_string(),
                expected: "a count in 1..=1000000",
            });
        }
        if self.step_budget > 1_000_000_000 {
            return Err(PolicyError::InvalidConfig {
                field: "TrainConfig::step_budget".into(),
                value: self.step_budget.to_string(),
                expected: "a count in 0..=1000000000 (0: no budget)",
            });
        }
        Ok(())
    }

    /// Epochs that a fit on `samples` samples runs: `epochs`, or fewer under
    /// a [`step_budget`](Self::step_budget) (at least one).
    pub fn epochs_for(&self, samples: usize) -> usize {
        if self.step_budget == 0 {
            return self.epochs;
        }
        let batches = samples.div_ceil(self.batch_size.max(1)).max(1);
        self.step_budget
            .div_ceil(batches)
            .clamp(1, self.epochs.max(1))
    }
}

/// Checks the dimensions shared by models and datasets: an observation
/// dimension in `1..=MAX_OBSERVATION_DIM` and at least one control.
pub(crate) fn check_dimensions<const NU: usize>(observation_dim: usize) -> Result<(), PolicyError> {
    if observation_dim == 0 || observation_dim > MAX_OBSERVATION_DIM {
        return Err(PolicyError::InvalidConfig {
            field: "observation_dim".into(),
            value: observation_dim.to_string(),
            expected: "a dimension in 1..=1048576",
        });
    }
    if NU == 0 {
        return Err(PolicyError::InvalidConfig {
            field: "NU".into(),
            value: "0".into(),
            expected: "at least one control",
        });
    }
    Ok(())
}
