//! Canyon, then forest, then canyon in one reset-free training flight, camera (paper Fig. 3c).
//!
//! ```text
//! cargo run --example switching_camera              # quick scale
//! cargo run --example switching_camera -- --paper   # the paper's protocol
//! cargo run --example switching_camera -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/switching_camera/` (or `results/switching_camera_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("switching_camera")
}
