//! Sensitivity of PLATO to the KL weight lambda, forest, camera (paper Fig. 4).
//!
//! ```text
//! cargo run --example lambda_sensitivity              # quick scale
//! cargo run --example lambda_sensitivity -- --paper   # the paper's protocol
//! cargo run --example lambda_sensitivity -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/lambda_sensitivity/` (or `results/lambda_sensitivity_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("lambda_sensitivity")
}
