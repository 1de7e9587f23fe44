//! Shared helpers: tiny experiment files and scratch folders.

use std::path::PathBuf;

/// A valid tiny experiment file (forest, laser) with very short flights.
pub fn tiny_toml(methods: &str) -> String {
    format!(
        r#"
name = "tiny"
world = "forest"
sensor = "laser"
iterations = 2
flight_time_s = 1.5
seeds = [3, 4]

[evaluation]
flights = 2
max_flight_time_s = 1.0

[noise]
control_rad_s = 5.0
orientation = 0.01
linear_velocity_m_s = 0.05
angular_velocity_rad_s = 0.05
sensor = 0.05

{methods}

[trainer.training]
epochs = 3

[trainer.teacher]
horizon = 8
"#
    )
}

/// Methods used by the runner tests.
pub const TWO_METHODS: &str = r#"
[[methods]]
kind = "plato"
lambda = 1.0

[[methods]]
kind = "dagger"
schedule = "one_zero"
"#;

/// A fresh scratch folder under the target dir's tmp (removed first).
pub fn scratch(name: &str) -> PathBuf {
    let base = std::env::var_os("CARGO_TARGET_TMPDIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    let dir = base.join(format!("plato-experiments-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}
