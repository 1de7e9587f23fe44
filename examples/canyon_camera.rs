//! PLATO vs supervised, DAgger and coaching in the winding canyon with the camera (paper Fig. 3b).
//!
//! ```text
//! cargo run --example canyon_camera              # quick scale
//! cargo run --example canyon_camera -- --paper   # the paper's protocol
//! cargo run --example canyon_camera -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/canyon_camera/` (or `results/canyon_camera_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("canyon_camera")
}
