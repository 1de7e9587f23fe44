//! A checker of the paper's claims (Kahn et al., ICRA 2017, Section VI)
//! against a run's records.
//!
//! [`check_dir`] reads an output folder (`records.jsonl`, plus
//! `experiment.toml`, or `resolved.json` if the experiment file is absent,
//! to know each method's kind, λ, schedule, observation and world) and
//! returns one [`ClaimResult`] per claim and subject that applies to that
//! experiment; [`write_claims`] also writes `claims.md` (atomically).
//! [`check_claims`] does the same from arms and records in memory, and
//! [`markdown_table`] renders results for `docs/RESULTS.md`. On the command
//! line: `cargo run --example experiment -- --claims DIR`.
//!
//! # Conventions
//!
//! * The unit of replication is the **seed** (one training run). Every
//!   interval is the two-sided 95 % Student-t interval over seeds of
//!   [`crate::stats::mean_interval`]. Differences between two methods are
//!   **paired by seed** (methods of one experiment share seeds) over the
//!   seeds both have.
//! * A claim needing an interval is **N/A** with fewer than 2 seeds; a
//!   claim is also N/A, with the reason, when a method it needs is absent
//!   from the experiment or has no records at the iterations it needs.
//! * **Final** means iteration `N − 1` of the experiment's `N` iterations
//!   (records are 0-based); an incomplete run makes final-MTTF claims N/A.
//! * Verdicts: **PASS**, **FAIL**, **INCONCLUSIVE** (the estimate points
//!   the claim's way but the interval does not exclude the other side: not
//!   a pass), **N/A**. "Strictly better" claims use the rule PASS if the
//!   whole interval is on the claimed side, INCONCLUSIVE if only the mean
//!   is, FAIL otherwise. "Better or comparable" claims FAIL only when the
//!   whole interval is on the wrong side.
//! * Every MTTF is shown with the share of evaluation flights that reached
//!   the cap (`eval_completed` over the flights): an MTTF near the cap is
//!   censored and a difference of two capped MTTFs says little. For the
//!   strict comparisons (claims 7, 8) a comparison of two arms whose every
//!   flight reached the cap is INCONCLUSIVE.
//! * **PLATO** is the primary PLATO arm: the first method of kind `plato`
//!   with `λ > 0` that observes the sensor (else the first with `λ > 0`).
//!   PLATO with `λ = 0` is supervised learning and counts as a baseline.
//!   **Baselines** are the methods of any other kind (supervised, DAgger,
//!   coaching, MPC-GPS). Kinds come from the experiment's method specs,
//!   never from the labels.
//!
//! # The claims and their tests
//!
//! 1. *"PLATO on average experiences less than one crash per iteration"*
//!    (2-minute iterations). Per seed, PLATO's crash rate over the
//!    iterations where the learner influences the teacher (`i ≥ 1`),
//!    scaled to 2 minutes of flight: `120 s · Σ crashes / Σ (steps · dt)`
//!    with `dt` the control period of the resolved trainer configuration
//!    (0.03 s by default). PASS if the upper 95 % bound is below 1,
//!    INCONCLUSIVE if only the mean is, FAIL otherwise.
//! 2. *"Both DAgger and coaching begin to experience a substantial number
//!    of failures when the mixing constant β drops."* One result for the
//!    DAgger arms and one for the coaching arms. Per seed, the
//!    least-squares slope of training crashes per 2 minutes on `1 − β`
//!    (the record's `beta`) over every iteration of every arm of that kind
//!    (seeds whose records all share one β are skipped). Slope in crashes
//!    per 2 minutes per unit of `1 − β`; strict rule with threshold 0.
//!    Pooling the schedules gives many β values (one schedule, 1-0, alone
//!    gives β ∈ {0, 1}); regressing within a seed removes between-seed
//!    variation. The evidence lists each arm's total crashes.
//! 3. *"Converges to a solution that is better than or comparable to the
//!    baseline methods."* For each baseline, final MTTF of PLATO minus the
//!    baseline's, paired by seed: PASS unless the whole interval is below
//!    0 ("comparable" = the interval includes 0).
//! 4. *"PLATO is able to learn effective policies faster."* For each
//!    baseline, the target is 80 % of the larger of the two arms'
//!    final seed-mean MTTFs; each arm's reach iteration is the first
//!    iteration at which its seed-mean MTTF is at least the target (never
//!    counts as after every iteration). PASS if PLATO's reach iteration is
//!    at most the baseline's, FAIL otherwise. Descriptive: there is no
//!    interval on a first-passage iteration (the MTTF intervals at the
//!    reach iterations are shown).
//! 5. *"Prior methods that directly execute π_θ during training experience
//!    many crashes [after the switch to the forest] … PLATO experiences on
//!    average less than one crash."* Experiments that switch worlds only.
//!    The switch iteration `i_s` is the trainer's
//!    [`WorldSwitch::at_iteration`](plato_algos::WorldSwitch) (the
//!    switching preset: canyon for the first half of training, then forest);
//!    for plato-world's distance-based switching track it is nominal,
//!    `⌊L_canyon / (v* · T)⌋`, the iteration in which the target speed `v*`
//!    times training time enters the first forest section after a
//!    length-`L_canyon` canyon. `i_s ≥ N` makes the claim N/A. For each
//!    DAgger and coaching arm, PLATO's training crashes summed over
//!    iterations `i_s..N` minus that arm's, paired by seed (seeds missing
//!    one of those iterations are left out): strict rule, below 0.
//! 6. *"A relatively broad range of λ values produces successful
//!    policies."* Experiments with at least two PLATO arms observing the
//!    sensor with distinct λ. The best arm has the highest final seed-mean
//!    MTTF. An arm *works* if its final seed-mean MTTF is at least 80 % of
//!    the best's or its paired difference to the best has an interval
//!    reaching 0 (not significantly worse). PASS if every λ works, FAIL
//!    otherwise (the evidence names the λ that do not).
//! 7. *"The observation-based policy substantially outperforms the policy
//!    that learns to map the state to action, even with an oracle SLAM."*
//!    A PLATO arm observing the sensor and a PLATO arm observing the full
//!    state (same λ if possible): final MTTF of the observation arm minus
//!    the full-state arm's, paired by seed; strict rule, above 0. (The
//!    paper says "substantially outperforms", so mere equality does not
//!    pass.)
//! 8. *"PLATO substantially outperforms the policy learned by MPC-GPS in
//!    terms of MTTF."* For each MPC-GPS arm, final MTTF of PLATO minus
//!    MPC-GPS, paired by seed; strict rule, above 0.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plato_algos::{IterationRecord, Method, TrainerConfig};
use serde::Deserialize;

