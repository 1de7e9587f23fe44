//! # plato-policy: the learner of PLATO
//!
//! Scope: the *learner* side of PLATO (Kahn et al., ICRA 2017) and its
//! baselines — a conditionally Gaussian policy
//! `π_θ(u | o) = N(μ_θ(o), Σ_θ)` whose mean is a fully connected network of
//! the raw observation `o` (laser or camera plus orientation and
//! velocities) and whose covariance is set in closed form; the supervised
//! dataset of MPC labels; the precision-weighted regression trained with
//! Adam; the policy Jacobian `∂μ_θ/∂o` (to linearise the policy in
//! MPC-GPS); and save/load. It knows nothing of dynamics, worlds or MPC:
//! controls are `NU` raw numbers (for the quadrotor, four motor angular
//! velocities in rad/s, hover ≈ 441.7 rad/s) and observations are slices of
//! `f64`.
//!
//! ## The function
//!
//! With layer widths `[d, h_1, …, h_k, NU]` (default `h = [40, 40]`, ReLU,
//! as in the paper):
//!
//! ```text
//! x_0   = (o − m_o) ⊘ s_o                      input whitening
//! x_l   = σ(W_l x_{l−1} + b_l),  l = 1..k      hidden layers (ReLU or tanh)
//! ŷ     = W_{k+1} x_k + b_{k+1}                normalised output
//! μ_θ(o) = m_u + s_u ⊙ ŷ                       raw control units
//! ```
//!
//! `m_o, s_o` are the per-dimension mean and standard deviation of the
//! observations, `m_u, s_u` those of the target means, all computed from the
//! data of the **first** fit and then frozen (stored with the model). A
//! dimension whose standard deviation is at most
//! [`ZERO_STD_RELATIVE`]` · max(1, |mean|)` gets scale 1 (it is centred, not
//! scaled). So raw motor speeds around 440 rad/s train like unit-variance
//! targets. Weights are initialised from the seed with He `N(0, 2/fan_in)`
//! (ReLU hidden layers), `N(0, 1/fan_in)` (ReLU output layer) or Xavier
//! `N(0, 2/(fan_in+fan_out))` (tanh); biases are zero.
//!
//! ## The loss
//!
//! Each sample `i` carries the teacher's mean `μ*_i` and precision `P_i`
//! (symmetric PSD, 1/(rad/s)²). The paper's weighted Euclidean loss is
//! `(1/N) Σ (μ*_i − μ_θ(o_i))ᵀ P_i (μ*_i − μ_θ(o_i))`. In normalised target
//! space, with `S = diag(s_u)`, `ŷ*_i = S⁻¹(μ*_i − m_u)` and
//! `μ* − μ_θ = S (ŷ* − ŷ)`, this is `(ŷ* − ŷ)ᵀ (S P S) (ŷ* − ŷ)`. To make the
//! learning rate independent of the precision's units, the crate divides by
//! the precision scale
//!
//! ```text
//! c = (1/N₁) Σ_i tr(S P_i S) / NU            (over the first fit's data, then frozen)
//! ```
//!
//! and minimises exactly
//!
//! ```text
//! L(θ) = (1/N) Σ_i (ŷ*_i − ŷ_i)ᵀ P̃_i (ŷ*_i − ŷ_i),    P̃_i = S P_i S / c
//!      = (1 / (c N)) Σ_i (μ*_i − μ_θ(o_i))ᵀ P_i (μ*_i − μ_θ(o_i)),
//! ```
//!
//! i.e. the paper's loss divided by the constant `c` (same minimiser). With
//! `P_i = S⁻²` for all `i`, `L` is the plain mean squared error of the
//! normalised targets summed over controls. A control with zero precision
//! has no influence on the weights. [`GaussianMlp::loss`] returns `L`;
//! minibatch gradients are of the same mean over the batch, plus
//! `weight_decay · W` on the weights (not biases) if configured.
//!
//! ## Training
//!
//! Each epoch shuffles the samples (ChaCha8 seeded from
//! [`TrainConfig::seed`], so training is deterministic) and takes one Adam
//! step per minibatch (default 64):
//!
//! ```text
//! m ← β₁ m + (1−β₁) g,   v ← β₂ v + (1−β₂) g²,
//! θ ← θ − α √(1−β₂ᵗ)/(1−β₁ᵗ) · m / (√v + ε √(1−β₂ᵗ))
//! ```
//!
//! (Kingma & Ba's bias-corrected update, with the corrections folded into
//! the step size and ε). A second [`GaussianMlp::fit`] warm-starts from the
//! current weights with the frozen normalisation (the Adam moments restart
//! at zero, as a fresh Caffe solver would), so its `initial_loss` equals the
//! previous `final_loss` on the same data. Training runs in `f32` by default
//! ([`Arithmetic::F32`], as Caffe trains: passes, Adam moments and the
//! weights being updated; the stored parameters, the per-sample loss and the
//! public loss, gradient, action and Jacobian API stay `f64`) or entirely in
//! `f64` ([`Arithmetic::F64`]).
//!
//! ## The covariance
//!
//! After fitting, `Σ_θ = P̄⁻¹` with `P̄ = (1/N) Σ_i P_i` in raw units (so
//! `Σ_θ` is in (rad/s)²). This is the constant covariance that minimises the
//! average `KL(π_θ ‖ π*)` over the training points (Levine & Koltun 2013):
//! the Σ-dependent part is `½ tr(P̄ Σ) − ½ ln|Σ|`, stationary at
//! `Σ = P̄⁻¹`. The inverse goes through an eigendecomposition with
//! eigenvalues floored at [`COVARIANCE_EIGEN_FLOOR`]` · λ_max`
//! ([`covariance_from_precisions`]); before the first fit the covariance is
//! the identity (or what [`GaussianMlp::set_covariance`] set).
//!
//! ## ONNX export
//!
//! [`GaussianMlp::to_onnx`] (or [`save_onnx`](GaussianMlp::save_onnx))
//! writes the network as an ONNX model (IR version [`ONNX_IR_VERSION`] = 7,
//! opset [`ONNX_OPSET`] = 13, encoded by the crate itself): input
//! `observation` (`batch × observation_dim`, raw units, `batch` symbolic),
//! outputs `mean` (`batch × NU`, what [`Policy::act`] returns as the mean
//! for each row, raw control units) and `covariance` (`NU × NU`, the
//! constant `Σ_θ`, also in the `metadata_props` as `plato.covariance`), in
//! `double` ([`OnnxPrecision::F64`], within 1e-12 of `act`) or `float`.
//! The graph is the function above: `Sub`/`Mul` whitening, one `Gemm` per
//! layer with `Relu` or `Tanh`, `Mul`/`Add` back to raw units.
//! [`OnnxModel`] parses such a file and evaluates it (in `f64`, for
//! checks without an ONNX runtime). In Python:
//!
//! ```text
//! import numpy as np, onnxruntime as ort
//! session = ort.InferenceSession("policy.onnx", providers=["CPUExecutionProvider"])
//! mean, covariance = session.run(["mean", "covariance"], {"observation": obs})  # obs: (batch, d) float64
//! ```
//!
//! `docs/onnx.md` of the workspace lists the names, the metadata and what
//! was checked against onnxruntime.
//!
//! ## Allocation and threads
//!
//! [`Policy::act`] and [`GaussianMlp::mean_jacobian`] take `&self` and use a
//! per-thread scratch buffer (a `thread_local!` `Vec`, grown once per thread
//! to the largest network it evaluates), so they do not allocate in steady
//! state and the model is `Send + Sync` (share it by reference across
//! threads). Training preallocates its minibatch workspace (the weights in
//! the training arithmetic, every layer's activations, two gradient buffers
//! and the parameter gradient) once per [`AdamFitter`] (one per
//! [`GaussianMlp::fit`]) and reuses it for every minibatch of every epoch;
//! nothing in this crate allocates per sample or per minibatch. The three
//! matrix products per layer and minibatch go through
//! `faer::linalg::matmul::matmul` with `Par::Seq` (no threads inside a
//! product: callers parallelise over seeds or runs) and write into that
//! workspace. faer packs operands into a per-thread buffer that it allocates
//! on a thread's first large product, so steady-state training does not
//! allocate.
//!
//! ## Example
//!
//! ```
//! use nalgebra::{SMatrix, SVector};
//! use plato_policy::{Dataset, GaussianMlp, MlpConfig, Policy, TrainConfig};
//!
//! // Teacher: u = 440 + 20 sin(o0) + 5 o1 (rad/s) on 2 controls, precision 1/(rad/s)^2.
//! let mut data = Dataset::<2>::new(3)?;
//! for i in 0..500 {
//!     let t = i as f64 / 500.0;
//!     let o = [6.0 * t - 3.0, (7.0 * t).cos(), 0.5];
//!     let mu = SVector::<f64, 2>::new(440.0 + 20.0 * o[0].sin() + 5.0 * o[1], 430.0 - 10.0 * o[1]);
//!     data.push(&o, mu, SMatrix::<f64, 2, 2>::identity())?;
//! }
//! let mut policy = GaussianMlp::<2>::new(3, MlpConfig::default())?;
//! let config = TrainConfig { epochs: 200, learning_rate: 3e-3, ..TrainConfig::default() };
//! let report = policy.fit(&data, &config)?;
//! assert!(report.final_loss < 0.05 * report.initial_loss);
//!
//! // An observation on the data's manifold (t = 0.55).
//! let o = [0.3, 3.85_f64.cos(), 0.5];
//! let action = policy.act(&o)?;
//! let expected = 440.0 + 20.0 * 0.3_f64.sin() + 5.0 * o[1];
//! assert!((action.mean[0] - expected).abs() < 2.0); // rad/s
//! // Closed-form covariance: inverse of the average precision (identity here).
//! assert!((action.covariance - SMatrix::<f64, 2, 2>::identity()).norm() < 1e-9);
//!
//! // Round trip through JSON is exact.
//! let restored = GaussianMlp::<2>::from_json(&policy.to_json())?;
//! assert_eq!(restored.act(&o)?, action);
//! # Ok::<(), plato_policy::PolicyError>(())
//! ```
#![warn(missing_docs)]

