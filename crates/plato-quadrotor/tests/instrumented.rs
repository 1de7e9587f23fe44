//! Instrumented runs: which controller acts and which labels, step by step.

use nalgebra::SVector;
use plato_algos::{
    ActionSource, AdaptiveSolve, BetaSchedule, IterationRecord, Method, StepInfo, StepObserver,
};
use plato_policy::Policy;
use plato_quadrotor::{Trainer, TrainerConfig};

use crate::common::tiny;

/// What the observer saw at one step.
#[derive(Debug, Clone, PartialEq)]
struct Seen {
    iteration: usize,
    executed: ActionSource,
    labelled: Option<ActionSource>,
    control: SVector<f64, 4>,
    label_mean: Option<SVector<f64, 4>>,
    learner_mean: Option<SVector<f64, 4>>,
    expert_mean: Option<SVector<f64, 4>>,
    adaptive_mean: Option<SVector<f64, 4>>,
    observation: Vec<f64>,
    state: SVector<f64, 13>,
    crashed: bool,
}

#[derive(Default)]
struct Recorder(Vec<Seen>);

impl StepObserver<13, 4> for Recorder {
    fn on_step(&mut self, i: &StepInfo<'_, 13, 4>) {
        self.0.push(Seen {
            iteration: i.iteration,
            executed: i.executed,
            labelled: i.labelled,
            control: *i.control,
            label_mean: i.label_mean.copied(),
            learner_mean: i.learner_mean.copied(),
            expert_mean: i.expert_mean.copied(),
            adaptive_mean: i.adaptive_mean.copied(),
            observation: i.observation.to_vec(),
            state: *i.state,
            crashed: i.crashed,
        });
    }
}

fn run(config: TrainerConfig, method: Method, seed: u64) -> (Vec<IterationRecord>, Vec<Seen>) {
    let mut rec = Recorder::default();
    let mut t = Trainer::new(config, method, seed).unwrap();
    let records = t.run(&mut rec).unwrap();
    (records, rec.0)
}

/// Records without the wall-clock time (the only non-reproducible field).
fn comparable(mut r: Vec<IterationRecord>) -> Vec<IterationRecord> {
    for x in &mut r {
        x.clear_wall_times();
    }
    r
}

#[test]
fn supervised_executes_and_labels_the_expert_only() {
    let (records, seen) = run(tiny(), Method::Supervised, 1);
    assert_eq!(records.len(), 3);
    assert!(!seen.is_empty());
    for s in &seen {
        assert_eq!(s.executed, ActionSource::Expert);
        assert_eq!(s.labelled, Some(ActionSource::Expert));
        assert_eq!(s.label_mean, s.expert_mean);
        assert!(s.learner_mean.is_none() && s.adaptive_mean.is_none());
    }
    assert!(
        records
            .iter()
            .all(|r| r.learner_fraction == 0.0 && r.mean_teacher_kl == 0.0)
    );
}

#[test]
fn plato_never_executes_the_learner_and_labels_the_expert() {
    for adaptive in [AdaptiveSolve::Mpc, AdaptiveSolve::FirstKnot] {
        let mut config = tiny();
        config.teacher.adaptive = adaptive;
        let (records, seen) = run(config, Method::Plato { lambda: 10.0 }, 2);
        let (mut to_adaptive, mut to_expert) = (0.0, 0.0);
        for s in &seen {
            assert_ne!(s.executed, ActionSource::Learner, "{adaptive:?}");
            assert_eq!(s.labelled, Some(ActionSource::Expert), "{adaptive:?}");
            assert_eq!(s.label_mean, s.expert_mean);
            if s.iteration == 0 {
                // Unfitted learner: no prior, plain supervised step.
                assert_eq!(s.executed, ActionSource::Expert);
                assert!(s.learner_mean.is_none());
            } else {
                assert_eq!(s.executed, ActionSource::Adaptive, "{adaptive:?}");
                let l = s.learner_mean.unwrap();
                to_adaptive += (s.adaptive_mean.unwrap() - l).norm();
                to_expert += (s.expert_mean.unwrap() - l).norm();
            }
        }
        // π_λ is pulled from π* towards π_θ.
        assert!(
            to_adaptive < to_expert,
            "{adaptive:?}: {to_adaptive} vs {to_expert}"
        );
        assert_eq!(records[0].mean_teacher_kl, 0.0);
        assert!(records[1].mean_teacher_kl > 0.0);
        assert!(records.iter().all(|r| r.learner_fraction == 0.0));
    }
}