use crate::config::{Arm, Experiment};
use crate::error::ExperimentError;
use crate::records::{JSONL_FILE, read_run_folder, write_atomic};
use crate::runner::{CONFIG_FILE, RESOLVED_FILE};
use crate::stats::Interval;

mod checks;
mod data;

/// File name of the claims table written by [`write_claims`].
pub const CLAIMS_FILE: &str = "claims.md";

/// Outcome of one claim test (see the [module docs](self) for the rules).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// The records support the claim at the 95 % level.
    Pass,
    /// The records contradict the claim.
    Fail,
    /// The estimate points the claim's way but the interval does not
    /// exclude the other side (or every flight was censored at the cap).
    Inconclusive,
    /// The records cannot decide (a method, iteration or seed is missing);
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
}

/// A number behind a verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// What it is, e.g. `plato(lambda=10) final MTTF`.
    pub name: String,
    /// Its unit: `s`, `crashes / 2 min`, `crashes`, `iteration`, ….
    pub unit: String,
    /// Mean over seeds with its 95 % interval; a point value (a
    /// first-passage iteration, a threshold) has no half-width.
    pub interval: Interval,
    /// For an MTTF: the share (0 to 1) of evaluation flights that reached
    /// the cap.
    pub capped_fraction: Option<f64>,
}

/// The result of testing one claim on one subject.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimResult {
    /// Number of the claim, 1 to 8, as in the [module docs](self).
    pub claim: u8,
    /// The claim, in words.
    pub name: String,
    /// What it was tested on: the method labels compared.
    pub subject: String,
    /// The verdict.
    pub verdict: Verdict,
    /// The numbers and intervals in words, or why the claim is N/A.
    pub evidence: String,
    /// The numbers (empty for N/A).
    pub numbers: Vec<Quantity>,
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
struct StoredArm {
    label: String,
    method: Method,
    trainer: TrainerConfig,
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
    let arms = stored
        .into_iter()
        .map(|s| Arm {
            label: s.label,
            method: s.method,
            trainer: s.trainer,
        })
        .collect();
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into());
    Ok((name, arms, json_path))
}

/// Tests every claim that applies to an experiment with these `arms` (in
/// experiment order; the iteration count is the first arm's) on
/// `records`. Records of other labels are ignored.
pub fn check_claims(arms: &[Arm], records: &[IterationRecord]) -> Vec<ClaimResult> {
    checks::all(arms, records)
}

