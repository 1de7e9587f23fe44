//! Policies with user velocity commands as an extra input, forest, laser (paper Fig. 3f).
//!
//! ```text
//! cargo run --example forest_laser_commands              # quick scale
//! cargo run --example forest_laser_commands -- --paper   # the paper's protocol
//! cargo run --example forest_laser_commands -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/forest_laser_commands/` (or `results/forest_laser_commands_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("forest_laser_commands")
}
