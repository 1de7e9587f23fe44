//! The claims as text and Markdown: the full table with evidence, the
//! compact per-experiment table, and the report of one folder.

use std::fmt::Write as _;

use super::{ClaimResult, ClaimsReport, Comparison, Verdict};
use crate::records::JSONL_FILE;

/// Escapes `|` and newlines for a Markdown table cell.
fn esc(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The comparison label, or `-` for a one-sample claim or N/A.
fn comparison_label(r: &ClaimResult) -> &'static str {
    r.comparison.map_or("-", Comparison::label)
}

/// A Markdown table of `results`, one row each: claim id, claim, subject,
/// the four-way comparison (`-` for one-sample claims), the verdict
/// (whether the claim holds), evidence (`|` escaped).
pub fn markdown_table(results: &[ClaimResult]) -> String {
    let mut out = String::from("| # | claim | subject | comparison | verdict | evidence |\n");
    out.push_str("|---:|---|---|---|---|---|\n");
    for r in results {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | **{}** | {} |",
            r.id(),
            esc(&r.name),
            esc(&r.subjects()),
            comparison_label(r),
            r.verdict.label(),
            esc(&r.evidence)
        );
    }
    out
}

/// Short name of a claim for [`comparison_table`].
fn short_name(r: &ClaimResult) -> &'static str {
    match (r.claim, r.part) {
        (1, _) => "under 1 failure / 2 min",
        (2, _) => "failures rise as beta drops",
        (3, _) => "final MTTF better or comparable",
        (4, _) => "learns faster (MTTF area)",
        (5, Some('a')) => "after the switch: under 1 failure / 2 min",
        (5, _) => "after the switch: fewer failures",
        (6, _) => "lambda works (vs the best)",
        (7, _) => "observation beats full state",
        (8, _) => "beats MPC-GPS",
        (9, _) => "fewer training failures",
        _ => "claim",
    }
}

/// One cell of [`comparison_table`]: the comparison (or, for a one-sample
/// claim or N/A, the verdict), with ` ✓` when the claim holds.
fn cell(r: &ClaimResult) -> String {
    let what = match (r.comparison, r.verdict) {
        (_, Verdict::NotApplicable) => "N/A",
        (Some(c), _) => c.label(),
        (None, v) => v.label(),
    };
    if r.holds() {
        format!("{what} ✓")
    } else {
        what.to_string()
    }
}

/// A compact Markdown table of one experiment's `results` for the docs: a
/// row per claim and subject (`3 final MTTF better or comparable:
/// plato(lambda=10)`), a column per reference arm (plus `alone` for the
/// one-sample claims), cells BETTER / LEVEL / WORSE / INCONCLUSIVE (PASS /
/// FAIL / INCONCLUSIVE for one-sample claims, N/A), marked ` ✓` where the
/// claim holds; empty where the row does not compare with that arm.
pub fn comparison_table(results: &[ClaimResult]) -> String {
    let alone = "alone".to_string();
    let mut columns: Vec<&String> = Vec::new();
    let mut rows: Vec<(String, Vec<&ClaimResult>)> = Vec::new();
    for r in results {
        let col = r.against.as_ref().unwrap_or(&alone);
        if !columns.contains(&col) {
            columns.push(col);
        }
        let row = format!("{} {}: {}", r.id(), short_name(r), r.subject);
        match rows.iter_mut().find(|(k, _)| *k == row) {
            Some((_, rs)) => rs.push(r),
            None => rows.push((row, vec![r])),
        }
    }
    if columns.contains(&&alone) {
        columns.retain(|c| **c != alone);
        columns.insert(0, &alone);
    }
    let mut out = String::from("| claim |");
    for c in &columns {
        let _ = write!(out, " {} |", esc(c));
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(columns.len()));
    out.push('\n');
    for (row, rs) in &rows {
        let _ = write!(out, "| {} |", esc(row));
        for c in &columns {
            let hit = rs
                .iter()
                .find(|r| r.against.as_ref().unwrap_or(&alone) == *c);
            let _ = write!(out, " {} |", hit.map(|r| cell(r)).unwrap_or_default());
        }
        out.push('\n');
    }
    out
}

