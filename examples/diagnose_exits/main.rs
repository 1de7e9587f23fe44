//! Diagnoses the training failures (crashes and flight-envelope exits) of
//! the PLATO arms of an experiment file: trains every (method, seed) job
//! exactly as the experiment runner does (the arm's resolved
//! `TrainerConfig`, `Trainer::run_iteration` once per iteration) with a
//! `StepObserver` that records, for each failure, which bound was crossed
//! and how the vehicle got there.
//!
//! ```text
//! cargo run --release --features diagnose --example diagnose_exits -- \
//!     --config docs/experiments/strict/exits/forest_laser_tuning.toml \
//!     --out docs/experiments/strict/exits/forest_laser [--seeds N] [--arms plato]
//! ```
//!
//! `--arms S` keeps the arms whose label contains `S` (default: every arm);
//! `--seeds N` the first `N` seeds of the file. Writes `<out>/failures.csv`
//! (one row per failure), `<out>/iterations.csv` (one row per job and
//! iteration, with the library's own failure counts to cross-check the
//! classification) and `<out>/summary.md` (also printed).
//!
//! Measured per failure: the failing state (the state after the failing
//! step, recomputed with the task's dynamics from the state and control the
//! observer saw) and the state `LOOKBACK` steps before, the track's y at
//! that x, the bound crossed (the library's own `Task::failure` on a copy of
//! the run's world, then which envelope bound), who was executed, and the
//! teacher's pull towards the learner. The per-step `λ` of the trust-region
//! arm is not reachable from a `StepObserver` (`StepInfo` has no weight or
//! covariance); the iteration's mean `λ` and mean KL come from its
//! `IterationRecord`, and the per-step proxy is the pull fraction
//! `f = (μ_λ − μ*)·(μ_θ − μ*) / |μ_θ − μ*|²` (0: the teacher acts as the
//! expert, 1: as the learner).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use nalgebra::SVector;
use plato::algos::{ActionSource, Failure, IterationRecord, StepInfo, StepObserver, Task};
use plato::dynamics::Dynamics;
use plato::experiments::{Arm, Experiment, write_atomic};
use plato::quadrotor::{FlightEnvelope, QuadrotorTask, Trainer};
use rayon::prelude::*;

mod report;

use report::{failures_csv, iterations_csv, summary};

/// Steps looked back from a failure (0.9 s at the paper's 30 ms).
const LOOKBACK: usize = 30;
/// Half the lateral envelope: beyond it the vehicle counts as "far out".
const FAR_LATERAL_M: f64 = 6.0;
/// Height above which the vehicle counts as "high" (target 1.2 m, bound 4 m).
const HIGH_M: f64 = 2.5;

/// Height bands (m) of the per-band statistics; the last reaches the
/// default envelope (4 m).
const BANDS: [(f64, f64); 4] = [(0.0, 1.5), (1.5, 2.5), (2.5, 3.5), (3.5, 4.0)];

type State = SVector<f64, 13>;
type Control = SVector<f64, 4>;

/// The bound a failure crossed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Collision or non-finite state.
    Crash,
    /// Above `max_height_m`.
    Height,
    /// Beyond `max_lateral_m` from the track.
    Lateral,
    /// Both envelope bounds at once.
    HeightAndLateral,
    /// The copy of the world saw no failure (a classification mismatch).
    Unmatched,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Crash => "crash",
            Kind::Height => "height",
            Kind::Lateral => "lateral",
            Kind::HeightAndLateral => "height+lateral",
            Kind::Unmatched => "unmatched",
        }
    }

    fn is_exit(self) -> bool {
        matches!(self, Kind::Height | Kind::Lateral | Kind::HeightAndLateral)
    }
}

/// One observed step, kept for the look-back.
#[derive(Debug, Clone, Copy)]
struct Snap {
    /// Global step index of the job (over iterations).
    t: usize,
    x: State,
    u: Control,
    executed: ActionSource,
    /// Pull fraction of the teacher towards the learner.
    pull: Option<f64>,
    /// `|μ_θ − μ*|`, rad/s.
    gap: Option<f64>,
    /// Collective (sum of motor speeds) of the executed mean minus the
    /// expert's, rad/s (positive: more thrust than the expert wants).
    collective: Option<f64>,
    /// Collective of the learner's mean minus the expert's, rad/s.
    learner_collective: Option<f64>,
    /// Lateral offset from the track, m.
    dy: f64,
}

