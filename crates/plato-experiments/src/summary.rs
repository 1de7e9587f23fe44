//! Summary tables: mean MTTF and mean training crashes per method and
//! iteration, with Student-t intervals over seeds (see [`plato_algos::mean_interval`]).
//!
//! Each seed contributes one value per (method, iteration): its MTTF (the
//! mean of its evaluation flights) and its crash count. The table shows the
//! mean over seeds `± t_{0.975, n−1} s/√n` (95 % by default). With a single
//! seed only the mean is shown.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use plato_algos::IterationRecord;

use crate::config::Experiment;
use plato_algos::{Interval, mean_interval};

/// One row: a method at an iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// Method label.
    pub method: String,
    /// Iteration (0-based, as in the records).
    pub iteration: usize,
    /// MTTF over seeds (s).
    pub mttf_s: Interval,
    /// Training crashes over seeds (count per iteration).
    pub crashes: Interval,
    /// Exits from the flight envelope during training over seeds (count per
    /// iteration; counted apart from crashes).
    pub envelope_exits: Interval,
    /// PLATO's mean KL weight `λ` over seeds (`mean_lambda`; 0 where the
    /// method has no adaptive teacher or none was solved).
    pub mean_lambda: f64,
    /// Mean fraction of evaluation flights that reached the cap.
    pub completed_fraction: f64,
    /// Mean distance flown along the track per evaluation flight (m),
    /// averaged over seeds.
    pub mean_distance_m: f64,
}

/// Wall-clock totals of one method: sums over its records (every seed and
/// iteration) of the `wall_` fields, in seconds. Not reproducible.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WallRow {
    /// Method label.
    pub method: String,
    /// Records summed.
    pub records: usize,
    /// Sum of `wall_teacher_mpc_s` (teacher MPC solves).
    pub teacher_mpc_s: f64,
    /// Sum of `wall_label_mpc_s` (label solves).
    pub label_mpc_s: f64,
    /// Sum of `wall_fit_s` (fitting the learner).
    pub fit_s: f64,
    /// Sum of `wall_eval_s` (evaluation flights).
    pub eval_s: f64,
    /// Sum of `wall_other_s` (the rest).
    pub other_s: f64,
    /// Sum of `wall_time_s` (whole iterations).
    pub total_s: f64,
}

impl WallRow {
    fn add(&mut self, r: &IterationRecord) {
        self.records += 1;
        self.teacher_mpc_s += r.wall_teacher_mpc_s;
        self.label_mpc_s += r.wall_label_mpc_s;
        self.fit_s += r.wall_fit_s;
        self.eval_s += r.wall_eval_s;
        self.other_s += r.wall_other_s;
        self.total_s += r.wall_time_s;
    }

    fn cells(&self) -> Vec<String> {
        let mut v = vec![self.method.clone(), self.records.to_string()];
        v.extend(
            [
                self.teacher_mpc_s,
                self.label_mpc_s,
                self.fit_s,
                self.eval_s,
                self.other_s,
                self.total_s,
            ]
            .iter()
            .map(|x| format!("{x:.1}")),
        );
        v
    }
}

/// Header of the wall-clock table.
const WALL_HEADER: [&str; 8] = [
    "method",
    "records",
    "teacher MPC (s)",
    "label MPC (s)",
    "fit (s)",
    "evaluation (s)",
    "other (s)",
    "total (s)",
];

/// Summary of a set of records.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Experiment name (title).
    pub name: String,
    /// Confidence level of the intervals (e.g. 0.95).
    pub level: f64,
    /// Methods in display order.
    pub methods: Vec<String>,
    /// Rows, by method (display order) then iteration.
    pub rows: Vec<SummaryRow>,
    /// Evaluation cap (s), if known.
    pub max_flight_time_s: Option<f64>,
    /// Wall-clock totals per method (display order), then a row `all` over
    /// every method.
    pub wall: Vec<WallRow>,
}

impl Summary {
    /// Summarises `records` at confidence `level` (e.g. 0.95). Methods are
    /// ordered as in `experiment` (if given; others after, by name). The
    /// result does not depend on the order of `records`.
    pub fn new(experiment: Option<&Experiment>, records: &[IterationRecord], level: f64) -> Self {
        let mut groups: BTreeMap<(String, usize), Vec<&IterationRecord>> = BTreeMap::new();
        for r in records {
            groups
                .entry((r.method.clone(), r.iteration))
                .or_default()
                .push(r);
        }
        let methods = method_order(experiment, &groups);
        let mut rows = Vec::new();
        for m in &methods {
            for ((gm, it), rs) in &groups {
                if gm == m {
                    rows.push(summary_row(m, *it, rs, level));
                }
            }
        }
        Summary {
            wall: wall_rows(&methods, records),
            name: experiment
                .map(|e| e.config.name.clone())
                .unwrap_or_else(|| "experiment".into()),
            level,
            methods,
            rows,
            max_flight_time_s: experiment.map(|e| e.config.evaluation.max_flight_time_s),
        }
    }

