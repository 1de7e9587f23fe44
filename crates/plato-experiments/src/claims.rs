//! The checker of the paper's claims (Kahn et al., ICRA 2017, Section VI)
//! against a run's records: conventions, verdicts and the claims are
//! documented on [`check_claims`].

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plato_algos::{IterationRecord, Method};
use plato_quadrotor::TrainerConfig;
use serde::Deserialize;

use crate::config::{Arm, Experiment};
use crate::error::ExperimentError;
use crate::layout::{CONFIG_FILE, RESOLVED_FILE};
use crate::records::{read_run_folder, write_atomic};
use plato_algos::Interval;

mod checks;
mod context;
mod data;
mod performance;
mod render;
mod roles;
mod safety;
mod verdict;

pub use render::{comparison_table, markdown_table};
pub use verdict::{
    Accept, CENSORED_SHARE, Comparison, NON_INFERIORITY_MARGIN, Sense, claim_verdict, compare,
    one_sample,
};

/// File name of the claims table written by [`write_claims`].
pub const CLAIMS_FILE: &str = "claims.md";

/// Whether a claim holds on one subject (see [`check_claims`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// The records support the claim at the 95 % level.
    Pass,
    /// The records contradict the claim (for a comparison: WORSE, or LEVEL
    /// where only BETTER is accepted).
    Fail,
    /// The interval cannot tell (an INCONCLUSIVE comparison, an interval
    /// reaching the threshold, a LEVEL on censored MTTFs).
    Inconclusive,
    /// The records cannot decide (an arm, iteration or seed is missing);
    /// the evidence says why.
    NotApplicable,
}

impl Verdict {
    /// `PASS`, `FAIL`, `INCONCLUSIVE` or `N/A`.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::Inconclusive => "INCONCLUSIVE",
            Verdict::NotApplicable => "N/A",
        }
    }

    /// The four verdicts, in tally order.
    pub const ALL: [Verdict; 4] = [
        Verdict::Pass,
        Verdict::Fail,
        Verdict::Inconclusive,
        Verdict::NotApplicable,
    ];
}

/// How the claims are checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimOptions {
    /// Label of the PLATO arm the claims are about; `None` for the default
    /// rule (the first PLATO arm with `λ > 0` observing the sensor). A
    /// label that names no PLATO arm makes the PLATO claims N/A.
    pub primary: Option<String>,
    /// Non-inferiority margin as a fraction of the reference arm's seed
    /// mean ([`NON_INFERIORITY_MARGIN`] by default). A negative or
    /// non-finite value counts as 0 (LEVEL is then impossible).
    pub margin: f64,
}

impl Default for ClaimOptions {
    fn default() -> Self {
        ClaimOptions {
            primary: None,
            margin: NON_INFERIORITY_MARGIN,
        }
    }
}

impl ClaimOptions {
    /// The default options with `label` as the PLATO arm.
    pub fn with_primary(label: impl Into<String>) -> Self {
        ClaimOptions {
            primary: Some(label.into()),
            ..ClaimOptions::default()
        }
    }

    /// The margin fraction actually used (0 for a negative or non-finite
    /// one).
    pub fn margin_fraction(&self) -> f64 {
        if self.margin.is_finite() && self.margin > 0.0 {
            self.margin
        } else {
            0.0
        }
    }
}

/// A number behind a verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// What it is, e.g. `plato(lambda=10) final MTTF`.
    pub name: String,
    /// Its unit: `s`, `failures / 2 min`, `iteration`, ….
    pub unit: String,
    /// Mean over seeds with its 95 % interval; a point value (a
    /// first-passage iteration, a margin) has no half-width.
    pub interval: Interval,
    /// For an MTTF: the share (0 to 1) of evaluation flights that reached
    /// the cap.
    pub capped_fraction: Option<f64>,
}

/// The result of testing one claim on one subject.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimResult {
    /// Number of the claim, 1 to 9, as in [`check_claims`].
    pub claim: u8,
    /// Part of the claim (`Some('a')`, `Some('b')` for claim 5), if any.
    pub part: Option<char>,
    /// The claim, in words.
    pub name: String,
    /// What the claim is about: an arm's label (PLATO, a λ arm) or a group
    /// of arms (claim 2).
    pub subject: String,
    /// The reference arm of a comparison (None for one-sample claims).
    pub against: Option<String>,
    /// The four-way comparison (None for one-sample claims and N/A).
    pub comparison: Option<Comparison>,
    /// Whether the claim holds.
    pub verdict: Verdict,
    /// The numbers, intervals, margin and rule in words, or why the claim
    /// is N/A.
    pub evidence: String,
    /// The numbers (empty for N/A).
    pub numbers: Vec<Quantity>,
}

