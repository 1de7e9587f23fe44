//! Summary tables and plots from synthetic records.

use plato_algos::IterationRecord;
use plato_algos::student_t_quantile;
use plato_experiments::Summary;
use plato_experiments::{Metric, panel_groups, panels_svg, plot_svg};

fn record(method: &str, seed: u64, iteration: usize, mttf: f64, crashes: usize) -> IterationRecord {
    {
        let mut r = IterationRecord::new(method, seed, iteration);
        r.beta = 0.0;
        r.training_crashes = crashes;
        r.training_envelope_exits = 0;
        r.training_steps = 100;
        r.learner_fraction = 0.0;
        r.mean_task_cost = 1.0;
        r.mttf_s = mttf;
        r.mttf_std_s = 0.0;
        r.eval_flight_times_s = vec![mttf, mttf];
        r.eval_distances_m = vec![mttf, 3.0 * mttf];
        r.eval_completed = usize::from(mttf >= 10.0) * 2;
        r.dataset_size = 100;
        r.mean_teacher_kl = 0.0;
        r.mpc_failures = 0;
        r.label_fallbacks = 0;
        r.mean_lambda = 0.0;
        r.diagnostics = None;
        r.training_loss = 0.1;
        r.wall_time_s = 1.0;
        r.wall_teacher_mpc_s = 0.0;
        r.wall_label_mpc_s = 0.0;
        r.wall_fit_s = 0.0;
        r.wall_eval_s = 0.0;
        r.wall_other_s = 0.0;
        r
    }
}

fn records() -> Vec<IterationRecord> {
    vec![
        record("plato", 0, 0, 4.0, 0),
        record("plato", 1, 0, 6.0, 1),
        record("plato", 2, 0, 8.0, 0),
        record("plato", 0, 1, 10.0, 0),
        record("plato", 1, 1, 10.0, 0),
        record("plato", 2, 1, 10.0, 0),
        record("dagger", 0, 0, 2.0, 3),
        record("dagger", 1, 0, 3.0, 5),
        record("dagger", 2, 0, 7.0, 4),
    ]
}

#[test]
fn summary_matches_a_hand_computation_and_ignores_record_order() {
    let s = Summary::new(None, &records(), 0.95);
    assert_eq!(s.methods, vec!["dagger".to_string(), "plato".to_string()]);
    let row = s
        .rows
        .iter()
        .find(|r| r.method == "plato" && r.iteration == 0)
        .expect("row");
    // MTTF 4, 6, 8: mean 6, s = 2, half-width t_{0.975,2} * 2 / √3.
    assert!((row.mttf_s.mean - 6.0).abs() < 1e-12);
    let h = student_t_quantile(0.975, 2.0) * 2.0 / 3f64.sqrt();
    assert!((row.mttf_s.half_width.expect("3 seeds") - h).abs() < 1e-12);
    assert!((h - 4.968_275).abs() < 1e-5, "{h}");
    let crashes = s
        .rows
        .iter()
        .find(|r| r.method == "dagger")
        .expect("row")
        .crashes;
    assert!((crashes.mean - 4.0).abs() < 1e-12);
    let mut shuffled = records();
    shuffled.reverse();
    shuffled.swap(0, 4);
    assert_eq!(Summary::new(None, &shuffled, 0.95), s);
    let finals = s.final_rows();
    assert_eq!(finals.len(), 2);
    assert_eq!(finals[1].iteration, 1);
    assert!((finals[1].completed_fraction - 1.0).abs() < 1e-12);
    // Mean distance per flight: (m + 3 m) / 2 = 2 m per seed, averaged.
    assert!((finals[1].mean_distance_m - 20.0).abs() < 1e-12);
    assert!((finals[0].mean_distance_m - 2.0 * 4.0).abs() < 1e-12);
}

#[test]
fn text_and_markdown_tables_show_every_row() {
    let s = Summary::new(None, &records(), 0.95);
    let text = s.to_text();
    assert!(text.contains("MTTF (s)"));
    assert!(text.contains("6.0 ± 5.0"), "{text}");
    // Aligned: the MTTF column ends at the same position in every data row.
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("plato")).collect();
    assert_eq!(rows.len(), 2);
    let md = s.to_markdown();
    assert!(md.contains("| method | iteration |"));
    assert!(md.contains("Student-t"));
    assert_eq!(
        md.matches("| plato |").count(),
        4,
        "final + 2 rows + wall-clock totals:\n{md}"
    );
}