    /// The rows of one method, by iteration.
    pub fn rows_of<'a>(&'a self, method: &'a str) -> impl Iterator<Item = &'a SummaryRow> + 'a {
        self.rows.iter().filter(move |r| r.method == method)
    }

    /// The last iteration's row of each method.
    pub fn final_rows(&self) -> Vec<&SummaryRow> {
        self.methods
            .iter()
            .filter_map(|m| self.rows_of(m).max_by_key(|r| r.iteration))
            .collect()
    }

    fn cells(&self, rows: &[&SummaryRow]) -> (Vec<&'static str>, Vec<Vec<String>>) {
        let header = vec![
            "method",
            "iteration",
            "seeds",
            "MTTF (s)",
            "crashes / iteration",
            "envelope exits",
            "λ",
            "capped flights",
            "distance (m)",
        ];
        let body = rows
            .iter()
            .map(|r| {
                vec![
                    r.method.clone(),
                    r.iteration.to_string(),
                    r.mttf_s.n.to_string(),
                    fmt_interval(&r.mttf_s, 1),
                    fmt_interval(&r.crashes, 2),
                    format!("{:.2}", r.envelope_exits.mean),
                    if r.mean_lambda > 0.0 {
                        format!("{:.1}", r.mean_lambda)
                    } else {
                        "–".to_string()
                    },
                    format!("{:.0} %", r.completed_fraction * 100.0),
                    format!("{:.0}", r.mean_distance_m),
                ]
            })
            .collect();
        (header, body)
    }

    /// An aligned plain-text table of every row.
    pub fn to_text(&self) -> String {
        let rows: Vec<&SummaryRow> = self.rows.iter().collect();
        let (header, body) = self.cells(&rows);
        let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
        for row in &body {
            for (w, c) in widths.iter_mut().zip(row) {
                *w = (*w).max(c.chars().count());
            }
        }
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{}: mean over seeds ± {:.0} % Student-t half-width",
            self.name,
            self.level * 100.0
        );
        let line = |cells: Vec<String>, out: &mut String| {
            let parts: Vec<String> = cells
                .iter()
                .zip(&widths)
                .enumerate()
                .map(|(i, (c, w))| {
                    let pad = w.saturating_sub(c.chars().count());
                    if i == 0 {
                        format!("{c}{}", " ".repeat(pad))
                    } else {
                        format!("{}{c}", " ".repeat(pad))
                    }
                })
                .collect();
            let _ = writeln!(out, "{}", parts.join("  ").trim_end());
        };
        line(header.iter().map(|s| s.to_string()).collect(), &mut out);
        let total: usize = widths.iter().sum::<usize>() + 2 * widths.len().saturating_sub(1);
        let _ = writeln!(out, "{}", "-".repeat(total));
        let mut last_method: Option<&str> = None;
        for (row, r) in body.into_iter().zip(&rows) {
            if last_method.is_some_and(|m| m != r.method) {
                let _ = writeln!(out);
            }
            last_method = Some(&r.method);
            line(row, &mut out);
        }
        out
    }

    /// An aligned plain-text table of the wall-clock totals per phase and
    /// method ([`wall`](Self::wall)).
    pub fn wall_text(&self) -> String {
        let body: Vec<Vec<String>> = self.wall.iter().map(WallRow::cells).collect();
        let mut widths: Vec<usize> = WALL_HEADER.iter().map(|h| h.chars().count()).collect();
        for row in &body {
            for (w, c) in widths.iter_mut().zip(row) {
                *w = (*w).max(c.chars().count());
            }
        }
        let mut out = String::from("wall-clock time per phase, summed over seeds and iterations\n");
        let header: Vec<String> = WALL_HEADER.iter().map(|h| h.to_string()).collect();
        for (i, row) in std::iter::once(&header).chain(&body).enumerate() {
            let parts: Vec<String> = row
                .iter()
                .zip(&widths)
                .enumerate()
                .map(|(k, (c, w))| {
                    if k == 0 {
                        format!("{c:<w$}")
                    } else {
                        format!("{c:>w$}")
                    }
                })
                .collect();
            let _ = writeln!(out, "{}", parts.join("  ").trim_end());
            if i == 0 {
                let total: usize = widths.iter().sum::<usize>() + 2 * (widths.len() - 1);
                let _ = writeln!(out, "{}", "-".repeat(total));
            }
        }
        out
    }

    /// A markdown document: the final iteration per method, every row, then
    /// the wall-clock totals per phase.
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "# {}\n", self.name);
        let _ = writeln!(
            out,
            "Mean over seeds ± half-width of the two-sided {:.0} % Student-t interval \
             (`t_(1-a/2, n-1) s / sqrt(n)`, `s` the sample standard deviation over seeds; \
             each seed's MTTF is the mean of its evaluation flights{}). Iterations are \
             0-based: iteration `i` evaluates the policy trained on the data of iterations \
             `0..=i`.\n",
            self.level * 100.0,
            match self.max_flight_time_s {
                Some(c) => format!(", each capped at {c} s"),
                None => String::new(),
            }
        );
        let table = |rows: &[&SummaryRow], out: &mut String| {
            let (header, body) = self.cells(rows);
            let _ = writeln!(out, "| {} |", header.join(" | "));
            let seps: Vec<&str> = header
                .iter()
                .enumerate()
                .map(|(i, _)| if i == 0 { "---" } else { "---:" })
                .collect();
            let _ = writeln!(out, "| {} |", seps.join(" | "));
            for row in body {
                let row: Vec<String> = row.iter().map(|c| c.replace('|', "\\|")).collect();
                let _ = writeln!(out, "| {} |", row.join(" | "));
            }
        };
        let _ = writeln!(out, "## Final iteration\n");
        table(&self.final_rows(), &mut out);
        let _ = writeln!(out, "\n## Every iteration\n");
        let rows: Vec<&SummaryRow> = self.rows.iter().collect();
        table(&rows, &mut out);
        if !self.wall.is_empty() {
            let _ = writeln!(
                out,
                "\n## Wall-clock time\n\nSums over seeds and iterations of the records' \
                 `wall_` fields, in seconds (machine-dependent, not reproducible).\n"
            );
            let _ = writeln!(out, "| {} |", WALL_HEADER.join(" | "));
            let seps: Vec<&str> = (0..WALL_HEADER.len())
                .map(|i| if i == 0 { "---" } else { "---:" })
                .collect();
            let _ = writeln!(out, "| {} |", seps.join(" | "));
            for row in &self.wall {
                let cells: Vec<String> =
                    row.cells().iter().map(|c| c.replace('|', "\\|")).collect();
                let _ = writeln!(out, "| {} |", cells.join(" | "));
            }
        }
        out
    }
}

