//! PLATO vs MPC-GPS on an episodic forest with deterministic resets, laser (paper Fig. 5b).
//!
//! ```text
//! cargo run --example mpc_gps_forest              # quick scale
//! cargo run --example mpc_gps_forest -- --paper   # the paper's protocol
//! cargo run --example mpc_gps_forest -- --resume  # continue an interrupted run
//! ```
//!
//! Options: `--out DIR`, `--seeds N`, `--serial`, `--help`. Writes records,
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg` into
//! `results/mpc_gps_forest/` (or `results/mpc_gps_forest_paper/`).

fn main() -> std::process::ExitCode {
    plato::experiments::run_preset_example("mpc_gps_forest")
}
