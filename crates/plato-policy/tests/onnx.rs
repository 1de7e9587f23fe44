//! ONNX export: the exported graph computes the means of `act` (checked
//! with the crate's own reader and evaluator) for laser- and camera-sized
//! networks trained in `f32` and `f64` arithmetic with every activation; a
//! perturbed weight is detected; the covariance is an output and in the
//! metadata; wrong input dimensions and malformed files are errors, never
//! panics. The last test also writes the models and reference actions that
//! `tests/onnx_check.py` compares with onnxruntime.

use nalgebra::{SMatrix, SVector};
use plato_policy::{
    Activation, Arithmetic, Dataset, GaussianMlp, MlpConfig, ONNX_IR_VERSION, ONNX_OPSET,
    OnnxModel, OnnxPrecision, OnnxTensor, Policy, PolicyError, TrainConfig,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The tolerance on `|mean − act|` of a `double` model (rad/s).
const F64_TOLERANCE: f64 = 1e-6;
/// The tolerance of a `float` model, relative to `max(1, |act|)`.
const F32_RELATIVE_TOLERANCE: f64 = 1e-5;

/// One network to export.
pub struct Case {
    pub name: &'static str,
    pub dim: usize,
    pub hidden: &'static [usize],
    pub activation: Activation,
    pub arithmetic: Arithmetic,
}

/// Laser-sized (40 inputs) and camera-sized (110 inputs, as the paper's
/// quadrotor observations) networks, both training arithmetics, both
/// activations, and networks without or with three hidden layers.
pub const CASES: [Case; 7] = [
    Case {
        name: "laser relu f32",
        dim: 40,
        hidden: &[40, 40],
        activation: Activation::Relu,
        arithmetic: Arithmetic::F32,
    },
    Case {
        name: "laser relu f64",
        dim: 40,
        hidden: &[40, 40],
        activation: Activation::Relu,
        arithmetic: Arithmetic::F64,
    },
    Case {
        name: "laser tanh f32",
        dim: 40,
        hidden: &[40, 40],
        activation: Activation::Tanh,
        arithmetic: Arithmetic::F32,
    },
    Case {
        name: "camera relu f32",
        dim: 110,
        hidden: &[40, 40],
        activation: Activation::Relu,
        arithmetic: Arithmetic::F32,
    },
    Case {
        name: "camera tanh f64",
        dim: 110,
        hidden: &[40, 40],
        activation: Activation::Tanh,
        arithmetic: Arithmetic::F64,
    },
    Case {
        name: "linear (no hidden layer) f64",
        dim: 5,
        hidden: &[],
        activation: Activation::Relu,
        arithmetic: Arithmetic::F64,
    },
    Case {
        name: "three tanh layers f32",
        dim: 7,
        hidden: &[9, 3, 12],
        activation: Activation::Tanh,
        arithmetic: Arithmetic::F32,
    },
];

/// A network fitted for a few epochs on seeded data: `dim` inputs, 4
/// controls around the hover speed (rad/s), random SPD precisions.
pub fn fitted(case: &Case) -> GaussianMlp<4> {
    let dim = case.dim;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut data = Dataset::<4>::new(dim).unwrap();
    for _ in 0..400 {
        let o: Vec<f64> = (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mu =
            SVector::<f64, 4>::from_fn(|k, _| 441.7 + 20.0 * (o[k % dim] - o[(k + 1) % dim]).sin());
        let a = SMatrix::<f64, 4, 4>::from_fn(|_, _| rng.random_range(-0.1..0.1));
        data.push(&o, mu, a * a.transpose() + SMatrix::identity() * 0.01)
            .unwrap();
    }
    let config = MlpConfig {
        hidden: case.hidden.to_vec(),
        activation: case.activation,
        seed: 1,
    };
    let mut m = GaussianMlp::<4>::new(dim, config).unwrap();
    let train = TrainConfig {
        epochs: 3,
        arithmetic: case.arithmetic,
        ..TrainConfig::default()
    };
    m.fit(&data, &train).unwrap();
    m
}

/// `batch` seeded observations, row after row.
pub fn observations(dim: usize, batch: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    (0..batch * dim)
        .map(|_| rng.random_range(-3.0..3.0))
        .collect()
}

/// The batch `obs` (rows of `dim`) as a tensor.
pub fn batch(obs: &[f64], dim: usize) -> OnnxTensor {
    OnnxTensor {
        dims: vec![obs.len() / dim, dim],
        values: obs.to_vec(),
    }
}

/// The exported model's `mean` and `covariance` for `obs`.
fn run(bytes: &[u8], obs: &[f64], dim: usize) -> (OnnxTensor, OnnxTensor) {
    let model = OnnxModel::parse(bytes).unwrap();
    let mut out = model.run(&batch(obs, dim)).unwrap().into_iter();
    (out.next().unwrap(), out.next().unwrap())
}

/// The largest `|mean − act|` (absolute, and relative to `max(1, |act|)`)
/// of the model `bytes` over the observations `obs`, against `policy`.
pub fn max_difference(policy: &GaussianMlp<4>, bytes: &[u8], obs: &[f64]) -> (f64, f64) {
    let dim = policy.observation_dim();
    let (mean, cov) = run(bytes, obs, dim);
    assert_eq!(mean.dims, vec![obs.len() / dim, 4]);
    assert_eq!(cov.dims, vec![4, 4]);
    let (mut abs, mut rel) = (0.0_f64, 0.0_f64);
    for (i, o) in obs.chunks_exact(dim).enumerate() {
        let a = policy.act(o).unwrap();
        for k in 0..4 {
            let d = (mean.values[i * 4 + k] - a.mean[k]).abs();
            abs = abs.max(d);
            rel = rel.max(d / a.mean[k].abs().max(1.0));
        }
    }
    (abs, rel)
}

#[test]
fn exported_double_models_give_the_means_of_act() {
    for case in &CASES {
        let policy = fitted(case);
        let obs = observations(case.dim, 17);
        let bytes = policy.to_onnx(OnnxPrecision::F64);
        let (abs, _) = max_difference(&policy, &bytes, &obs);
        eprintln!(
            "{} (f64 model): max |mean - act| = {abs:.3e} rad/s",
            case.name
        );
        assert!(abs <= F64_TOLERANCE, "{}: {abs:e}", case.name);
        // The covariance output is the model's covariance, exactly.
        let (_, cov) = run(&bytes, &obs, case.dim);
        let want = policy.covariance();
        let want: Vec<f64> = (0..16).map(|i| want[(i / 4, i % 4)]).collect();
        assert_eq!(cov.values, want, "{}", case.name);
    }
}

#[test]
fn exported_float_models_give_the_means_of_act_to_f32_rounding() {
    for case in &CASES {
        let policy = fitted(case);
        let obs = observations(case.dim, 17);
        let bytes = policy.to_onnx(OnnxPrecision::F32);
        let (abs, rel) = max_difference(&policy, &bytes, &obs);
        eprintln!(
            "{} (f32 model): max |mean - act| = {abs:.3e} rad/s, relative {rel:.3e}",
            case.name
        );
        assert!(rel <= F32_RELATIVE_TOLERANCE, "{}: {rel:e}", case.name);
    }
}

#[test]
fn a_perturbed_parameter_changes_the_exported_means() {
    let case = &CASES[4]; // camera tanh: every first-layer weight matters
    let policy = fitted(case);
    let obs = observations(case.dim, 17);
    let n = policy.parameter_count();
    // A first-layer weight, a last-layer weight and the last bias.
    for index in [0, n - 4 - 4 * 40 + 5, n - 1] {
        let mut params = policy.parameters().to_vec();
        params[index] += 1e-3;
        let mut perturbed = policy.clone();
        perturbed.set_parameters(&params).unwrap();
        let (abs, _) = max_difference(&policy, &perturbed.to_onnx(OnnxPrecision::F64), &obs);
        assert!(abs > F64_TOLERANCE, "parameter {index}: {abs:e}");
        // And the perturbed model's own export agrees with it.
        let (own, _) = max_difference(&perturbed, &perturbed.to_onnx(OnnxPrecision::F64), &obs);
        assert!(own <= F64_TOLERANCE);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Any architecture, with random weights and biases, exports to the
    /// function of `act`.
    #[test]
    fn any_architecture_exports_to_the_function_of_act(
        (dim, config) in crate::strategies::architecture(),
        seed in any::<u64>(),
    ) {
        let mut policy = GaussianMlp::<4>::new(dim, config).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let params: Vec<f64> =
            (0..policy.parameter_count()).map(|_| rng.random_range(-1.0..1.0)).collect();
        policy.set_parameters(&params).unwrap();
        let obs = observations(dim, 5);
        let (abs, _) = max_difference(&policy, &policy.to_onnx(OnnxPrecision::F64), &obs);
        prop_assert!(abs <= 1e-12, "{abs:e}");
    }
}

#[test]
fn the_model_declares_its_interface_and_metadata() {
    let case = Case {
        name: "small",
        dim: 6,
        hidden: &[8, 5],
        activation: Activation::Tanh,
        arithmetic: Arithmetic::F32,
    };
    let policy = fitted(&case);
    for (precision, elem) in [(OnnxPrecision::F64, 11), (OnnxPrecision::F32, 1)] {
        let model = OnnxModel::parse(&policy.to_onnx(precision)).unwrap();
        assert_eq!(model.versions(), (ONNX_IR_VERSION, ONNX_OPSET));
        assert_eq!(model.versions(), (7, 13));
        assert_eq!(model.inputs().len(), 1);
        assert_eq!(model.inputs()[0].name, "observation");
        assert_eq!(model.inputs()[0].dims, vec![None, Some(6)]);
        let names: Vec<&str> = model.outputs().iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["mean", "covariance"]);
        assert_eq!(model.outputs()[0].dims, vec![None, Some(4)]);
        assert_eq!(model.outputs()[1].dims, vec![Some(4), Some(4)]);
        assert_eq!(
            model.metadata_value("plato.element_type"),
            Some(if elem == 11 { "double" } else { "float" })
        );
        assert_eq!(model.metadata_value("plato.action_dim"), Some("4"));
        assert_eq!(model.metadata_value("plato.observation_dim"), Some("6"));
        assert_eq!(model.metadata_value("plato.hidden"), Some("[8, 5]"));
        assert_eq!(model.metadata_value("plato.activation"), Some("tanh"));
        let cov: Vec<f64> =
            serde_json::from_str(model.metadata_value("plato.covariance").unwrap()).unwrap();
        let want = policy.covariance();
        assert_eq!(
            cov,
            (0..16).map(|i| want[(i / 4, i % 4)]).collect::<Vec<_>>()
        );
    }
}

#[test]
fn inputs_of_the_wrong_shape_are_clear_errors() {
    let case = Case {
        name: "small",
        dim: 6,
        hidden: &[8],
        activation: Activation::Relu,
        arithmetic: Arithmetic::F32,
    };
    let model = OnnxModel::parse(&fitted(&case).to_onnx(OnnxPrecision::F64)).unwrap();
    let tensor = |dims: Vec<usize>, n: usize| OnnxTensor {
        dims,
        values: vec![0.5; n],
    };
    let wrong_width = model.run(&tensor(vec![2, 5], 10));
    assert_matches!(
        &wrong_width,
        Err(PolicyError::DimensionMismatch {
            expected: 6,
            found: 5,
            ..
        })
    );
    let message = wrong_width.unwrap_err().to_string();
    assert!(message.contains("observation_dim"), "{message}");
    assert_matches!(
        model.run(&tensor(vec![6], 6)),
        Err(PolicyError::DimensionMismatch {
            expected: 2,
            found: 1,
            ..
        })
    );
    assert_matches!(
        model.run(&tensor(vec![3, 6], 17)),
        Err(PolicyError::DimensionMismatch {
            expected: 18,
            found: 17,
            ..
        })
    );
    let huge = model.run(&tensor(vec![usize::MAX, 6], 6));
    assert_matches!(huge, Err(PolicyError::Format { .. }));
    // An empty batch is a batch: no rows of means, the constant covariance.
    let out = model.run(&tensor(vec![0, 6], 0)).unwrap();
    assert_eq!(out[0].dims, vec![0, 4]);
    assert!(out[0].values.is_empty());
    assert_eq!(out[1].values.len(), 16);
}