#[test]
fn dagger_with_beta_zero_executes_only_the_learner_and_labels_the_expert() {
    let method = Method::Dagger {
        schedule: BetaSchedule::Constant { beta: 0.0 },
    };
    let (records, seen) = run(tiny(), method, 3);
    for s in &seen {
        assert_eq!(s.executed, ActionSource::Learner);
        assert_eq!(s.labelled, Some(ActionSource::Expert));
        assert_eq!(s.label_mean, s.expert_mean);
        assert!(s.learner_mean.is_some());
    }
    assert!(records.iter().all(|r| r.learner_fraction == 1.0));
}

#[test]
fn dagger_one_zero_hands_over_after_the_first_iteration() {
    let method = Method::Dagger {
        schedule: BetaSchedule::OneZero,
    };
    let (records, seen) = run(tiny(), method, 4);
    for s in &seen {
        let expected = if s.iteration == 0 {
            ActionSource::Expert
        } else {
            ActionSource::Learner
        };
        assert_eq!(s.executed, expected);
        assert_eq!(s.labelled, Some(ActionSource::Expert));
    }
    assert_eq!(records[0].beta, 1.0);
    assert_eq!(records[1].beta, 0.0);
}

#[test]
fn dagger_mixes_per_step_with_probability_beta() {
    let mut config = tiny();
    config.flight_time_s = 6.0;
    let method = Method::Dagger {
        schedule: BetaSchedule::Constant { beta: 0.5 },
    };
    let (records, seen) = run(config, method, 5);
    let expert = seen
        .iter()
        .filter(|s| s.executed == ActionSource::Expert)
        .count();
    let n = seen.len();
    // Binomial(n, 1/2): within 5 standard deviations.
    let sd = (n as f64 * 0.25).sqrt();
    assert!(
        ((expert as f64) - n as f64 / 2.0).abs() < 5.0 * sd,
        "{expert} of {n}"
    );
    // Mixing is per step, not per flight: both sources occur in every iteration.
    for i in 0..3 {
        let it: Vec<_> = seen.iter().filter(|s| s.iteration == i).collect();
        assert!(it.iter().any(|s| s.executed == ActionSource::Expert));
        assert!(it.iter().any(|s| s.executed == ActionSource::Learner));
    }
    let lf: f64 = records.iter().map(|r| r.learner_fraction).sum::<f64>() / 3.0;
    assert!((lf - (n - expert) as f64 / n as f64).abs() < 1e-12);
}

#[test]
fn coaching_labels_the_adaptive_teacher() {
    for adaptive in [AdaptiveSolve::Mpc, AdaptiveSolve::FirstKnot] {
        let mut config = tiny();
        config.teacher.adaptive = adaptive;
        let method = Method::DaggerCoaching {
            schedule: BetaSchedule::Constant { beta: 0.5 },
            lambda: 10.0,
        };
        let (_, seen) = run(config, method, 6);
        for s in &seen {
            assert_ne!(s.executed, ActionSource::Adaptive);
            if s.iteration == 0 {
                assert_eq!(s.labelled, Some(ActionSource::Expert));
            } else {
                assert_eq!(s.labelled, Some(ActionSource::Adaptive), "{adaptive:?}");
                assert_eq!(s.label_mean, s.adaptive_mean);
                assert_ne!(s.adaptive_mean, s.expert_mean);
            }
        }
        assert!(
            seen.iter()
                .any(|s| s.iteration > 0 && s.executed == ActionSource::Learner)
        );
    }
}