/// Position and velocity of one state, relative to the track laterally.
#[derive(Debug, Clone, Copy, Default)]
struct Point {
    x: f64,
    dy: f64,
    z: f64,
    vx: f64,
    vy: f64,
    vz: f64,
}

impl Point {
    fn of(x: &State, track_y: f64) -> Self {
        Point {
            x: x[0],
            dy: x[1] - track_y,
            z: x[2],
            vx: x[7],
            vy: x[8],
            vz: x[9],
        }
    }
}

/// One training failure.
#[derive(Debug, Clone)]
struct FailureRow {
    arm: String,
    seed: u64,
    iteration: usize,
    step: usize,
    since_respawn: usize,
    /// Steps since the vehicle was last inside `|dy| < FAR_LATERAL_M`,
    /// `z < HIGH_M`.
    outside_band: usize,
    kind: Kind,
    executed: ActionSource,
    track_y: f64,
    at: Point,
    before: Point,
    lag: usize,
    pull_at: Option<f64>,
    pull_window: Option<f64>,
    gap_window: Option<f64>,
    collective_window: Option<f64>,
    command: Option<[f64; 2]>,
    mean_lambda: f64,
    mean_kl: f64,
}

/// Per-iteration step statistics.
#[derive(Debug, Clone, Copy, Default)]
struct IterStats {
    steps: usize,
    pull_sum: f64,
    pull_n: usize,
    pull_high: usize,
    far_lateral: usize,
    high: usize,
    abs_dy_sum: f64,
    bands: [Band; BANDS.len()],
}

/// Step statistics of one height band.
#[derive(Debug, Clone, Copy, Default)]
struct Band {
    steps: usize,
    pull_sum: f64,
    pull_n: usize,
    collective_n: usize,
    executed_sum: f64,
    learner_sum: f64,
}

/// One (job, iteration) row.
#[derive(Debug, Clone)]
struct IterRow {
    arm: String,
    seed: u64,
    iteration: usize,
    record: IterationRecord,
    stats: IterStats,
    crashes: usize,
    exits: usize,
    unmatched: usize,
}

/// The observer: a copy of the run's task (same world) for the track and
/// the failure test, the look-back ring and the counters.
struct Recorder {
    copy: QuadrotorTask,
    envelope: FlightEnvelope,
    commands: bool,
    arm: String,
    seed: u64,
    t: usize,
    since_respawn: usize,
    outside_band: usize,
    ring: VecDeque<Snap>,
    stats: IterStats,
    rows: Vec<FailureRow>,
}

/// `f = (μ_λ − μ*)·(μ_θ − μ*) / |μ_θ − μ*|²` and `|μ_θ − μ*|`.
fn pull_of(info: &StepInfo<'_, 13, 4>) -> (Option<f64>, Option<f64>) {
    match (info.learner_mean, info.expert_mean, info.adaptive_mean) {
        (Some(l), Some(e), Some(a)) => {
            let d = l - e;
            let n2 = d.norm_squared();
            let pull = (n2 > 1e-18).then(|| (a - e).dot(&d) / n2);
            (pull, Some(n2.sqrt()))
        }
        (Some(l), Some(e), None) => (None, Some((l - e).norm())),
        _ => (None, None),
    }
}