/// Reads `dir` and tests the claims (see [`check_claims`]).
///
/// # Errors
/// [`ExperimentError::Io`] naming `records.jsonl` if it is missing or
/// unreadable, [`ExperimentError::Records`] for a corrupt line, and the
/// errors of [`load_arms`].
pub fn check_dir(dir: &Path) -> Result<ClaimsReport, ExperimentError> {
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
        records: read.records.len(),
        dropped_partial_line: read.dropped_partial_line,
        unknown_methods: unknown,
        results: check_claims(&arms, &read.records),
    })
}

/// [`check_dir`], then writes [`ClaimsReport::to_markdown`] to
/// `dir/claims.md` atomically.
///
/// # Errors
/// As [`check_dir`], and [`ExperimentError::Io`] if `claims.md` cannot be
/// written.
pub fn write_claims(dir: &Path) -> Result<ClaimsReport, ExperimentError> {
    let report = check_dir(dir)?;
    write_atomic(&dir.join(CLAIMS_FILE), &report.to_markdown())?;
    Ok(report)
}

/// The whole `--claims DIR` command: [`write_claims`], print the text
/// report and where the table went. Exit code 0 when the check ran
/// (whatever the verdicts), 1 on an error (printed).
pub fn run_claims_command(dir: &Path) -> ExitCode {
    match write_claims(dir) {
        Ok(report) => {
            print!("{}", report.to_text());
            println!("wrote {}", dir.join(CLAIMS_FILE).display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// A Markdown table of `results`: claim number, claim, subject, verdict,
/// evidence (`|` escaped).
pub fn markdown_table(results: &[ClaimResult]) -> String {
    let esc = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let mut out = String::from("| # | claim | subject | verdict | evidence |\n");
    out.push_str("|---:|---|---|---|---|\n");
    for r in results {
        let _ = writeln!(
            out,
            "| {} | {} | {} | **{}** | {} |",
            r.claim,
            esc(&r.name),
            esc(&r.subject),
            r.verdict.label(),
            esc(&r.evidence)
        );
    }
    out
}

impl ClaimsReport {
    /// Number of results with `verdict`.
    pub fn count(&self, verdict: Verdict) -> usize {
        self.results.iter().filter(|r| r.verdict == verdict).count()
    }

    fn tally(&self) -> String {
        [
            Verdict::Pass,
            Verdict::Fail,
            Verdict::Inconclusive,
            Verdict::NotApplicable,
        ]
        .iter()
        .map(|v| format!("{} {}", self.count(*v), v.label()))
        .collect::<Vec<_>>()
        .join(", ")
    }

    fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if self.dropped_partial_line {
            notes.push(format!(
                "the last line of {JSONL_FILE} was incomplete and was ignored"
            ));
        }
        if !self.unknown_methods.is_empty() {
            notes.push(format!(
                "records of methods not in {} were ignored: {}",
                self.config_file.display(),
                self.unknown_methods.join(", ")
            ));
        }
        notes
    }

    /// A plain-text report: one block per result, then a tally.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "claims of Kahn et al. 2017 (Sec. VI) for {} ({} records in {}; methods from {}); \
             95 % Student-t intervals over seeds, differences paired by seed:",
            self.name,
            self.records,
            self.dir.display(),
            self.config_file.display()
        );
        for note in self.notes() {
            let _ = writeln!(out, "note: {note}");
        }
        for r in &self.results {
            let _ = writeln!(
                out,
                "\n{:<12} {}. {} [{}]",
                r.verdict.label(),
                r.claim,
                r.name,
                r.subject
            );
            let _ = writeln!(out, "{:12} {}", "", r.evidence);
        }
        if self.results.is_empty() {
            let _ = writeln!(out, "\nno claim applies to these methods");
        }
        let _ = writeln!(out, "\n{}", self.tally());
        out
    }

    /// A Markdown document: a title, how to read it, the table.
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "# Claims: {}\n", self.name);
        let _ = writeln!(
            out,
            "The paper's claims (Kahn et al., ICRA 2017, Section VI) tested on {} records \
             (methods from `{}`). Intervals are two-sided 95 % Student-t intervals over \
             seeds, `mean [lower, upper]`; differences are paired by seed; MTTFs show the \
             share of evaluation flights that reached the cap. INCONCLUSIVE: the estimate \
             points the claim's way but its interval does not exclude the other side. \
             Definitions: `plato_experiments::claims` module documentation.\n",
            self.records,
            self.config_file
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        );
        for note in self.notes() {
            let _ = writeln!(out, "Note: {note}.\n");
        }
        if self.results.is_empty() {
            let _ = writeln!(out, "No claim applies to these methods.");
        } else {
            out.push_str(&markdown_table(&self.results));
        }
        let _ = writeln!(out, "\n{}.", self.tally());
        out
    }
}