impl ClaimsReport {
    /// Number of results with `verdict`.
    pub fn count(&self, verdict: Verdict) -> usize {
        self.results.iter().filter(|r| r.verdict == verdict).count()
    }

    /// Number of results whose comparison is `comparison`.
    pub fn count_comparison(&self, comparison: Comparison) -> usize {
        self.results
            .iter()
            .filter(|r| r.comparison == Some(comparison))
            .count()
    }

    /// `claims: 7 PASS, 1 FAIL, 0 INCONCLUSIVE, 0 N/A; comparisons: 3
    /// BETTER, …`.
    pub fn tally(&self) -> String {
        let verdicts = Verdict::ALL
            .iter()
            .map(|v| format!("{} {}", self.count(*v), v.label()))
            .collect::<Vec<_>>()
            .join(", ");
        let comparisons = Comparison::ALL
            .iter()
            .map(|c| format!("{} {}", self.count_comparison(*c), c.label()))
            .collect::<Vec<_>>()
            .join(", ");
        format!("claims: {verdicts}; comparisons: {comparisons}")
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
        if let Some(p) = &self.options.primary {
            notes.push(format!("the PLATO arm was chosen by label: {p}"));
        }
        notes
    }

    fn rules(&self) -> String {
        format!(
            "95 % Student-t intervals over seeds, differences paired by seed; comparisons \
             BETTER / LEVEL / WORSE / INCONCLUSIVE with a non-inferiority margin of {:.0} % of \
             the reference arm's mean; failures = crashes + envelope exits",
            self.options.margin_fraction() * 100.0
        )
    }

    /// A plain-text report: one block per result (verdict, comparison,
    /// claim, subjects, evidence), then a tally.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "claims of Kahn et al. 2017 (Sec. VI) for {} ({} records in {}; methods from {}); {}:",
            self.name,
            self.records,
            self.dir.display(),
            self.config_file.display(),
            self.rules()
        );
        for note in self.notes() {
            let _ = writeln!(out, "note: {note}");
        }
        for r in &self.results {
            let _ = writeln!(
                out,
                "\n{:<12} {:<12} {}. {} [{}]",
                r.verdict.label(),
                comparison_label(r),
                r.id(),
                r.name,
                r.subjects()
            );
            let _ = writeln!(out, "{:25} {}", "", r.evidence);
        }
        if self.results.is_empty() {
            let _ = writeln!(out, "\nno claim applies to these methods");
        }
        let _ = writeln!(out, "\n{}", self.tally());
        out
    }

    /// A Markdown document: a title, how to read it, the compact table,
    /// the full table, the tally.
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "# Claims: {}\n", self.name);
        let _ = writeln!(
            out,
            "The paper's claims (Kahn et al., ICRA 2017, Section VI) tested on {} records \
             (methods from `{}`): {}. Intervals are `mean [lower, upper]`; MTTFs show the share \
             of evaluation flights that reached the cap. A comparison is BETTER if the interval \
             of the paired difference is above 0, else LEVEL if it lies above minus the margin, \
             else WORSE if it lies below 0, else INCONCLUSIVE (the sign is flipped where lower is \
             better); the verdict says whether the claim holds (✓ in the compact table). \
             Definitions: `plato_experiments::claims` module documentation.\n",
            self.records,
            self.config_file
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
            self.rules()
        );
        for note in self.notes() {
            let _ = writeln!(out, "Note: {note}.\n");
        }
        if self.results.is_empty() {
            let _ = writeln!(out, "No claim applies to these methods.");
        } else {
            out.push_str(&comparison_table(&self.results));
            out.push('\n');
            out.push_str(&markdown_table(&self.results));
        }
        let _ = writeln!(out, "\n{}.", self.tally());
        out
    }
}
