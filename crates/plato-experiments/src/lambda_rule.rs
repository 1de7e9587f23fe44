//! The paper's rule for choosing PLATO's KL weight over a tuning run;
//! documented on [`choose_lambda`].

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use plato_algos::{IterationRecord, Method};

use crate::claims::load_arms;
use crate::error::ExperimentError;
use crate::records::read_run_folder;
use plato_algos::{Interval, mean_interval};

/// Default tolerated relative rise of the teacher's task cost: 10 %.
pub const DEFAULT_TOLERANCE: f64 = 0.10;

/// One arm of the tuning run.
#[derive(Debug, Clone, PartialEq)]
pub struct LambdaRow {
    /// The arm's label.
    pub label: String,
    /// Its KL weight (0 for supervised learning).
    pub lambda: f64,
    /// Mean task cost per control step over iterations `1..`, over seeds.
    pub task_cost: Interval,
    /// Relative rise of `task_cost.mean` over the reference's.
    pub rise: f64,
    /// Training crashes per iteration over iterations `1..`, over seeds.
    pub crashes_per_iteration: Interval,
    /// MTTF of the last iteration, s, over seeds.
    pub final_mttf_s: Interval,
}

/// The rule applied to one run.
#[derive(Debug, Clone, PartialEq)]
pub struct LambdaChoice {
    /// Arms in increasing `λ`.
    pub rows: Vec<LambdaRow>,
    /// Label of the reference arm (supervised, else the smallest `λ`).
    pub reference: String,
    /// Tolerated relative rise.
    pub tolerance: f64,
    /// The chosen `λ` (`None` if even the smallest PLATO arm rises).
    pub chosen: Option<f64>,
}

impl LambdaChoice {
    /// A plain-text table with the choice.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "lambda rule (raise lambda until the teacher's task cost rises by more than {:.0} % \
             over {}); 95 % Student-t intervals over seeds, iterations 1.. :\n",
            100.0 * self.tolerance,
            self.reference
        );
        let _ = writeln!(
            s,
            "{:<22} {:>8} {:>18} {:>7} {:>18} {:>16}",
            "arm", "lambda", "task cost / step", "rise", "crashes / iter", "final MTTF (s)"
        );
        let iv = |i: &Interval, p: usize| match i.half_width {
            Some(h) => format!("{:.p$} ± {:.p$}", i.mean, h),
            None => format!("{:.p$}", i.mean),
        };
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{:<22} {:>8} {:>18} {:>6.1}% {:>18} {:>16}",
                r.label,
                r.lambda,
                iv(&r.task_cost, 0),
                100.0 * r.rise,
                iv(&r.crashes_per_iteration, 2),
                iv(&r.final_mttf_s, 1)
            );
        }
        match self.chosen {
            Some(l) => {
                let _ = writeln!(s, "chosen lambda = {l}");
            }
            None => {
                let _ = writeln!(s, "no lambda chosen: the smallest arm already rises");
            }
        }
        s
    }
}