fn mean_of(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

impl Recorder {
    fn new(arm: &Arm, seed: u64) -> Result<Self, String> {
        let copy = QuadrotorTask::new(arm.trainer.clone(), seed).map_err(|e| e.to_string())?;
        Ok(Recorder {
            copy,
            envelope: arm.trainer.envelope,
            commands: arm.trainer.commands.is_some(),
            arm: arm.label.clone(),
            seed,
            t: 0,
            since_respawn: 0,
            outside_band: 0,
            ring: VecDeque::with_capacity(LOOKBACK + 2),
            stats: IterStats::default(),
            rows: Vec::new(),
        })
    }

    fn track_y(&self, x: f64) -> f64 {
        self.copy.scene().track_point(x).y
    }

    fn snap(&self, info: &StepInfo<'_, 13, 4>) -> Snap {
        let (pull, gap) = pull_of(info);
        let executed_mean = match info.executed {
            ActionSource::Expert => info.expert_mean,
            ActionSource::Adaptive => info.adaptive_mean,
            ActionSource::Learner => info.learner_mean,
        };
        let minus_expert = |m: Option<&Control>| match (m, info.expert_mean) {
            (Some(m), Some(e)) => Some(m.sum() - e.sum()),
            _ => None,
        };
        let collective = minus_expert(executed_mean);
        let learner_collective = minus_expert(info.learner_mean);
        Snap {
            t: self.t,
            x: *info.state,
            u: *info.control,
            executed: info.executed,
            pull,
            gap,
            collective,
            learner_collective,
            dy: info.state[1] - self.track_y(info.state[0]),
        }
    }

    fn count(&mut self, s: &Snap) {
        let st = &mut self.stats;
        st.steps += 1;
        if let Some(p) = s.pull {
            st.pull_sum += p;
            st.pull_n += 1;
            st.pull_high += usize::from(p > 0.9);
        }
        let far = s.dy.abs() > FAR_LATERAL_M;
        let high = s.x[2] > HIGH_M;
        st.far_lateral += usize::from(far);
        st.high += usize::from(high);
        st.abs_dy_sum += s.dy.abs();
        let z = s.x[2];
        if let Some(b) = BANDS.iter().position(|(_, hi)| z < *hi) {
            let band = &mut st.bands[b];
            band.steps += 1;
            if let Some(p) = s.pull {
                band.pull_sum += p;
                band.pull_n += 1;
            }
            if let (Some(c), Some(l)) = (s.collective, s.learner_collective) {
                band.collective_n += 1;
                band.executed_sum += c;
                band.learner_sum += l;
            }
        }
        self.outside_band = if far || high {
            self.outside_band + 1
        } else {
            0
        };
    }

    /// The bound the step from `s` crossed: the library's failure test on
    /// the copy of the world (streamed to the step's start, as the trainer
    /// does), then the envelope bound.
    fn classify(&mut self, s: &Snap) -> (Kind, State) {
        let x_next = self.copy.dynamics().step(&s.x, &s.u);
        self.copy.prepare(&s.x);
        let kind = match self.copy.failure(&x_next) {
            None => Kind::Unmatched,
            Some(Failure::Crash) => Kind::Crash,
            Some(Failure::LeftEnvelope) => {
                let high = x_next[2] > self.envelope.max_height_m;
                let dy = x_next[1] - self.track_y(x_next[0]);
                match (high, dy.abs() > self.envelope.max_lateral_m) {
                    (true, true) => Kind::HeightAndLateral,
                    (true, false) => Kind::Height,
                    _ => Kind::Lateral,
                }
            }
        };
        (kind, x_next)
    }

    fn failure_row(&mut self, info: &StepInfo<'_, 13, 4>, s: &Snap, command: Option<[f64; 2]>) {
        let (kind, x_next) = self.classify(s);
        let track_y = self.track_y(x_next[0]);
        let first = self.ring.front().copied().unwrap_or(*s);
        let first_track = self.track_y(first.x[0]);
        let ring = &self.ring;
        self.rows.push(FailureRow {
            arm: self.arm.clone(),
            seed: self.seed,
            iteration: info.iteration,
            step: info.step,
            since_respawn: self.since_respawn,
            outside_band: self.outside_band,
            kind,
            executed: s.executed,
            track_y,
            at: Point::of(&x_next, track_y),
            before: Point::of(&first.x, first_track),
            lag: s.t - first.t + 1,
            pull_at: s.pull,
            pull_window: mean_of(ring.iter().filter_map(|r| r.pull)),
            gap_window: mean_of(ring.iter().filter_map(|r| r.gap)),
            collective_window: mean_of(ring.iter().filter_map(|r| r.collective)),
            command,
            mean_lambda: f64::NAN,
            mean_kl: f64::NAN,
        });
    }
}

impl StepObserver<13, 4> for Recorder {
    fn on_step(&mut self, info: &StepInfo<'_, 13, 4>) {
        let s = self.snap(info);
        self.count(&s);
        if self.ring.len() > LOOKBACK {
            self.ring.pop_front();
        }
        self.ring.push_back(s);
        self.since_respawn += 1;
        if info.crashed {
            let n = info.observation.len();
            let command = (self.commands && n >= 2)
                .then(|| [info.observation[n - 2], info.observation[n - 1]]);
            self.failure_row(info, &s, command);
            self.ring.clear();
            self.since_respawn = 0;
            self.outside_band = 0;
        }
        self.t += 1;
    }
}

/// Trains one job as `TrainerExecutor` does, observed.
fn run_job(arm: &Arm, seed: u64, iterations: usize) -> Result<JobOut, String> {
    let fail = |e: plato::algos::AlgoError| format!("{} seed {seed}: {e}", arm.label);
    let mut trainer = Trainer::new(arm.trainer.clone(), arm.method, seed).map_err(fail)?;
    let mut rec = Recorder::new(arm, seed)?;
    let mut out = JobOut::default();
    for i in 0..iterations {
        let first_row = rec.rows.len();
        let mut r = trainer.run_iteration(&mut rec).map_err(fail)?;
        r.method = arm.label.clone();
        let rows = &mut rec.rows[first_row..];
        for row in rows.iter_mut() {
            row.mean_lambda = r.mean_lambda;
            row.mean_kl = r.mean_teacher_kl;
        }
        let n = |k: fn(Kind) -> bool| rows.iter().filter(|r| k(r.kind)).count();
        out.iterations.push(IterRow {
            arm: arm.label.clone(),
            seed,
            iteration: i,
            crashes: n(|k| k == Kind::Crash),
            exits: n(Kind::is_exit),
            unmatched: n(|k| k == Kind::Unmatched),
            record: r,
            stats: std::mem::take(&mut rec.stats),
        });
    }
    out.failures = rec.rows;
    Ok(out)
}

#[derive(Debug, Default)]
struct JobOut {
    failures: Vec<FailureRow>,
    iterations: Vec<IterRow>,
}

struct Args {
    config: PathBuf,
    out: PathBuf,
    seeds: Option<usize>,
    arms: Option<String>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = std::env::args().skip(1);
    let (mut config, mut out, mut seeds, mut arms) = (None, None, None, None);
    while let Some(k) = a.next() {
        let mut v = || a.next().ok_or(format!("{k} needs a value"));
        match k.as_str() {
            "--config" => config = Some(PathBuf::from(v()?)),
            "--out" => out = Some(PathBuf::from(v()?)),
            "--seeds" => seeds = Some(v()?.parse().map_err(|e| format!("--seeds: {e}"))?),
            "--arms" => arms = Some(v()?),
            _ => return Err(format!("unknown argument {k}")),
        }
    }
    Ok(Args {
        config: config.ok_or("--config FILE is required")?,
        out: out.ok_or("--out DIR is required")?,
        seeds,
        arms,
    })
}

/// Writes `dir/name` atomically (a kill leaves the old file or the new one).
fn write(dir: &Path, name: &str, text: &str) -> Result<(), String> {
    write_atomic(&dir.join(name), text).map_err(|e| e.to_string())
}

fn run(args: &Args) -> Result<(), String> {
    let e = Experiment::from_file(&args.config).map_err(|e| e.to_string())?;
    let arms: Vec<&Arm> = e
        .arms
        .iter()
        .filter(|a| {
            args.arms
                .as_ref()
                .is_none_or(|s| a.label.contains(s.as_str()))
        })
        .collect();
    let seeds: Vec<u64> = e
        .seeds
        .iter()
        .take(args.seeds.unwrap_or(usize::MAX))
        .copied()
        .collect();
    let jobs: Vec<(&Arm, u64)> = arms
        .iter()
        .flat_map(|a| seeds.iter().map(move |s| (*a, *s)))
        .collect();
    eprintln!(
        "{} jobs ({} arms x {} seeds)",
        jobs.len(),
        arms.len(),
        seeds.len()
    );
    let started = std::time::Instant::now();
    let outs: Vec<JobOut> = jobs
        .par_iter()
        .map(|(a, s)| {
            let out = run_job(a, *s, e.iterations());
            eprintln!(
                "done {} seed {s} at {:.0} s",
                a.label,
                started.elapsed().as_secs_f64()
            );
            out
        })
        .collect::<Result<_, _>>()?;
    let (mut failures, mut iterations) = (Vec::new(), Vec::new());
    for out in outs {
        failures.extend(out.failures);
        iterations.extend(out.iterations);
    }
    std::fs::create_dir_all(&args.out).map_err(|e| e.to_string())?;
    write(&args.out, "failures.csv", &failures_csv(&failures))?;
    write(&args.out, "iterations.csv", &iterations_csv(&iterations))?;
    let labels: Vec<String> = arms.iter().map(|a| a.label.clone()).collect();
    let text = summary(&e, &labels, &failures, &iterations);
    write(&args.out, "summary.md", &text)?;
    println!("{text}");
    eprintln!("wall time {:.0} s", started.elapsed().as_secs_f64());
    Ok(())
}

fn main() -> ExitCode {
    match parse_args().and_then(|a| run(&a)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "diagnose_exits: {e}\nusage: diagnose_exits --config FILE --out DIR [--seeds N] [--arms S]"
            );
            ExitCode::FAILURE
        }
    }
}