impl ClaimResult {
    /// The claim's number with its part, e.g. `3` or `5b`.
    pub fn id(&self) -> String {
        match self.part {
            Some(p) => format!("{}{p}", self.claim),
            None => self.claim.to_string(),
        }
    }

    /// `subject vs against`, or the subject alone.
    pub fn subjects(&self) -> String {
        match &self.against {
            Some(a) => format!("{} vs {a}", self.subject),
            None => self.subject.clone(),
        }
    }

    /// Whether the claim holds (the verdict is PASS).
    pub fn holds(&self) -> bool {
        self.verdict == Verdict::Pass
    }
}

/// The claims of one output folder.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimsReport {
    /// Experiment name (from the experiment file, else the folder's name).
    pub name: String,
    /// The output folder.
    pub dir: PathBuf,
    /// The file the methods were read from (`experiment.toml` or
    /// `resolved.json`).
    pub config_file: PathBuf,
    /// The options the claims were checked with.
    pub options: ClaimOptions,
    /// Number of records read.
    pub records: usize,
    /// Whether an incomplete last line of `records.jsonl` was dropped.
    pub dropped_partial_line: bool,
    /// Method labels of records that match no method of the experiment
    /// (ignored).
    pub unknown_methods: Vec<String>,
    /// One result per claim and subject, by claim number.
    pub results: Vec<ClaimResult>,
}

/// One entry of `resolved.json` (the runner writes the arms there).
#[derive(Deserialize)]
pub(crate) struct StoredArm {
    label: String,
    method: Method,
    trainer: TrainerConfig,
}

impl StoredArm {
    /// The arm.
    pub(crate) fn into_arm(self) -> Arm {
        Arm {
            label: self.label,
            method: self.method,
            trainer: self.trainer,
        }
    }
}

/// The experiment's name and arms as stored in `dir`: from
/// `experiment.toml`, or, if it is absent, `resolved.json`; also returns
/// the file used.
///
/// # Errors
/// [`ExperimentError::Io`] naming `experiment.toml` if neither file
/// exists or a file cannot be read; a parse or validation error naming the
/// file if it is corrupt.
pub fn load_arms(dir: &Path) -> Result<(String, Vec<Arm>, PathBuf), ExperimentError> {
    let toml_path = dir.join(CONFIG_FILE);
    if toml_path.is_file() {
        let e = Experiment::from_file(&toml_path)?;
        return Ok((e.config.name, e.arms, toml_path));
    }
    let json_path = dir.join(RESOLVED_FILE);
    if !json_path.is_file() {
        return Err(ExperimentError::io(
            &toml_path,
            format!(
                "not found (nor {RESOLVED_FILE}): the claims need the experiment's methods; \
                 is {} a run's output folder?",
                dir.display()
            ),
        ));
    }
    let text =
        std::fs::read_to_string(&json_path).map_err(|e| ExperimentError::io(&json_path, e))?;
    let stored: Vec<StoredArm> =
        serde_json::from_str(&text).map_err(|e| ExperimentError::Parse {
            source_name: json_path.display().to_string(),
            message: e.to_string(),
        })?;
    let arms = stored.into_iter().map(StoredArm::into_arm).collect();
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into());
    Ok((name, arms, json_path))
}

