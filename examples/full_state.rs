//! Observation (laser) policy vs full-state policy with an oracle local distance map (paper Fig. 5a).
//!
//! ```text
//! cargo run --example full_state              # quick scale
//! cargo run --example full_state -- --paper   # the paper's protocol
//! cargo run --example full_state -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/full_state_vs_observation/` (or `results/full_state_vs_observation_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("full_state_vs_observation")
}
