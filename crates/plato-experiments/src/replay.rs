//! `--replay DIR`: an evaluation flight of a finished run's saved policy
//! re-flown and written as an MCAP recording for Foxglove (plato-quadrotor's
//! [`plato_quadrotor::replay`], see `docs/replay.md`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plato_policy::GaussianMlp;
use plato_quadrotor::replay::record_evaluation_flight;

use crate::claims::{StoredArm, load_arms};
use crate::config::Arm;
use crate::error::ExperimentError;
use crate::layout::{RESOLVED_FILE, file_stem, policy_path};
use crate::records::{read_run_folder, write_atomic_bytes};

/// Which flight of which run to replay, and where to write it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplayRequest {
    /// The run's output folder (with `resolved.json` or `experiment.toml`,
    /// and `policies/`).
    pub dir: PathBuf,
    /// The method's label, as in the run's records (e.g. `plato(lambda=100)`).
    pub method: String,
    /// The run's seed.
    pub seed: u64,
    /// The iteration whose policy flies (only the final one, `iterations −
    /// 1`, is saved by the runner).
    pub iteration: usize,
    /// The evaluation flight, in `0..evaluation.flights`.
    pub flight: usize,
    /// The MCAP file to write (default
    /// `DIR/replays/<label>-seed<S>-iteration<I>-flight<F>.mcap`).
    pub out: Option<PathBuf>,
}

/// What [`write_replay`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    /// The file written.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: usize,
    /// Control steps flown.
    pub steps: usize,
    /// Flight time until the failure or the cap, s.
    pub flight_time_s: f64,
    /// Distance flown along +x, m.
    pub distance_m: f64,
    /// Whether the flight ended in a failure.
    pub failed: bool,
    /// Obstacles in the recording.
    pub obstacles: usize,
    /// Messages per topic.
    pub messages: Vec<(String, u64)>,
    /// The flight time of this flight in the run's `records.jsonl`, s, if
    /// the record is there (the replay re-flies it: the two agree).
    pub recorded_flight_time_s: Option<f64>,
}

/// The run's arms as resolved when it ran (`resolved.json`), or, if that
/// file is absent, resolved again from `experiment.toml`.
fn resolved_arms(dir: &Path) -> Result<Vec<Arm>, ExperimentError> {
    let path = dir.join(RESOLVED_FILE);
    if !path.is_file() {
        return Ok(load_arms(dir)?.1);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| ExperimentError::io(&path, e))?;
    let stored: Vec<StoredArm> =
        serde_json::from_str(&text).map_err(|e| ExperimentError::Parse {
            source_name: path.display().to_string(),
            message: e.to_string(),
        })?;
    Ok(stored.into_iter().map(StoredArm::into_arm).collect())
}

/// Checks `request` against the arm: the iteration is the final one (the
/// only saved policy) and the flight exists.
fn check_request(request: &ReplayRequest, arm: &Arm) -> Result<(), ExperimentError> {
    let last = arm.trainer.iterations.saturating_sub(1);
    if request.iteration != last {
        return Err(ExperimentError::invalid(
            "--iteration",
            request.iteration,
            format!("{last}: the run saves the final policy of each method and seed only"),
        ));
    }
    let flights = arm.trainer.evaluation.flights;
    if request.flight >= flights {
        return Err(ExperimentError::invalid(
            "--flight",
            request.flight,
            format!("an evaluation flight in 0..{flights}"),
        ));
    }
    Ok(())
}

/// The flight time of the requested flight in the run's records, if there.
fn recorded_flight_time(request: &ReplayRequest) -> Option<f64> {
    let records = read_run_folder(&request.dir).ok()?.records;
    let r = records.iter().find(|r| {
        r.method == request.method && r.seed == request.seed && r.iteration == request.iteration
    })?;
    r.eval_flight_times_s.get(request.flight).copied()
}

/// The default output file of `request`.
fn default_out(request: &ReplayRequest) -> PathBuf {
    request.dir.join("replays").join(format!(
        "{}-seed{}-iteration{}-flight{}.mcap",
        file_stem(&request.method),
        request.seed,
        request.iteration,
        request.flight
    ))
}

/// Re-flies the requested evaluation flight with the saved policy and the
/// run's resolved configuration and writes the MCAP file (atomically).
///
/// # Errors
/// [`ExperimentError::Invalid`] for an unknown method, an iteration whose
/// policy is not saved or a flight out of range; [`ExperimentError::Io`]
/// for a missing or unreadable configuration or policy, or a file that
/// cannot be written; [`ExperimentError::Trainer`] if the flight cannot be
/// flown (e.g. the policy does not fit the configuration).
pub fn write_replay(request: &ReplayRequest) -> Result<ReplayReport, ExperimentError> {
    let arms = resolved_arms(&request.dir)?;
    let arm = arms
        .iter()
        .find(|a| a.label == request.method)
        .ok_or_else(|| {
            let labels: Vec<&str> = arms.iter().map(|a| a.label.as_str()).collect();
            ExperimentError::invalid(
                "--method",
                &request.method,
                format!("one of {}", labels.join(", ")),
            )
        })?;
    check_request(request, arm)?;
    let file = policy_path(&request.dir, &arm.label, request.seed);
    let policy = GaussianMlp::<4>::load(&file).map_err(|e| ExperimentError::io(&file, e))?;
    let run = request
        .dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned());
    let metadata = BTreeMap::from([
        ("method".to_string(), arm.label.clone()),
        ("run".to_string(), run.unwrap_or_default()),
    ]);
    let r = record_evaluation_flight(
        &policy,
        &arm.trainer,
        request.seed,
        request.iteration,
        request.flight,
        &metadata,
    )
    .map_err(|e| ExperimentError::Trainer {
        context: format!("replay of {} (seed {})", arm.label, request.seed),
        message: e.to_string(),
        source: Some(Box::new(e)),
    })?;
    let path = request.out.clone().unwrap_or_else(|| default_out(request));
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| ExperimentError::io(parent, e))?;
    }
    write_atomic_bytes(&path, &r.bytes)?;
    Ok(ReplayReport {
        path,
        bytes: r.bytes.len(),
        steps: r.steps,
        flight_time_s: r.flight_time_s,
        distance_m: r.distance_m,
        failed: r.failed,
        obstacles: r.obstacles,
        messages: r.messages,
        recorded_flight_time_s: recorded_flight_time(request),
    })
}

/// The whole `--replay DIR` command: [`write_replay`] and a summary of the
/// file. Exit code 0 on success, 2 for a wrong request, 1 for other errors.
pub fn run_replay_command(request: &ReplayRequest) -> ExitCode {
    match write_replay(request) {
        Ok(r) => {
            println!(
                "wrote {} ({} bytes): {} steps, {:.2} s, {:.1} m, {}; {} obstacles",
                r.path.display(),
                r.bytes,
                r.steps,
                r.flight_time_s,
                r.distance_m,
                if r.failed {
                    "ended in a failure"
                } else {
                    "reached the cap"
                },
                r.obstacles
            );
            if let Some(t) = r.recorded_flight_time_s {
                println!("the run's records: {t:.2} s for this flight");
            }
            for (topic, n) in &r.messages {
                println!("  {topic}: {n} messages");
            }
            ExitCode::SUCCESS
        }
        Err(e @ (ExperimentError::Invalid { .. } | ExperimentError::Usage(_))) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