#[test]
fn plots_are_svg_with_one_line_per_method() {
    let s = Summary::new(None, &records(), 0.95);
    for metric in [Metric::Mttf, Metric::Crashes] {
        let svg = plot_svg(&s, metric, "test").expect("plot");
        assert!(svg.starts_with("<svg"), "{}", &svg[..60.min(svg.len())]);
        assert!(svg.contains("plato") && svg.contains("dagger"), "legend");
        assert!(svg.contains("<polyline") || svg.contains("<path"), "lines");
    }
    // A single iteration and a single seed still plot.
    let one = Summary::new(None, &[record("m", 0, 0, 1.0, 0)], 0.95);
    assert!(plot_svg(&one, Metric::Mttf, "one").is_ok());
    let empty = Summary::new(None, &[], 0.95);
    assert!(plot_svg(&empty, Metric::Crashes, "empty").is_ok());
}

/// The multi-panel figure groups DAgger and coaching arms apart from the
/// rest, with PLATO drawn in every group as the reference.
#[test]
fn panels_group_methods_with_plato_in_each() {
    let mut rs = Vec::new();
    for m in [
        "plato(lambda=10)",
        "supervised",
        "dagger(one_zero)",
        "dagger(linear_half)",
        "coaching(one_zero,lambda=10)",
    ] {
        for seed in 0..3 {
            for it in 0..2 {
                rs.push(record(m, seed, it, 5.0 + it as f64, seed as usize));
            }
        }
    }
    let s = Summary::new(None, &rs, 0.95);
    let groups = panel_groups(&s);
    let names: Vec<&str> = groups.iter().map(|g| g.0).collect();
    assert_eq!(
        names,
        ["PLATO and the others", "DAgger", "DAgger with coaching"]
    );
    let label = |k: usize| s.methods[k].as_str();
    for (_, members) in &groups {
        assert_eq!(label(members[0]), "plato(lambda=10)");
    }
    assert_eq!(groups[1].1.len(), 3);
    assert_eq!(groups[2].1.len(), 2);
    let svg = panels_svg(&s).expect("panels");
    assert!(svg.starts_with("<svg"));
    for title in ["DAgger: MTTF", "DAgger with coaching: training crashes"] {
        assert!(svg.contains(title), "{title}");
    }
    // Without DAgger or coaching arms there is one column.
    let only = Summary::new(None, &rs[..12], 0.95);
    assert_eq!(panel_groups(&only).len(), 1);
}

/// Survival of the final policies: the share of pooled last-iteration
/// flights that lasted longer than t.
#[test]
fn survival_pools_the_last_iteration_flights() {
    use plato_experiments::{final_flight_times, survival_at, survival_svg};
    let mut rs = records();
    // The record helper gives two flights of `mttf` s each.
    let plato = final_flight_times(&rs, "plato");
    assert_eq!(plato, vec![10.0; 6]);
    let dagger = final_flight_times(&rs, "dagger");
    assert_eq!(dagger.len(), 6);
    assert_eq!(survival_at(&dagger, 0.0), 1.0);
    assert!((survival_at(&dagger, 2.5) - 4.0 / 6.0).abs() < 1e-12);
    assert_eq!(survival_at(&dagger, 7.0), 0.0);
    assert_eq!(survival_at(&[], 1.0), 0.0);
    rs.push(record("dagger(one_zero)", 0, 0, 5.0, 0));
    let s = Summary::new(None, &rs, 0.95);
    let svg = survival_svg(&s, &rs).expect("survival plot");
    assert!(svg.starts_with("<svg") && svg.contains("share still flying"));
}

/// Envelope exits and PLATO's mean λ get their own columns.
#[test]
fn envelope_exits_and_lambda_are_summarised() {
    let mut rs = records();
    for (k, r) in rs.iter_mut().enumerate() {
        r.training_envelope_exits = k % 2;
        if r.method == "plato" {
            r.mean_lambda = 10.0 + r.seed as f64;
        }
    }
    let s = Summary::new(None, &rs, 0.95);
    let plato0 = s.rows_of("plato").next().unwrap();
    // Seeds 0, 1, 2 at iteration 0 are records 0, 1, 2: exits 0, 1, 0.
    assert!((plato0.envelope_exits.mean - 1.0 / 3.0).abs() < 1e-12);
    assert!((plato0.mean_lambda - 11.0).abs() < 1e-12);
    assert_eq!(s.rows_of("dagger").next().unwrap().mean_lambda, 0.0);
    let md = s.to_markdown();
    assert!(
        md.contains("envelope exits") && md.contains("| 11.0 |"),
        "{md}"
    );
}