/// A checker of the paper's claims (Kahn et al., ICRA 2017, Section VI)
/// against a run's records.
///
/// [`check_dir`] reads an output folder (`records.jsonl`, plus
/// `experiment.toml`, or `resolved.json` if the experiment file is absent,
/// to know each method's kind, λ, schedule, observation and world) and
/// returns one [`ClaimResult`] per claim and subject that applies to that
/// experiment; [`write_claims`] also writes `claims.md` (atomically).
/// [`check_claims`] does the same from arms and records in memory. The
/// `_with` variants take [`ClaimOptions`] (which PLATO arm, which margin).
/// [`markdown_table`] renders every result with its evidence;
/// [`comparison_table`] renders one compact table per experiment (a row
/// per claim, a column per compared arm) for `docs/RESULTS.md`. On the
/// command line: `cargo run --example experiment -- --claims DIR`.
///
/// # Conventions
///
/// * The unit of replication is the **seed** (one training run). Every
///   interval is the two-sided 95 % Student-t interval over seeds of
///   [`plato_algos::mean_interval`]. A difference between two arms is
///   **paired by seed** (arms of one experiment share seeds): the interval
///   of the per-seed differences over the seeds both arms have.
/// * A claim needing an interval is **N/A** with fewer than 2 (paired)
///   seeds; a claim is also N/A, with the reason, when an arm it needs is
///   absent or has no records at the iterations it needs.
/// * **Final** means iteration `N − 1` of the experiment's `N` iterations
///   (records are 0-based; `N` is the first arm's); an incomplete run makes
///   final-MTTF claims N/A.
/// * **Roles** come from the arms' methods, never from their labels.
///   **PLATO** is the primary PLATO arm: the first arm of kind `plato` with
///   `λ > 0` that observes the sensor, else the first with `λ > 0`; or the
///   arm named by [`ClaimOptions::primary`] (any PLATO variant), so a folder
///   with two PLATO arms can be checked against either. The **baselines**
///   are the paper's: supervised learning (including PLATO with `λ = 0`,
///   which is supervised learning), DAgger (any schedule) and coaching (any
///   schedule). MPC-GPS is compared in claim 8 only. PLATO on the episodic
///   conditions (`plato_episodic`) and any other PLATO arm (another λ,
///   another variant) are never baselines. The **mixture** arms are DAgger
///   and coaching (they execute the learner during training).
/// * A training **failure** is a crash or an exit from the flight envelope
///   (`training_crashes + training_envelope_exits`); every safety claim
///   counts failures and its evidence shows both parts. The **failure
///   rate** of an arm over a set of iterations is, per seed,
///   `120 s · Σ failures / Σ (training_steps · dt)` (failures per 2 minutes
///   of training flight, the paper's iteration), with `dt` the control
///   period of the arm's resolved trainer configuration (0.03 s by
///   default); seeds without flight time there are left out.
///
/// # Verdicts
///
/// **Comparisons** ([`compare`]). For PLATO (or the arm a claim is about)
/// against a reference arm, `d` is the per-seed paired difference
/// `subject − reference` and `[lo, hi]` its 95 % interval, oriented so that
/// higher is better (for failure rates, where lower is better, `[−hi, −lo]`
/// of `d`). The non-inferiority margin is `m = 10 % · |reference's seed
/// mean|` ([`NON_INFERIORITY_MARGIN`], [`ClaimOptions::margin`]; stated in
/// every evidence string). The reference is the baseline (claims 3, 4),
/// the mixture arm (5b, 9), the best λ (6), the full-state arm (7) or
/// MPC-GPS (8). Then, in this order, the comparison is
/// **BETTER** if `lo > 0` (significantly better), **LEVEL** if `lo > −m`
/// (non-inferior: the whole interval clears the margin), **WORSE** if
/// `hi < 0` (significantly worse, beyond what the margin allows), and
/// **INCONCLUSIVE** otherwise (`lo ≤ −m` and `hi ≥ 0`: the interval
/// reaches both the margin and 0). An interval whose lower end touches 0 is
/// LEVEL; one whose lower end touches `−m` is WORSE or INCONCLUSIVE; one
/// whose upper end touches 0 is not WORSE. A difference that is
/// significant but smaller than the margin is LEVEL.
///
/// **Claim-level verdicts** ([`Verdict`], [`claim_verdict`]). A comparison
/// claim says which comparisons make it hold: "better than or comparable"
/// accepts BETTER or LEVEL, every other comparison claim only BETTER (a
/// tie does not pass). The claim is **PASS** if the comparison is
/// accepted, **INCONCLUSIVE** if the comparison is INCONCLUSIVE, **FAIL**
/// otherwise; except that a LEVEL between censored MTTFs (below) is
/// INCONCLUSIVE, neither PASS nor FAIL. A **one-sample** claim
/// ([`one_sample`]) tests an estimate against a threshold: PASS if the
/// whole interval is on the claimed side, FAIL if it is entirely on the
/// other side, INCONCLUSIVE otherwise (including an interval touching the
/// threshold); it has no comparison. Each [`ClaimResult`] carries both the
/// comparison (if any) and the verdict; reports tally both.
///
/// **Censoring.** Every MTTF is shown with the share of evaluation flights
/// that reached the cap (`eval_completed` over the flights). An MTTF is a
/// mean of capped flight times: a restricted mean to the cap. When the
/// better arm of an MTTF comparison (the higher seed mean) has more than
/// 20 % of its flights at the cap ([`CENSORED_SHARE`]), the evidence says
/// that the MTTFs are restricted means to the cap (in seconds, the
/// evaluation's `max_flight_time_s`) and censored, and a LEVEL is
/// INCONCLUSIVE (the cap can hide a difference either way). A BETTER is a
/// significant difference of the restricted means and still passes. For
/// the area under the MTTF curve (claim 4) the share is over all the
/// iterations of the better arm.
///
/// # The claims and their tests
///
/// Results come by claim number (claim 5 as parts 5a and 5b,
/// [`ClaimResult::id`]), one per subject and reference arm.
///
/// 1. *"PLATO on average experiences less than one crash per iteration"*
///    (2-minute iterations). PLATO's failure rate over the iterations where
///    the learner influences the teacher (`i ≥ 1`); one-sample against 1
///    failure per 2 minutes: PASS if the upper 95 % bound is below 1, FAIL
///    if the lower bound is above 1, INCONCLUSIVE otherwise.
/// 2. *"Both DAgger and coaching begin to experience a substantial number
///    of failures when the mixing constant β drops."* One result for the
///    DAgger arms and one for the coaching arms. Per seed, the
///    least-squares slope of the failure rate of each record (one
///    iteration) on `1 − β` (the record's `beta`) over every iteration of
///    every arm of that kind (seeds whose records all share one β are left
///    out); one-sample against 0, higher is better (a positive slope).
///    Pooling the schedules gives many β values; regressing within a seed
///    removes between-seed variation.
/// 3. *"Converges to a solution that is better than or comparable to the
///    baseline methods."* For each baseline, the comparison of the final
///    MTTFs (PLATO − baseline, s); holds if BETTER or LEVEL.
/// 4. *"PLATO is able to learn effective policies faster."* For each
///    baseline, the comparison of the area under the MTTF curve: per seed,
///    the mean MTTF over iterations `0..N` (s; seeds missing one of them are
///    left out); holds only if BETTER. Descriptive only, not part of the
///    verdict: each arm's first-passage iteration, the first iteration at
///    which its seed-mean MTTF is at least 80 % of the larger of the two
///    arms' final seed-mean MTTFs.
/// 5. *"Prior methods that directly execute π_θ during training experience
///    many crashes [after the switch to the forest] … PLATO experiences on
///    average less than one crash."* Experiments that switch worlds only.
///    The switch iteration `i_s` is the trainer's
///    [`WorldSwitch::at_iteration`](plato_quadrotor::WorldSwitch) (the
///    switching preset: canyon for the first half of training, then
///    forest); for plato-world's distance-based switching track it is
///    nominal, `⌊L_canyon / (v* · T)⌋`, the iteration in which the target
///    speed `v*` times training time `T` enters the first forest section
///    after a length-`L_canyon` canyon. `i_s ≥ N` makes the claim N/A.
///    Over the iterations `i ≥ i_s`: **5a** PLATO's failure rate,
///    one-sample against 1 per 2 minutes as in claim 1; **5b**
///    for each mixture arm, the comparison of failure rates (PLATO − arm,
///    lower is better); holds only if BETTER.
/// 6. *"A relatively broad range of λ values produces successful
///    policies."* Experiments with at least two PLATO arms (`λ > 0`)
///    observing the sensor with distinct λ. The best arm has the highest
///    final seed-mean MTTF; for every other such arm, the comparison of
///    final MTTFs (arm − best, margin 10 % of the best's); the arm *works*
///    (the claim holds for it) if LEVEL or BETTER. The λ range works if
///    every arm does.
/// 7. *"The observation-based policy substantially outperforms the policy
///    that learns to map the state to action, even with an oracle SLAM."*
///    PLATO observing the sensor against a PLATO arm observing the full
///    state (the same λ if there is one, else the first): the comparison of
///    final MTTFs; holds only if BETTER. N/A if the PLATO arm does not
///    observe the sensor.
/// 8. *"PLATO substantially outperforms the policy learned by MPC-GPS in
///    terms of MTTF."* For each MPC-GPS arm, the comparison of final MTTFs
///    of PLATO against it, and of the first PLATO-on-the-episodic-conditions
///    arm with `λ > 0` if the experiment has one (it isolates the
///    algorithms from the resets); holds only if BETTER.
/// 9. *"Some DAgger variants achieve similar final MTTFs, but … with
///    significantly more training crashes."* For each mixture arm, the
///    comparison of failure rates over the iterations `i ≥ 1` (PLATO − arm,
///    lower is better); holds only if BETTER (PLATO significantly fewer).
///
/// # This function
///
/// Tests every claim that applies to an experiment with these `arms` (in
/// experiment order; the iteration count is the first arm's) on
/// `records`, with the default [`ClaimOptions`]. Records of other labels
/// are ignored.
pub fn check_claims(arms: &[Arm], records: &[IterationRecord]) -> Vec<ClaimResult> {
    check_claims_with(arms, records, &ClaimOptions::default())
}

