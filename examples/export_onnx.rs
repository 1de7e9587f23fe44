//! Exports the trained policies of a run folder as ONNX models
//! (docs/onnx.md).
//!
//! ```text
//! cargo run --release --example export_onnx -- RUN_DIR [OUT_DIR] [--f32] [--reference]
//! ```
//!
//! Reads every `RUN_DIR/policies/*.json` (the `plato-policy/gaussian-mlp`
//! files a run saves, e.g. `plato_lambda=100_-seed1000.json`) and writes
//! `OUT_DIR/<same name>.onnx` (default `OUT_DIR`: `RUN_DIR/onnx`), in
//! `double` or, with `--f32`, in `float`. Each exported model is read back
//! and run by plato-policy's own ONNX evaluator on 16 seeded observations
//! around the policy's input normalisation, and its means are compared with
//! `Policy::act`; the largest difference is printed. With `--reference`,
//! those observations and `act`'s means and covariance are also written to
//! `OUT_DIR/<name>.reference.json`, which
//! `python3 crates/plato-policy/tests/onnx_check.py OUT_DIR` checks with
//! onnxruntime. Exits 1 if a policy could not be exported or its check
//! failed, 2 for bad arguments.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plato::policy::{GaussianMlp, OnnxModel, OnnxPrecision, OnnxTensor, Policy};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Observations each exported model is checked on.
const CHECK_OBSERVATIONS: usize = 16;

/// What the command line asks for.
struct Args {
    run_dir: PathBuf,
    out_dir: PathBuf,
    precision: OnnxPrecision,
    reference: bool,
}

/// The tolerance of the check: 1e-6 rad/s for `double`, 1e-5 relative to
/// `max(1, |act|)` for `float` (parameters and arithmetic rounded to f32).
fn tolerance(precision: OnnxPrecision, act: f64) -> f64 {
    match precision {
        OnnxPrecision::F64 => 1e-6,
        OnnxPrecision::F32 => 1e-5 * act.abs().max(1.0),
    }
}

fn parse_args() -> Result<Args, String> {
    let (mut paths, mut precision, mut reference) = (Vec::new(), OnnxPrecision::F64, false);
    for a in std::env::args().skip(1) {
        match a.as_str() {
            "--f32" => precision = OnnxPrecision::F32,
            "--reference" => reference = true,
            "--help" | "-h" => return Err(String::new()),
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => paths.push(PathBuf::from(s)),
        }
    }
    let mut paths = paths.into_iter();
    let run_dir = paths.next().ok_or("missing RUN_DIR")?;
    let out_dir = paths.next().unwrap_or_else(|| run_dir.join("onnx"));
    if paths.next().is_some() {
        return Err("more than two folders given".into());
    }
    Ok(Args {
        run_dir,
        out_dir,
        precision,
        reference,
    })
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("export_onnx: {e}");
            }
            eprintln!(
                "usage: cargo run --release --example export_onnx -- RUN_DIR [OUT_DIR] [--f32] [--reference]"
            );
            return ExitCode::from(2);
        }
    };
    match export_run(&args) {
        Ok(0) => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(e) => {
            eprintln!("export_onnx: {e}");
            ExitCode::from(2)
        }
    }
}

/// Exports every policy of the run; returns the number of failures.
fn export_run(args: &Args) -> Result<usize, String> {
    let dir = args.run_dir.join("policies");
    let entries = std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("no *.json policy in {}", dir.display()));
    }
    std::fs::create_dir_all(&args.out_dir)
        .map_err(|e| format!("{}: {e}", args.out_dir.display()))?;
    let (mut failures, mut worst) = (0, 0.0_f64);
    for file in &files {
        match export_file(file, args) {
            Ok(diff) => worst = worst.max(diff),
            Err(e) => {
                failures += 1;
                println!("FAILED {}: {e}", file.display());
            }
        }
    }
    println!(
        "{} of {} policies exported to {} ({}), largest |mean - act| {worst:.3e}",
        files.len() - failures,
        files.len(),
        args.out_dir.display(),
        match args.precision {
            OnnxPrecision::F64 => "double",
            OnnxPrecision::F32 => "float",
        },
    );
    Ok(failures)
}