#[test]
fn plato_with_lambda_zero_is_supervised_learning_exactly() {
    let (sup, seen_sup) = run(tiny(), Method::Supervised, 7);
    let (plato, seen_plato) = run(tiny(), Method::Plato { lambda: 0.0 }, 7);
    assert_eq!(seen_sup, seen_plato);
    let strip = |r: Vec<IterationRecord>| {
        comparable(r)
            .into_iter()
            .map(|mut x| {
                x.method = String::new();
                x
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(sup), strip(plato));
}

#[test]
fn same_seed_same_records_and_different_seed_different_flight() {
    let m = Method::Plato { lambda: 10.0 };
    let (a, sa) = run(tiny(), m, 11);
    let (b, sb) = run(tiny(), m, 11);
    assert_eq!(comparable(a), comparable(b));
    assert_eq!(sa, sb);
    let (_, sc) = run(tiny(), m, 12);
    assert_ne!(sa, sc);
}

#[test]
fn stepwise_use_matches_run_iteration() {
    let m = Method::Plato { lambda: 5.0 };
    let mut a = Trainer::new(tiny(), m, 13).unwrap();
    let mut b = Trainer::new(tiny(), m, 13).unwrap();
    let ra = a.run_iteration(&mut ()).unwrap();
    for _ in 0..10 {
        b.step(&mut ()).unwrap();
    }
    let rb = b.run_iteration(&mut ()).unwrap();
    assert_eq!(comparable(vec![ra]), comparable(vec![rb]));
    assert_eq!(a.state(), b.state());
}

#[test]
fn labels_hold_expert_precisions_and_crashes_are_reset() {
    // An untrained learner flying alone crashes; every crash is counted and
    // followed by a collision-free, finite state.
    let mut config = tiny();
    config.flight_time_s = 8.0;
    let method = Method::Dagger {
        schedule: BetaSchedule::Constant { beta: 0.0 },
    };
    let mut rec = Recorder::default();
    let mut t = Trainer::new(config, method, 8).unwrap();
    let r = t.run_iteration(&mut rec).unwrap();
    let crashes = rec.0.iter().filter(|s| s.crashed).count();
    assert!(crashes >= 1, "an untrained policy should crash within 8 s");
    assert_eq!(r.training_crashes, crashes);
    for w in rec.0.windows(2) {
        assert!(w[1].state.iter().all(|v| v.is_finite()));
        if w[0].crashed {
            // Reset: level, further along the track, at the target height.
            let (before, after) = (&w[0].state, &w[1].state);
            assert!(after[0] >= before[0] + 2.9);
            assert!((after[2] - t.config().cost.target_height_m).abs() < 1e-9);
            assert_eq!(after[3], 1.0);
        }
    }
    // The dataset holds one sample per step with a symmetric positive
    // definite precision.
    assert_eq!(t.dataset().len(), r.training_steps);
    for s in t.dataset().iter().take(50) {
        let p = s.precision;
        assert!(p.cholesky().is_some());
    }
    // Observations are those the learner saw.
    assert_eq!(
        t.dataset().observation(0).unwrap(),
        rec.0[0].observation.as_slice()
    );
    assert_eq!(t.policy().observation_dim(), 40);
}

#[test]
fn mpc_gps_resets_deterministically_and_follows_the_linearised_learner() {
    let mut config = tiny();
    config.flight_time_s = 4.0;
    let method = Method::MpcGps {
        lambda: 10.0,
        conditions: 2,
    };
    let (records, seen) = run(config, method, 9);
    assert!(records.iter().all(|r| r.learner_fraction == 0.0));
    // Episode starts (the first step of each condition) repeat exactly.
    let starts: Vec<Vec<&Seen>> = (0..3)
        .map(|i| {
            let it: Vec<&Seen> = seen.iter().filter(|s| s.iteration == i).collect();
            let half = it.len() / 2;
            vec![it[0], it[half]]
        })
        .collect();
    for later in &starts[1..] {
        for (a, b) in later.iter().zip(&starts[0]) {
            assert_eq!(a.state, b.state);
        }
    }
    // The conditions are different worlds (same start on the track's
    // tree-free lead-in): their episodes see different observations.
    let episode = |i: usize, c: usize| -> Vec<Vec<f64>> {
        let it: Vec<&Seen> = seen.iter().filter(|s| s.iteration == i).collect();
        let half = it.len() / 2;
        it[c * half..(c + 1) * half]
            .iter()
            .map(|s| s.observation.clone())
            .collect()
    };
    assert_ne!(episode(0, 0), episode(0, 1));
    for s in &seen {
        if s.iteration == 0 {
            assert_eq!(s.executed, ActionSource::Expert);
        } else {
            assert_eq!(s.executed, ActionSource::Adaptive);
            assert_eq!(s.labelled, Some(ActionSource::Adaptive));
        }
    }
    assert!(records[1].mean_teacher_kl > 0.0);
    // Stepwise use is refused for the episodic method.
    let mut t = Trainer::new(tiny(), method, 9).unwrap();
    assert!(t.step(&mut ()).is_err());
}

#[test]
fn velocity_commands_enter_the_observation_and_the_target() {
    let mut config = tiny();
    config.commands = Some(plato_quadrotor::CommandConfig::default());
    config.flight_time_s = 6.0;
    let (_, seen) = run(config, Method::Supervised, 10);
    let dim = seen[0].observation.len();
    assert_eq!(dim, 42);
    let commands: Vec<(f64, f64)> = seen
        .iter()
        .map(|s| (s.observation[dim - 2], s.observation[dim - 1]))
        .collect();
    for &(f, side) in &commands {
        assert!((1.0..=2.5).contains(&f) && side.abs() <= 1.0);
    }
    // Commands are resampled during the flight.
    assert!(commands.windows(2).any(|w| w[0] != w[1]));
}

#[test]
fn full_state_observation_has_the_local_map() {
    let mut config = tiny();
    config.observation =
        plato_quadrotor::ObservationKind::FullState(plato_quadrotor::LocalMapConfig::default());
    let (records, seen) = run(config, Method::Supervised, 11);
    assert_eq!(seen[0].observation.len(), 12 + 49);
    // Height and lateral offset are the true state's.
    let s = &seen[5];
    assert!((s.observation[0] - s.state[2]).abs() < 1e-12);
    assert!(records.iter().all(|r| r.mttf_s > 0.0));
    assert!(
        seen.iter()
            .all(|s| s.observation[12..].iter().all(|d| d.abs() <= 3.0))
    );
}

#[test]
fn trainers_and_records_can_move_across_threads() {
    fn assert_send<T: Send>() {}
    assert_send::<Trainer>();
    assert_send::<IterationRecord>();
    // A run moved into another thread gives the same records.
    let here = comparable(run(tiny(), Method::Supervised, 14).0);
    let there = std::thread::spawn(|| comparable(run(tiny(), Method::Supervised, 14).0))
        .join()
        .unwrap();
    assert_eq!(here, there);
}

/// Leaving the flight envelope is counted apart from crashes: with the
/// ceiling a few centimetres above the target height, the noisy expert
/// flight pokes through it now and then without hitting anything.
#[test]
fn envelope_exits_are_counted_apart_from_crashes() {
    let mut config = tiny();
    config.iterations = 1;
    config.flight_time_s = 6.0;
    config.envelope.max_height_m = config.cost.target_height_m + 0.02;
    let (records, seen) = run(config, Method::Supervised, 3);
    let failures = seen.iter().filter(|s| s.crashed).count();
    let r = &records[0];
    assert!(r.training_envelope_exits > 0, "{r:?}");
    assert_eq!(r.training_crashes + r.training_envelope_exits, failures);
    // The default envelope is never left by the expert in this short flight.
    let (plain, _) = run(tiny(), Method::Supervised, 3);
    assert!(plain.iter().all(|r| r.training_envelope_exits == 0));
}

/// PLATO on MPC-GPS's episodes: the same start states and worlds as MPC-GPS
/// (one per condition, each episode starting at x = 0 and ending at a crash),
/// PLATO's teacher acting and the expert labelling.
#[test]
fn plato_episodic_flies_mpc_gps_episodes_with_plato_roles() {
    let mut config = tiny();
    config.iterations = 2;
    let episodic = Method::PlatoEpisodic {
        lambda: 10.0,
        conditions: 2,
    };
    let gps = Method::MpcGps {
        lambda: 10.0,
        conditions: 2,
    };
    let (_, seen) = run(config.clone(), episodic, 4);
    let (_, seen_gps) = run(config, gps, 4);
    // Each episode starts where MPC-GPS's does.
    let starts = |s: &[Seen]| -> Vec<[f64; 3]> {
        s.iter()
            .enumerate()
            .filter(|(k, x)| *k == 0 || (x.state[0] < s[k - 1].state[0] - 0.5))
            .map(|(_, x)| [x.state[0], x.state[1], x.state[2]])
            .collect()
    };
    let a = starts(&seen);
    assert!(a.len() >= 4, "two episodes per iteration: {a:?}");
    assert_eq!(a[..2], starts(&seen_gps)[..2]);
    // Iteration 1: the adaptive teacher acts, the expert labels.
    let later: Vec<&Seen> = seen.iter().filter(|s| s.iteration == 1).collect();
    assert!(!later.is_empty());
    assert!(later.iter().all(|s| s.executed == ActionSource::Adaptive));
    assert!(
        later
            .iter()
            .all(|s| s.labelled.is_none() || s.labelled == Some(ActionSource::Expert))
    );
}
