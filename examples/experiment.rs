//! Runs any experiment: an experiment file of your own or a preset.
//!
//! ```text
//! cargo run --example experiment -- --config my_experiment.toml
//! cargo run --example experiment -- --preset forest_laser --paper --resume
//! cargo run --example experiment -- --claims results/forest_laser   # check the paper's claims
//! cargo run --example experiment -- --lambda-rule results/tune_lambda_scan   # the paper's λ rule
//! cargo run --example experiment -- --report results/forest_laser   # tables and plots again
//! cargo run --example experiment -- --replay results/forest_laser --method 'plato(lambda=10)' \
//!     --seed 0 --iteration 9 --out flight.mcap   # a flight as MCAP for Foxglove
//! ```
//!
//! Also `--out DIR`, `--seeds N`, `--serial`, `--help` (see
//! `plato::experiments::USAGE`). The schema of experiment files is in
//! the `plato-experiments` crate documentation; the presets' files are in
//! `crates/plato-experiments/presets/`.

use std::process::ExitCode;

use plato::experiments::{CliArgs, USAGE, run_and_report};
use plato::experiments::{Experiment, ExperimentError, load_preset};

fn main() -> ExitCode {
    let args = match CliArgs::from_env() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if args.help {
        println!("experiment: run an experiment file or a preset\n{USAGE}");
        return ExitCode::SUCCESS;
    }
    if let Some(dir) = &args.claims {
        return plato::experiments::run_claims_command(dir, args.primary.as_deref());
    }
    if let Some(dir) = &args.lambda_rule {
        return plato::experiments::run_lambda_rule_command(dir);
    }
    if let Some(dir) = &args.report {
        return plato::experiments::run_report_command(dir);
    }
    if let Ok(Some(request)) = args.replay_request() {
        return plato::experiments::run_replay_command(&request);
    }
    let (experiment, what) = match (&args.config, &args.preset) {
        (Some(path), None) => (Experiment::from_file(path), path.display().to_string()),
        (None, Some(name)) => (
            load_preset(name, args.scale()),
            format!("preset, {} scale", args.scale().name()),
        ),
        _ => {
            eprintln!("give exactly one of --config FILE or --preset NAME\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let result = experiment
        .and_then(|e| args.apply(e))
        .and_then(|e| run_and_report(&e, &what, &args));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(
            e @ (ExperimentError::Parse { .. }
            | ExperimentError::Invalid { .. }
            | ExperimentError::Missing { .. }
            | ExperimentError::UnknownKey { .. }
            | ExperimentError::UnknownPreset { .. }
            | ExperimentError::Trainer { .. }),
        ) => {
            eprintln!("error in the experiment: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