/// The paper's rule for choosing PLATO's KL weight, as a command over a
/// tuning run: "start at λ = 0 and raise it until the teacher's task cost
/// starts to rise" (Kahn et al. 2017, Sec. V).
///
/// A tuning run holds several PLATO arms with different fixed `λ` (and,
/// ideally, supervised learning: `λ = 0`, the reference). For every arm the
/// per-seed mean of `mean_task_cost` (the executed trajectory's task cost
/// per control step) over iterations `1..` (iteration 0 is the same
/// supervised flight for every method) is averaged over seeds with a 95 %
/// Student-t interval. The cost *rise* of an arm is its mean over the
/// reference's mean, minus one. The chosen `λ` is the largest one such that
/// no arm with a `λ` up to it rises by more than the tolerance (default
/// [`DEFAULT_TOLERANCE`] = 10 %). Training crashes and the final MTTF are
/// printed beside it, so the trade-off the rule makes is visible.
///
/// This function applies the rule to `records` of a run with `arms`.
///
/// # Errors
/// [`ExperimentError::Invalid`] if the run has no PLATO arm with records.
pub fn choose_lambda(
    arms: &[crate::config::Arm],
    records: &[IterationRecord],
    tolerance: f64,
) -> Result<LambdaChoice, ExperimentError> {
    let mut rows: Vec<LambdaRow> = arms.iter().filter_map(|a| lambda_row(a, records)).collect();
    if !rows.iter().any(|r| r.lambda > 0.0) {
        return Err(ExperimentError::invalid(
            "methods",
            "no PLATO arm with records",
            "a tuning run with PLATO arms of different lambda (and supervised learning)",
        ));
    }
    rows.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
    let reference = rows[0].clone();
    for r in &mut rows {
        r.rise = r.task_cost.mean / reference.task_cost.mean - 1.0;
    }
    let mut chosen = None;
    for r in rows.iter().filter(|r| r.lambda > 0.0) {
        if r.rise > tolerance {
            break;
        }
        chosen = Some(r.lambda);
    }
    Ok(LambdaChoice {
        rows,
        reference: reference.label,
        tolerance,
        chosen,
    })
}

/// The row of `arm` (PLATO or supervised, with records; else `None`):
/// per-seed means over iterations `1..`, with 95 % intervals over seeds;
/// `rise` is left 0.
fn lambda_row(arm: &crate::config::Arm, records: &[IterationRecord]) -> Option<LambdaRow> {
    let lambda = match arm.method {
        Method::Plato { lambda } => lambda,
        Method::Supervised => 0.0,
        _ => return None,
    };
    let mine: Vec<&IterationRecord> = records.iter().filter(|r| r.method == arm.label).collect();
    let last = mine.iter().map(|r| r.iteration).max()?;
    let mut seeds: Vec<u64> = mine.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let per_seed = |f: &dyn Fn(&[&IterationRecord]) -> f64| -> Vec<f64> {
        seeds
            .iter()
            .map(|s| {
                let of_seed: Vec<&IterationRecord> = mine
                    .iter()
                    .copied()
                    .filter(|r| r.seed == *s && r.iteration >= 1)
                    .collect();
                f(&of_seed)
            })
            .collect()
    };
    let mean_of = |rs: &[&IterationRecord], g: &dyn Fn(&IterationRecord) -> f64| {
        if rs.is_empty() {
            f64::NAN
        } else {
            rs.iter().map(|r| g(r)).sum::<f64>() / rs.len() as f64
        }
    };
    let cost = per_seed(&|rs| mean_of(rs, &|r| r.mean_task_cost));
    let crashes = per_seed(&|rs| mean_of(rs, &|r| r.training_crashes as f64));
    let finals: Vec<f64> = mine
        .iter()
        .filter(|r| r.iteration == last)
        .map(|r| r.mttf_s)
        .collect();
    Some(LambdaRow {
        label: arm.label.clone(),
        lambda,
        task_cost: mean_interval(&cost, 0.95),
        rise: 0.0,
        crashes_per_iteration: mean_interval(&crashes, 0.95),
        final_mttf_s: mean_interval(&finals, 0.95),
    })
}

/// Reads the run in `dir` and applies the rule (see [`choose_lambda`]).
///
/// # Errors
/// A missing or corrupt `records.jsonl` or experiment file (named), or no
/// PLATO arm.
pub fn lambda_rule_dir(dir: &Path, tolerance: f64) -> Result<LambdaChoice, ExperimentError> {
    let read = read_run_folder(dir)?;
    let (_, arms, _) = load_arms(dir)?;
    choose_lambda(&arms, &read.records, tolerance)
}

/// The whole `--lambda-rule DIR` command: prints the table and the choice.
/// Exit code 0 when the rule ran, 1 on an error (printed).
pub fn run_lambda_rule_command(dir: &Path) -> ExitCode {
    match lambda_rule_dir(dir, DEFAULT_TOLERANCE) {
        Ok(choice) => {
            print!("{}", choice.to_text());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
