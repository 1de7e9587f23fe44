//! # plato-experiments
//!
//! Experiments a researcher can run with the PLATO workspace: experiment
//! files in TOML, a preset for every experiment of the paper (Kahn et al.,
//! ICRA 2017, Section VI) at two scales, a parallel and resumable runner of
//! (method, seed) sweeps, summary tables with Student-t intervals, and SVG
//! plots like the paper's panels.
//!
//! Scope: orchestration only. Training and evaluation are
//! [`plato_quadrotor::Trainer`]'s; worlds and pictures are `plato-world`'s. Not
//! in scope: new algorithms, plotting backends other than SVG, a general
//! command-line parser ([`CliArgs`] parses the handful of flags the
//! examples take).
//!
//! ## Example
//!
//! ```
//! use plato_experiments::{Experiment, Scale, load_preset};
//!
//! // Every paper experiment is a preset, at quick or paper scale.
//! let paper = load_preset("forest_camera", Scale::Paper).unwrap();
//! assert_eq!(paper.seeds.len(), 10);
//! // PLATO (the paper's fixed lambda), supervised, DAgger x4, coaching x4 and
//! // PLATO with the trust-region lambda, the project's default.
//! assert_eq!(paper.arms.len(), 11);
//!
//! // Or write your own file; mistakes are reported with the field's path.
//! let text = r#"
//!     name = "my_forest"
//!     world = "forest"
//!     sensor = "laser"
//!     iterations = 3
//!     flight_time_s = 30.0
//!     seeds = { count = 2 }
//!     [evaluation]
//!     flights = 5
//!     max_flight_time_s = 30.0
//!     [noise]
//!     control_rad_s = 5.0
//!     orientation = 0.01
//!     linear_velocity_m_s = 0.05
//!     angular_velocity_rad_s = 0.05
//!     sensor = 0.05
//!     [[methods]]
//!     kind = "plato"
//!     lambda = -1.0
//! "#;
//! let err = Experiment::from_toml_str(text, "my_forest.toml").unwrap_err();
//! assert!(err.to_string().contains("methods[0].lambda"));
//! let fixed = Experiment::from_toml_str(&text.replace("-1.0", "1.0"), "my_forest.toml").unwrap();
//! assert_eq!(fixed.job_count(), 2);
//! // plato_experiments::run(&fixed, &Default::default()) would train and
//! // write results/my_forest/records.jsonl; see examples/forest_camera.rs.
//! ```
//!
//! ## The experiment file (TOML)
//!
//! Unknown keys and missing required fields are errors (the message names
//! the key and its line); values are range-checked and errors name the field
//! by its path (`methods[2].lambda`, `evaluation.flights`, …) and say what
//! is allowed.
//!
//! ```toml
//! name = "forest_camera"              # required, 1-100 characters
//! description = "free text"           # optional
//! output = "results/forest_camera"    # optional, default results/<name>
//! world = "forest"                    # required: forest | canyon | switching
//! sensor = "camera"                   # required: laser (30 beams) | camera (5 x 20)
//! observation = "sensor"              # optional: sensor (default) | full_state
//! commands = false                    # optional: user velocity commands as input
//! iterations = 4                      # required, 1..=10000
//! flight_time_s = 20.0                # required, training flight per iteration, (0, 1e6] s
//! seeds = { count = 2, base = 0 }     # required: { count, base = 0 } or a list [0, 1, 2]
//!
//! [local_map]                         # optional, full-state observation only
//! cells = 7                           #   plato-algos LocalMapConfig
//! spacing_m = 1.0
//! clip_m = 3.0
//!
//! [evaluation]                        # required
//! flights = 6                         #   per policy, 1..=10000
//! max_flight_time_s = 20.0            #   cap per flight, (0, 1e5] s
//!
//! [noise]                             # required: Gaussian standard deviations
//! control_rad_s = 5.0                 #   on each motor speed, [0, 1000] rad/s
//! orientation = 0.01                  #   on each quaternion component, [0, 100]
//! linear_velocity_m_s = 0.05          #   [0, 100] m/s
//! angular_velocity_rad_s = 0.05       #   [0, 100] rad/s
//! sensor = 0.01                       #   laser range (m) or camera intensity, [0, 100]
//!
//! [[methods]]                         # required, 1 to 64 entries
//! kind = "plato"                      #   supervised | dagger | coaching | plato | mpc_gps
//! lambda = 1.0                        #   plato, coaching, mpc_gps: KL weight in [0, 1e9]
//!
//! [[methods]]
//! kind = "dagger"
//! schedule = "one_zero"               #   dagger, coaching: linear_full | linear_half |
//!                                     #   linear_quarter | one_zero
//! [[methods]]
//! kind = "mpc_gps"
//! lambda = 1.0
//! conditions = 4                      #   mpc_gps: start conditions, 1..=64
//! observation = "full_state"          #   optional per method: overrides `observation`
//! label = "gps, full state"           #   optional name in records and plots
//!
//! [trainer.teacher]                   # optional overrides of any plato-algos
//! horizon = 20                        # TrainerConfig field, in its serde layout
//! [trainer.training]                  # (keys must exist; iterations, flight time,
//! epochs = 30                         # evaluation flights/cap, noise and observation
//! [trainer.world.Forest]              # are set above and cannot be overridden)
//! mean_spacing = 2.5
//! ```
//!
//! Labels default to [`plato_algos::Method::name`] (`plato(lambda=1)`,
//! `dagger(one_zero)`, `coaching(linear_half,lambda=1)`, `supervised`,
//! `mpc_gps(lambda=1,conditions=4)`), with `[full_state]` appended when a
//! method overrides the observation to the full state. How a file becomes
//! trainer configurations is documented at
//! [`ExperimentConfig::trainer_config`].
//!
//! ## Running and outputs
//!
//! [`run`] trains every (method, seed) job in parallel (rayon) and writes,
//! in the output folder: `records.jsonl` and `records.csv` (one
//! [`plato_algos::IterationRecord`] per method, seed and iteration, appended
//! and flushed as produced, canonical order once complete), `config_hash.txt`,
//! `experiment.toml`, `resolved.json` and `policies/`. [`write_report`] adds
//! `summary.md`, `mttf.svg`, `crashes.svg` and `flight.svg`; [`write_claims`] tests
//! the paper's claims on a finished folder and writes `claims.md` (see
//! [`check_claims`]). See [`run_with`] for determinism, resume and lock
//! semantics, [`Shard`] and [`merge`] for cluster sweeps split over machines
//! and merged (and `docs/cluster.md`), [`Summary`] and
//! [`plato_algos::mean_interval`] for the intervals (and the wall-clock
//! totals per phase), [`PRESETS`] for each paper experiment's parameters.
//!
//! Every public item is re-exported here, at the crate root (the modules
//! are private): `plato_experiments::Shard`, `plato_experiments::merge`, ….
#![warn(missing_docs)]

