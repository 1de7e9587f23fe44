//! ONNX files: malformed or foreign bytes are errors, never panics; and
//! the models and reference actions for `tests/onnx_check.py` (the
//! independent check with onnxruntime) are written here.

use std::path::Path;

use plato_policy::{GaussianMlp, OnnxModel, OnnxPrecision, OnnxTensor, Policy, PolicyError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::onnx::{CASES, batch, fitted, observations};

/// A small fitted policy, its export, and a probe batch of 3 observations.
fn small() -> (GaussianMlp<4>, Vec<u8>, OnnxTensor) {
    let policy = fitted(&CASES[6]);
    let bytes = policy.to_onnx(OnnxPrecision::F64);
    let probe = batch(&observations(policy.observation_dim(), 3), 7);
    (policy, bytes, probe)
}

/// Parses and runs `bytes` on `probe`.
fn parse_and_run(bytes: &[u8], probe: &OnnxTensor) -> Result<Vec<OnnxTensor>, PolicyError> {
    OnnxModel::parse(bytes).and_then(|m| m.run(probe))
}

#[test]
fn a_truncated_file_is_an_error_or_the_same_model() {
    let (_, bytes, probe) = small();
    let full = parse_and_run(&bytes, &probe).unwrap();
    let mut accepted = 0;
    for cut in 0..bytes.len() {
        // A cut between two top-level fields leaves a valid (shorter)
        // model; any other cut runs a field past the end.
        if let Ok(out) = parse_and_run(&bytes[..cut], &probe) {
            assert_eq!(out, full, "cut at {cut}");
            accepted += 1;
        }
    }
    // At most the boundaries after the graph (opset, then each metadata entry).
    assert!(accepted <= 8, "{accepted} truncations accepted");
}

#[test]
fn corrupted_bytes_never_panic() {
    let (_, bytes, probe) = small();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut errors = 0;
    for _ in 0..3000 {
        let mut b = bytes.clone();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..b.len());
            b[i] = rng.random();
        }
        // An error, or some result: never a panic.
        errors += usize::from(parse_and_run(&b, &probe).is_err());
    }
    assert!(
        errors > 100,
        "only {errors} of 3000 corruptions were refused"
    );
    for len in 0..300 {
        let garbage: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        assert!(
            parse_and_run(&garbage, &probe).is_err(),
            "{len} random bytes"
        );
    }
}

#[test]
fn foreign_and_unsupported_content_is_named_in_the_error() {
    let (policy, bytes, probe) = small();
    let message = |r: Result<Vec<OnnxTensor>, PolicyError>| r.unwrap_err().to_string();
    // An empty file parses as an empty model, which has no input.
    let empty = message(parse_and_run(&[], &probe));
    assert!(empty.contains("0 graph inputs"), "{empty}");
    // A JSON policy file is not an ONNX file.
    let json = message(parse_and_run(policy.to_json().as_bytes(), &probe));
    assert!(json.contains("ONNX model"), "{json}");
    // An operator outside the subset.
    let tanh = bytes.windows(4).position(|w| w == b"Tanh").unwrap();
    let mut b = bytes.clone();
    b[tanh + 3] = b'x';
    let op = message(parse_and_run(&b, &probe));
    assert!(op.contains("unsupported operator `Tanx`"), "{op}");
    // An operand that nothing defines: the first `W0` in the file is the
    // first Gemm's operand (the nodes come before the initializers).
    let w0 = bytes.windows(3).position(|w| w == b"\x02W0").unwrap();
    let mut b = bytes.clone();
    b[w0 + 1] = b'V';
    let missing = message(parse_and_run(&b, &probe));
    assert!(missing.contains("`V0` is not defined"), "{missing}");
    // A file that does not exist.
    let io = OnnxModel::load("/nonexistent/plato/model.onnx");
    assert!(matches!(io, Err(PolicyError::Io { .. })));
}

/// A reference case for `tests/onnx_check.py`: the model file, its element
/// type, the observations and what `act` returns for them.
fn write_reference(dir: &Path, stem: &str, policy: &GaussianMlp<4>, precision: OnnxPrecision) {
    let model = format!("{stem}.onnx");
    policy.save_onnx(dir.join(&model), precision).unwrap();
    let dim = policy.observation_dim();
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
    let element_type = match precision {
        OnnxPrecision::F64 => "double",
        OnnxPrecision::F32 => "float",
    };
    let reference = serde_json::json!({
        "model": model,
        "element_type": element_type,
        "observations": rows,
        "means": means,
        "covariance": cov,
    });
    let path = dir.join(format!("{stem}.reference.json"));
    std::fs::write(path, reference.to_string()).unwrap();
    // The file reads back as the model it was written from.
    let back = OnnxModel::load(dir.join(&model)).unwrap();
    assert_eq!(back.outputs().len(), 2);
}

/// Writes, for three of the cases, a `double` and a `float` model and
/// their `*.reference.json` into `<target>/tmp/onnx_check/`, for
/// `python3 crates/plato-policy/tests/onnx_check.py`.
#[test]
fn writes_the_references_for_the_onnxruntime_check() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("onnx_check");
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    for (case, stem) in [
        (&CASES[0], "laser_relu"),
        (&CASES[4], "camera_tanh"),
        (&CASES[6], "three_tanh_layers"),
    ] {
        let policy = fitted(case);
        write_reference(&dir, &format!("{stem}_f64"), &policy, OnnxPrecision::F64);
        write_reference(&dir, &format!("{stem}_f32"), &policy, OnnxPrecision::F32);
    }
    let written = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(written, 12);
}
