//! ONNX export: the exported graph computes the means of `act` (checked
//! with the crate's own reader and evaluator), carries the covariance as an
//! output and in its metadata, and malformed files are refused without a
//! panic. The last test also writes the models and reference actions that
//! `tests/onnx_check.py` compares with onnxruntime.

use nalgebra::{SMatrix, SVector};
use plato_policy::{
    Activation, Dataset, GaussianMlp, MlpConfig, OnnxModel, OnnxPrecision, OnnxTensor, Policy,
    TrainConfig,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A fitted network on `dim` inputs with 4 controls around the hover speed.
fn fitted(dim: usize, hidden: Vec<usize>, activation: Activation) -> GaussianMlp<4> {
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
        hidden,
        activation,
        seed: 1,
    };
    let mut m = GaussianMlp::<4>::new(dim, config).unwrap();
    let train = TrainConfig {
        epochs: 3,
        ..TrainConfig::default()
    };
    m.fit(&data, &train).unwrap();
    m
}

/// `batch` seeded observations, row after row.
fn observations(dim: usize, batch: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    (0..batch * dim)
        .map(|_| rng.random_range(-3.0..3.0))
        .collect()
}

/// The exported model's `mean` and `covariance` for `obs`.
fn run(bytes: &[u8], obs: &[f64], dim: usize) -> (OnnxTensor, OnnxTensor) {
    let model = OnnxModel::parse(bytes).unwrap();
    let input = OnnxTensor {
        dims: vec![obs.len() / dim, dim],
        values: obs.to_vec(),
    };
    let mut out = model.run(&input).unwrap().into_iter();
    (out.next().unwrap(), out.next().unwrap())
}

#[test]
fn the_exported_graph_gives_the_actions_of_act() {
    for (dim, hidden, activation) in [
        (40, vec![40, 40], Activation::Relu),
        (110, vec![40, 40], Activation::Relu),
        (7, vec![9], Activation::Tanh),
        (5, vec![], Activation::Relu),
    ] {
        let policy = fitted(dim, hidden, activation);
        let obs = observations(dim, 17);
        let (mean, cov) = run(&policy.to_onnx(OnnxPrecision::F64), &obs, dim);
        assert_eq!(mean.dims, vec![17, 4]);
        assert_eq!(cov.dims, vec![4, 4]);
        for (i, o) in obs.chunks_exact(dim).enumerate() {
            let a = policy.act(o).unwrap();
            for k in 0..4 {
                let got = mean.values[i * 4 + k];
                assert!(
                    (got - a.mean[k]).abs() < 1e-6,
                    "{dim}: {got} vs {}",
                    a.mean[k]
                );
                assert_eq!(cov.values[k * 4 + i % 4], a.covariance[(k, i % 4)]);
            }
        }
        // Single precision: parameters rounded to f32, means within 1e-5 relative.
        let (mean32, _) = run(&policy.to_onnx(OnnxPrecision::F32), &obs, dim);
        for (i, o) in obs.chunks_exact(dim).enumerate() {
            let a = policy.act(o).unwrap();
            for k in 0..4 {
                let got = mean32.values[i * 4 + k];
                assert!((got - a.mean[k]).abs() < 1e-5 * a.mean[k].abs().max(1.0));
            }
        }
    }
}

#[test]
fn the_model_declares_its_interface_and_metadata() {
    let policy = fitted(6, vec![8, 8], Activation::Relu);
    let model = OnnxModel::parse(&policy.to_onnx(OnnxPrecision::F64)).unwrap();
    assert_eq!(model.versions(), (7, 13));
    assert_eq!(model.inputs().len(), 1);
    assert_eq!(model.inputs()[0].name, "observation");
    assert_eq!(model.inputs()[0].dims, vec![None, Some(6)]);
    let names: Vec<&str> = model.outputs().iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["mean", "covariance"]);
    assert_eq!(model.metadata_value("plato.action_dim"), Some("4"));
    assert_eq!(model.metadata_value("plato.observation_dim"), Some("6"));
    assert_eq!(model.metadata_value("plato.activation"), Some("relu"));
    let cov: Vec<f64> =
        serde_json::from_str(model.metadata_value("plato.covariance").unwrap()).unwrap();
    let want = policy.covariance();
    assert_eq!(
        cov,
        (0..16).map(|i| want[(i / 4, i % 4)]).collect::<Vec<_>>()
    );
    // A batch of the wrong width is refused.
    let bad = OnnxTensor {
        dims: vec![2, 5],
        values: vec![0.0; 10],
    };
    assert!(model.run(&bad).is_err());
}

#[test]
fn malformed_files_are_errors_not_panics() {
    let policy = fitted(4, vec![3], Activation::Relu);
    let bytes = policy.to_onnx(OnnxPrecision::F64);
    let probe = OnnxTensor {
        dims: vec![1, 4],
        values: vec![0.5; 4],
    };
    for cut in [1, 2, 7, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
        let r = OnnxModel::parse(&bytes[..cut]).and_then(|m| m.run(&probe));
        assert!(r.is_err(), "a model cut at {cut} bytes was accepted");
    }
    // Corrupted bytes: an error or some result, never a panic.
    let mut flipped = bytes.clone();
    for b in flipped.iter_mut().step_by(7) {
        *b ^= 0x5a;
    }
    let _ = OnnxModel::parse(&flipped).and_then(|m| m.run(&probe));
}

/// Writes `model.onnx` (f64), `model_f32.onnx` and `reference.json` (the
/// observations and `act`'s means and covariance) for
/// `tests/onnx_check.py` into `<target>/tmp/onnx_check/`.
#[test]
fn writes_the_reference_for_the_onnxruntime_check() {
    let dim = 40;
    let policy = fitted(dim, vec![40, 40], Activation::Relu);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("onnx_check");
    std::fs::create_dir_all(&dir).unwrap();
    policy
        .save_onnx(dir.join("model.onnx"), OnnxPrecision::F64)
        .unwrap();
    policy
        .save_onnx(dir.join("model_f32.onnx"), OnnxPrecision::F32)
        .unwrap();
    let obs = observations(dim, 32);
    let rows: Vec<Vec<f64>> = obs.chunks_exact(dim).map(<[f64]>::to_vec).collect();
    let means: Vec<Vec<f64>> = rows
        .iter()
        .map(|o| policy.act(o).unwrap().mean.iter().copied().collect())
        .collect();
    let c = policy.covariance();
    let cov: Vec<Vec<f64>> = (0..4)
        .map(|i| (0..4).map(|j| c[(i, j)]).collect())
        .collect();
    let reference = serde_json::json!({
        "observations": rows,
        "means": means,
        "covariance": cov,
    });
    std::fs::write(dir.join("reference.json"), reference.to_string()).unwrap();
    let back = OnnxModel::load(dir.join("model.onnx")).unwrap();
    assert_eq!(back.outputs().len(), 2);
}