/// [`check_claims`] with `options` (e.g. another PLATO arm).
pub fn check_claims_with(
    arms: &[Arm],
    records: &[IterationRecord],
    options: &ClaimOptions,
) -> Vec<ClaimResult> {
    checks::all(arms, records, options)
}

/// Reads `dir` and tests the claims with the default options (see
/// [`check_dir_with`]).
///
/// # Errors
/// As [`check_dir_with`].
pub fn check_dir(dir: &Path) -> Result<ClaimsReport, ExperimentError> {
    check_dir_with(dir, &ClaimOptions::default())
}

/// Reads `dir` and tests the claims with `options` (see
/// [`check_claims_with`]).
///
/// # Errors
/// [`ExperimentError::Io`] naming `records.jsonl` if it is missing or
/// unreadable, [`ExperimentError::Records`] for a corrupt line, and the
/// errors of [`load_arms`].
pub fn check_dir_with(dir: &Path, options: &ClaimOptions) -> Result<ClaimsReport, ExperimentError> {
    let read = read_run_folder(dir)?;
    let (name, arms, config_file) = load_arms(dir)?;
    let mut unknown: Vec<String> = read
        .records
        .iter()
        .filter(|r| !arms.iter().any(|a| a.label == r.method))
        .map(|r| r.method.clone())
        .collect();
    unknown.sort();
    unknown.dedup();
    Ok(ClaimsReport {
        name,
        dir: dir.to_path_buf(),
        config_file,
        options: options.clone(),
        records: read.records.len(),
        dropped_partial_line: read.dropped_partial_line,
        unknown_methods: unknown,
        results: check_claims_with(&arms, &read.records, options),
    })
}