/// Exports one policy file: reads its action dimension, then hands it to
/// [`export_policy`] with that dimension. Returns the check's largest
/// difference.
fn export_file(file: &Path, args: &Args) -> Result<f64, String> {
    let json = std::fs::read_to_string(file).map_err(|e| e.to_string())?;
    let header: serde_json::Value = serde_json::from_str(&json).map_err(|e| e.to_string())?;
    let action_dim = header.get("action_dim").and_then(serde_json::Value::as_u64);
    match action_dim {
        Some(1) => export_policy::<1>(file, &json, args),
        Some(2) => export_policy::<2>(file, &json, args),
        Some(3) => export_policy::<3>(file, &json, args),
        Some(4) => export_policy::<4>(file, &json, args),
        Some(6) => export_policy::<6>(file, &json, args),
        Some(8) => export_policy::<8>(file, &json, args),
        other => Err(format!(
            "action_dim {other:?} (this command exports 1, 2, 3, 4, 6 or 8)"
        )),
    }
}

/// Writes the model of the policy in `json`, checks it, prints what it
/// wrote and returns the largest `|mean − act|`.
fn export_policy<const NU: usize>(file: &Path, json: &str, args: &Args) -> Result<f64, String> {
    let policy = GaussianMlp::<NU>::from_json(json).map_err(|e| e.to_string())?;
    let stem = file.file_stem().unwrap_or_default().to_string_lossy();
    let out = args.out_dir.join(format!("{stem}.onnx"));
    let bytes = policy.to_onnx(args.precision);
    std::fs::write(&out, &bytes).map_err(|e| format!("{}: {e}", out.display()))?;
    let obs = check_observations(&policy);
    let (diff, means) = check(&out, &policy, &obs, args.precision)?;
    if args.reference {
        write_reference(&args.out_dir, &stem, &policy, &obs, &means, args.precision)?;
    }
    let config = policy.config();
    println!(
        "wrote {} ({} bytes): {} -> {:?} {:?} -> {NU}, max |mean - act| = {diff:.3e} on {} observations",
        out.display(),
        bytes.len(),
        policy.observation_dim(),
        config.hidden,
        config.activation,
        CHECK_OBSERVATIONS,
    );
    Ok(diff)
}

/// Seeded observations, uniform within two standard deviations of the
/// policy's input mean in every dimension, row after row.
fn check_observations<const NU: usize>(policy: &GaussianMlp<NU>) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let (mean, std) = (policy.input_mean(), policy.input_std());
    let mut obs = Vec::with_capacity(CHECK_OBSERVATIONS * mean.len());
    for _ in 0..CHECK_OBSERVATIONS {
        for (m, s) in mean.iter().zip(std) {
            obs.push(m + s * rng.random_range(-2.0..2.0));
        }
    }
    obs
}

/// Reads the file `out` back, runs it on `obs` and compares its means with
/// `act`'s. Returns the largest difference and `act`'s means.
fn check<const NU: usize>(
    out: &Path,
    policy: &GaussianMlp<NU>,
    obs: &[f64],
    precision: OnnxPrecision,
) -> Result<(f64, Vec<Vec<f64>>), String> {
    let d = policy.observation_dim();
    let model = OnnxModel::load(out).map_err(|e| e.to_string())?;
    let input = OnnxTensor {
        dims: vec![obs.len() / d, d],
        values: obs.to_vec(),
    };
    let outputs = model.run(&input).map_err(|e| e.to_string())?;
    let exported = &outputs[0].values;
    let (mut worst, mut means) = (0.0_f64, Vec::new());
    for (i, o) in obs.chunks_exact(d).enumerate() {
        let act = policy.act(o).map_err(|e| e.to_string())?.mean;
        for k in 0..NU {
            let diff = (exported[i * NU + k] - act[k]).abs();
            if diff > tolerance(precision, act[k]) {
                return Err(format!(
                    "observation {i}, control {k}: |mean - act| = {diff:e}"
                ));
            }
            worst = worst.max(diff);
        }
        means.push(act.iter().copied().collect());
    }
    Ok((worst, means))
}

/// Writes `OUT_DIR/<stem>.reference.json` for `tests/onnx_check.py`.
fn write_reference<const NU: usize>(
    out_dir: &Path,
    stem: &str,
    policy: &GaussianMlp<NU>,
    obs: &[f64],
    means: &[Vec<f64>],
    precision: OnnxPrecision,
) -> Result<(), String> {
    let d = policy.observation_dim();
    let c = policy.covariance();
    let cov: Vec<Vec<f64>> = (0..NU)
        .map(|i| (0..NU).map(|j| c[(i, j)]).collect())
        .collect();
    let reference = serde_json::json!({
        "model": format!("{stem}.onnx"),
        "element_type": match precision {
            OnnxPrecision::F64 => "double",
            OnnxPrecision::F32 => "float",
        },
        "observations": obs.chunks_exact(d).collect::<Vec<_>>(),
        "means": means,
        "covariance": cov,
    });
    let path = out_dir.join(format!("{stem}.reference.json"));
    std::fs::write(&path, reference.to_string()).map_err(|e| format!("{}: {e}", path.display()))
}