mod action;
mod batch;
mod batch_act;
mod config;
mod covariance;
mod dataset;
mod error;
mod io;
mod jacobian;
mod layout;
mod loss;
mod matmul;
mod mlp;
mod normalisation;
mod onnx;
mod onnx_eval;
mod onnx_graph;
mod onnx_model;
mod protobuf;
mod real;
mod train;

pub use action::{GaussianAction, Policy};
pub use config::{
    Activation, Arithmetic, MAX_HIDDEN_LAYERS, MAX_OBSERVATION_DIM, MAX_WIDTH, MlpConfig,
    TrainConfig,
};
pub use covariance::{COVARIANCE_EIGEN_FLOOR, covariance_from_precisions};
pub use dataset::{Dataset, PSD_TOLERANCE, SYMMETRY_TOLERANCE, Sample};
pub use error::{FormatSource, PolicyError};
pub use io::{FORMAT_NAME, FORMAT_VERSION};
pub use mlp::GaussianMlp;
pub use normalisation::ZERO_STD_RELATIVE;
pub use onnx::{ONNX_IR_VERSION, ONNX_OPSET, OnnxPrecision};
pub use onnx_eval::MAX_TENSOR_ENTRIES;
pub use onnx_graph::{OnnxTensor, OnnxValueInfo};
pub use onnx_model::OnnxModel;
pub use train::{AdamFitter, TrainReport};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