/// [`check_dir`], then writes [`ClaimsReport::to_markdown`] to
/// `dir/claims.md` atomically.
///
/// # Errors
/// As [`check_dir`], and [`ExperimentError::Io`] if `claims.md` cannot be
/// written.
pub fn write_claims(dir: &Path) -> Result<ClaimsReport, ExperimentError> {
    write_claims_with(dir, &ClaimOptions::default())
}

/// [`write_claims`] with `options`.
///
/// # Errors
/// As [`write_claims`].
pub fn write_claims_with(
    dir: &Path,
    options: &ClaimOptions,
) -> Result<ClaimsReport, ExperimentError> {
    let report = check_dir_with(dir, options)?;
    write_atomic(&dir.join(CLAIMS_FILE), &report.to_markdown())?;
    Ok(report)
}

/// The file name of the claims table about the PLATO arm `primary`:
/// [`CLAIMS_FILE`] for `None`, else `claims.<label>.md` with the label made
/// file-name safe by [`file_stem`](crate::file_stem) (as the policy files
/// are).
pub fn claims_file_name(primary: Option<&str>) -> String {
    match primary {
        None => CLAIMS_FILE.to_string(),
        Some(label) => format!("claims.{}.md", crate::layout::file_stem(label)),
    }
}

/// The whole `--claims DIR [--primary LABEL]` command: the claims about
/// the first PLATO arm (or the arm labelled `primary`), printed as text
/// and written to `DIR/`[`claims_file_name`]. Exit code 0 when the check
/// ran (whatever the verdicts), 1 on an error (printed).
pub fn run_claims_command(dir: &Path, primary: Option<&str>) -> ExitCode {
    let options = match primary {
        Some(label) => ClaimOptions::with_primary(label),
        None => ClaimOptions::default(),
    };
    let file = dir.join(claims_file_name(primary));
    let written = check_dir_with(dir, &options)
        .and_then(|report| write_atomic(&file, &report.to_markdown()).map(|()| report));
    match written {
        Ok(report) => {
            print!("{}", report.to_text());
            println!("wrote {}", file.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
