//! The learning diagnostics of a run (plato-algos'
//! [`DiagnosticsReport`](plato_algos::DiagnosticsReport), present in records
//! when the trainer measured them) as a Markdown table: means over seeds per
//! method and iteration.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use plato_algos::IterationRecord;

/// A Markdown section with one row per (method, iteration) of the records
/// that carry diagnostics, methods in `order` (others after, by name);
/// `None` if no record carries any.
pub fn diagnostics_markdown(order: &[String], records: &[IterationRecord]) -> Option<String> {
    let mut groups: BTreeMap<(usize, String, usize), Vec<&IterationRecord>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.diagnostics.is_some()) {
        let rank = order
            .iter()
            .position(|m| *m == r.method)
            .unwrap_or(order.len());
        groups
            .entry((rank, r.method.clone(), r.iteration))
            .or_default()
            .push(r);
    }
    if groups.is_empty() {
        return None;
    }
    let mut out = String::from(
        "\n## Learning diagnostics\n\nMeans over seeds of the trainer's diagnostics \
         (plato-algos `DiagnosticsReport`; gaps are distances between mean motor-speed \
         vectors in rad/s; the learner is the one the iteration's teacher was pulled \
         toward, before the iteration's fit; `-` where not measured).\n\n\
         | method | iteration | seeds | label gap | teacher gap | learner gap, teacher states | \
         learner gap, own states | own flight (s) | label vs expert MPC | pull share | \
         precision ratio |\n\
         | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n",
    );
    for ((_, method, iteration), rs) in &groups {
        let ds: Vec<_> = rs.iter().filter_map(|r| r.diagnostics).collect();
        let mean = |f: &dyn Fn(&plato_algos::DiagnosticsReport) -> Option<f64>, d: usize| {
            let xs: Vec<f64> = ds.iter().filter_map(f).collect();
            if xs.is_empty() {
                "-".to_string()
            } else {
                format!("{:.d$}", xs.iter().sum::<f64>() / xs.len() as f64)
            }
        };
        let some_if = |n: usize, v: f64| (n > 0).then_some(v);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            method.replace('|', "\\|"),
            iteration,
            ds.len(),
            mean(&|d| some_if(d.samples, d.label_gap), 1),
            mean(&|d| some_if(d.samples, d.teacher_gap), 1),
            mean(
                &|d| some_if(
                    d.learner_samples_teacher_states,
                    d.learner_gap_teacher_states
                ),
                1
            ),
            mean(
                &|d| some_if(d.learner_samples_own_states, d.learner_gap_own_states),
                1
            ),
            mean(
                &|d| some_if(d.learner_samples_own_states, d.own_flight_time_s),
                1
            ),
            mean(
                &|d| some_if(d.label_vs_expert_samples, d.label_vs_expert_mpc),
                1
            ),
            mean(&|d| some_if(d.label_pull_samples, d.label_pull_share), 2),
            mean(
                &|d| some_if(d.label_vs_expert_samples, d.label_precision_ratio),
                2
            ),
        );
    }
    Some(out)
}
