//! PLATO vs supervised, DAgger and coaching in the winding canyon with the laser (paper Fig. 3a).
//!
//! ```text
//! cargo run --example canyon_laser              # quick scale
//! cargo run --example canyon_laser -- --paper   # the paper's protocol
//! cargo run --example canyon_laser -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/canyon_laser/` (or `results/canyon_laser_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("canyon_laser")
}
