//! Proptest strategies and small helpers shared by the tests.

use nalgebra::{SMatrix, SVector};
use plato_policy::{Activation, Dataset, GaussianMlp, MlpConfig};
use proptest::prelude::*;

/// A random architecture: observation dimension, hidden widths (up to 11,
/// wider than an f32 AVX2 register), activation, seed.
pub fn architecture() -> impl Strategy<Value = (usize, MlpConfig)> {
    (
        1usize..10,
        prop::collection::vec(1usize..12, 0..3),
        prop_oneof![Just(Activation::Relu), Just(Activation::Tanh)],
        any::<u64>(),
    )
        .prop_map(|(d, hidden, activation, seed)| {
            (
                d,
                MlpConfig {
                    hidden,
                    activation,
                    seed,
                },
            )
        })
}

/// A random symmetric positive-definite `NU × NU` matrix, `A Aᵀ + 0.1 I`,
/// scaled by `scale` (inverse raw units squared).
pub fn spd<const NU: usize>(scale: f64) -> impl Strategy<Value = SMatrix<f64, NU, NU>> {
    prop::collection::vec(-1.0f64..1.0, NU * NU).prop_map(move |v| {
        let a = SMatrix::<f64, NU, NU>::from_column_slice(&v);
        (a * a.transpose() + SMatrix::<f64, NU, NU>::identity() * 0.1) * scale
    })
}

/// A random dataset with `1..max_n` samples: observations in [-2, 2],
/// means around 440 (rad/s) with spread 20, SPD precisions.
pub fn dataset<const NU: usize>(
    obs_dim: usize,
    max_n: usize,
) -> impl Strategy<Value = Dataset<NU>> {
    prop::collection::vec(
        (
            prop::collection::vec(-2.0f64..2.0, obs_dim),
            prop::collection::vec(-1.0f64..1.0, NU),
            spd::<NU>(0.01),
        ),
        1..max_n,
    )
    .prop_map(move |samples| {
        let mut d = Dataset::<NU>::new(obs_dim).expect("valid dim");
        for (o, mu, p) in samples {
            let mu = SVector::<f64, NU>::from_fn(|k, _| 440.0 + 20.0 * mu[k]);
            d.push(&o, mu, p).expect("valid sample");
        }
        d
    })
}

/// Independent reference forward pass from the public parameters and
/// normalisation: returns the raw-unit mean and every hidden
/// pre-activation (to stay away from ReLU kinks in finite differences).
pub fn reference_forward<const NU: usize>(
    model: &GaussianMlp<NU>,
    o: &[f64],
) -> (SVector<f64, NU>, Vec<f64>) {
    let sizes = model.layer_sizes();
    let p = model.parameters();
    let mut x: Vec<f64> = o
        .iter()
        .zip(model.input_mean())
        .zip(model.input_std())
        .map(|((v, m), s)| (v - m) / s)
        .collect();
    let mut pre = Vec::new();
    let mut off = 0;
    let n_layers = sizes.len() - 1;
    for l in 0..n_layers {
        let (fi, fo) = (sizes[l], sizes[l + 1]);
        let w = &p[off..off + fi * fo];
        let b = &p[off + fi * fo..off + fi * fo + fo];
        off += fi * fo + fo;
        let mut z: Vec<f64> = (0..fo)
            .map(|i| b[i] + (0..fi).map(|j| w[j * fo + i] * x[j]).sum::<f64>())
            .collect();
        if l + 1 < n_layers {
            pre.extend_from_slice(&z);
            for v in &mut z {
                *v = match model.config().activation {
                    Activation::Relu => v.max(0.0),
                    Activation::Tanh => v.tanh(),
                };
            }
        }
        x = z;
    }
    let m = model.output_mean();
    let s = model.output_std();
    (SVector::<f64, NU>::from_fn(|k, _| m[k] + s[k] * x[k]), pre)
}

/// Smallest |pre-activation| over every sample of `data` (∞ without hidden layers).
pub fn min_abs_preactivation<const NU: usize>(model: &GaussianMlp<NU>, data: &Dataset<NU>) -> f64 {
    data.iter()
        .flat_map(|s| reference_forward(model, s.observation).1)
        .fold(f64::INFINITY, |a, z| a.min(z.abs()))
}

/// `|a − b| ≤ rel · max(|a|, |b|) + abs`.
pub fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}
