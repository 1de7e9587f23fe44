//! Learning diagnostics: measured when enabled, and no other effect.

use plato_algos::{AlgoError, DiagnosticsConfig, IterationRecord, Method};
use plato_quadrotor::{Trainer, TrainerConfig};

/// 3 iterations of 2 s, diagnostics every 10 steps, one own flight of 1 s.
fn tiny(diagnostics: DiagnosticsConfig) -> TrainerConfig {
    let mut c = crate::common::tiny();
    c.diagnostics = diagnostics;
    // Labels from the teacher's plan, so the shadow-expert comparison runs.
    c.teacher.label_from_teacher_plan = true;
    c
}

fn records(config: TrainerConfig, method: Method) -> Vec<IterationRecord> {
    let mut r = Trainer::new(config, method, 4)
        .unwrap()
        .run(&mut ())
        .unwrap();
    for x in &mut r {
        x.clear_wall_times();
    }
    r
}

#[test]
fn diagnostics_measure_without_changing_the_run() {
    let mut on = DiagnosticsConfig::every(10);
    on.own_flights = 1;
    for method in [Method::Plato { lambda: 10.0 }, Method::Supervised] {
        let plain = records(tiny(DiagnosticsConfig::default()), method);
        let measured = records(tiny(on), method);
        assert!(plain.iter().all(|r| r.diagnostics.is_none()));
        for (p, m) in plain.iter().zip(&measured) {
            let d = m.diagnostics.expect("diagnostics enabled");
            // 2 s = 67 steps, every 10th: 7 samples, all labelled.
            assert_eq!(d.samples, 7, "{d:?}");
            assert!(d.label_gap.is_finite() && d.label_gap >= 0.0);
            assert!(d.teacher_gap >= 0.0);
            assert!((0.0..=1.0).contains(&d.reference_converged));
            if m.iteration == 0 {
                // No fitted learner yet.
                assert_eq!(d.learner_samples_teacher_states, 0);
                assert_eq!(d.learner_samples_own_states, 0);
            } else {
                assert_eq!(d.learner_samples_teacher_states, 7);
                assert!(d.learner_samples_own_states > 0);
                assert!(d.learner_gap_own_states > 0.0);
                assert!(d.learner_gap_teacher_states > 0.0);
                assert!(d.own_flight_time_s > 0.0 && d.own_flight_time_s <= 1.0 + 1e-9);
            }
            // Only PLATO's teacher-plan labels are compared with the shadow
            // expert MPC, from its first fitted iteration on.
            if matches!(method, Method::Plato { .. }) && m.iteration > 0 {
                assert_eq!(d.label_vs_expert_samples, 7, "{d:?}");
                assert!(d.label_vs_expert_mpc.is_finite());
                assert!(d.label_pull_samples <= d.label_vs_expert_samples);
                assert!(d.label_pull_share.is_finite());
            } else {
                assert_eq!(d.label_vs_expert_samples, 0, "{d:?}");
            }
            let mut m = m.clone();
            m.diagnostics = None;
            assert_eq!(p, &m, "diagnostics changed the run");
        }
    }
}

#[test]
fn supervised_label_is_the_expert_mpc_so_its_gap_is_small_and_teacher_gap_equal() {
    let mut config = DiagnosticsConfig::every(5);
    config.own_flights = 0;
    let r = records(tiny(config), Method::Supervised);
    for rec in &r {
        let d = rec.diagnostics.unwrap();
        // The executed controller is the label's (plus noise, which the
        // means do not see): both gaps are the same number.
        assert!((d.label_gap - d.teacher_gap).abs() < 1e-9, "{d:?}");
        assert_eq!(d.learner_samples_own_states, 0);
    }
}

#[test]
fn invalid_diagnostics_are_refused_by_name() {
    let mut bad = DiagnosticsConfig::every(10);
    bad.reference_iterations = 0;
    match Trainer::new(tiny(bad), Method::Supervised, 0) {
        Err(AlgoError::InvalidConfig { field, .. }) => {
            assert_eq!(field, "DiagnosticsConfig::reference_iterations")
        }
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}