/// `mean ± half-width` (or the mean alone) with `decimals` digits.
fn fmt_interval(i: &Interval, decimals: usize) -> String {
    match i.half_width {
        Some(h) => format!("{:.d$} ± {:.d$}", i.mean, h, d = decimals),
        None => format!("{:.d$}", i.mean, d = decimals),
    }
}

/// The methods with records, in display order: as in `experiment` (if
/// given), then the others by name.
fn method_order(
    experiment: Option<&Experiment>,
    groups: &BTreeMap<(String, usize), Vec<&IterationRecord>>,
) -> Vec<String> {
    let mut methods: Vec<String> = experiment
        .map(|e| e.arms.iter().map(|a| a.label.clone()).collect())
        .unwrap_or_default();
    let mut extra: Vec<String> = groups
        .keys()
        .map(|(m, _)| m.clone())
        .filter(|m| !methods.contains(m))
        .collect();
    extra.sort();
    extra.dedup();
    methods.extend(extra);
    methods.retain(|m| groups.keys().any(|(g, _)| g == m));
    methods
}

/// The row of method `m` at iteration `it` from its records `rs` (one per
/// seed), intervals at confidence `level`.
fn summary_row(m: &str, it: usize, rs: &[&IterationRecord], level: f64) -> SummaryRow {
    // Sort by seed so that floating-point sums are order-independent.
    let mut rs = rs.to_vec();
    rs.sort_by_key(|r| r.seed);
    let mttf: Vec<f64> = rs.iter().map(|r| r.mttf_s).collect();
    let crashes: Vec<f64> = rs.iter().map(|r| r.training_crashes as f64).collect();
    let exits: Vec<f64> = rs
        .iter()
        .map(|r| r.training_envelope_exits as f64)
        .collect();
    let completed = rs
        .iter()
        .map(|r| {
            let n = r.eval_flight_times_s.len().max(1) as f64;
            r.eval_completed as f64 / n
        })
        .sum::<f64>()
        / rs.len().max(1) as f64;
    SummaryRow {
        method: m.to_string(),
        iteration: it,
        mttf_s: mean_interval(&mttf, level),
        crashes: mean_interval(&crashes, level),
        envelope_exits: mean_interval(&exits, level),
        mean_lambda: rs.iter().map(|r| r.mean_lambda).sum::<f64>() / rs.len().max(1) as f64,
        completed_fraction: completed,
        mean_distance_m: rs
            .iter()
            .map(|r| {
                let d = &r.eval_distances_m;
                d.iter().sum::<f64>() / d.len().max(1) as f64
            })
            .sum::<f64>()
            / rs.len().max(1) as f64,
    }
}

/// The wall-clock totals of each method, then a row `all` (none without
/// methods); sums in key order, so they do not depend on record order.
fn wall_rows(methods: &[String], records: &[IterationRecord]) -> Vec<WallRow> {
    let mut wall: Vec<WallRow> = Vec::new();
    let mut total = WallRow {
        method: "all".into(),
        ..WallRow::default()
    };
    for m in methods {
        let mut row = WallRow {
            method: m.clone(),
            ..WallRow::default()
        };
        let mut rs: Vec<&IterationRecord> = records.iter().filter(|r| &r.method == m).collect();
        rs.sort_by_key(|r| (r.seed, r.iteration));
        for r in rs {
            row.add(r);
            total.add(r);
        }
        wall.push(row);
    }
    if !wall.is_empty() {
        wall.push(total);
    }
    wall
}
