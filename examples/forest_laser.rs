//! PLATO vs supervised, DAgger and coaching in the forest with the laser (paper Fig. 3d).
//!
//! ```text
//! cargo run --example forest_laser              # quick scale
//! cargo run --example forest_laser -- --paper   # the paper's protocol
//! cargo run --example forest_laser -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/forest_laser/` (or `results/forest_laser_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("forest_laser")
}