mod claims;
mod cli;
mod config;
mod diagnostics_table;
mod error;
mod executor;
mod flight;
mod lambda_rule;
mod layout;
mod lock;
mod merge;
mod plots;
mod presets;
mod progress;
mod records;
mod replay;
mod report;
mod run_report;
mod runner;
mod shard;
mod summary;
mod survival;

pub use claims::{
    Accept, CENSORED_SHARE, CLAIMS_FILE, ClaimOptions, ClaimResult, ClaimsReport, Comparison,
    NON_INFERIORITY_MARGIN, Quantity, Sense, Verdict, check_claims, check_claims_with, check_dir,
    check_dir_with, claim_verdict, claims_file_name, compare, comparison_table, load_arms,
    markdown_table, one_sample, run_claims_command, write_claims, write_claims_with,
};
pub use cli::{CliArgs, USAGE, run_and_report, run_preset, run_preset_example};
pub use config::{
    Arm, EvaluationSpec, Experiment, ExperimentConfig, MAX_ECHO_CHARS, MAX_LAMBDA, MAX_METHODS,
    MAX_SEEDS, MethodSpec, NoiseSpec, ObservationChoice, SeedSpec, SensorKind, WorldKind,
};
pub use diagnostics_table::diagnostics_markdown;
pub use error::ExperimentError;
pub use executor::{Job, JobExecutor, RecordSink, TrainerExecutor, iteration_work_steps};
pub use flight::{FlightTrace, flight_svg, fly, write_flight_picture};
pub use lambda_rule::{
    DEFAULT_TOLERANCE, LambdaChoice, LambdaRow, choose_lambda, lambda_rule_dir,
    run_lambda_rule_command,
};
pub use layout::{
    CONFIG_FILE, HASH_FILE, LOCK_FILE, POLICY_DIR, RESOLVED_FILE, canonical_jobs, file_stem,
    policy_path, sort_canonical,
};
pub use merge::merge;
pub use plots::{
    CRASHES_SVG, MTTF_SVG, Metric, PANELS_SVG, panel_groups, panels_svg, plot_svg, write_plots,
};
pub use presets::{PRESETS, Preset, Scale, load_preset, preset};
pub use records::{
    CSV_FILE, JSONL_FILE, ReadRecords, RecordFiles, RecordKey, RecordWriter, csv_header, csv_line,
    json_line, non_finite_text, parse_json_line, read_jsonl, read_run_folder, write_atomic,
    write_records,
};
pub use replay::{ReplayReport, ReplayRequest, run_replay_command, write_replay};
pub use report::{
    FLIGHT_SVG, LEVEL, Report, SUMMARY_FILE, rewrite_report, run_report_command, write_report,
};
pub use run_report::RunReport;
pub use runner::{RunOptions, run, run_with, same_result};
pub use shard::{MAX_SHARDS, Shard, shards_in};
pub use summary::{Summary, SummaryRow, WallRow};
pub use survival::{SURVIVAL_SVG, final_flight_times, survival_at, survival_svg};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
