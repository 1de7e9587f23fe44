//! The short version of `examples/custom_robot`: a robot that is not the
//! quadrotor trains PLATO, DAgger and DART through the public APIs only.

#[path = "../examples/custom_robot/robot.rs"]
mod robot;

use nalgebra::{SMatrix, SVector, Vector2};
use plato_algos::{
    ActionSource, BetaSchedule, Dagger, Dart, Failure, LoopConfig, Plato, StepInfo, StepObserver,
    Task, TaskRng, TaskTrainer,
};
use plato_dynamics::check::{DEFAULT_ABS_FLOOR, DEFAULT_EPS, check_jacobians};
use plato_ilqg::{Cost, StageExpansion};
use plato_policy::{GaussianMlp, MlpConfig, TrainConfig};
use rand::SeedableRng;
use robot::{ForestCost, ForestTask, OBS_DIM, PointMass, State};

fn tiny_loop() -> LoopConfig<TrainConfig> {
    let mut c = LoopConfig::<TrainConfig>::default();
    (c.iterations, c.flight_time_s, c.control_noise) = (2, 3.0, 0.2);
    c.teacher.horizon = 10;
    c.teacher.mpc.solver.temperature = 0.02;
    (c.fit.epochs, c.fit.step_budget) = (5, 100);
    (c.evaluation.flights, c.evaluation.max_flight_time_s) = (3, 4.0);
    c
}

fn learner() -> GaussianMlp<2> {
    let config = MlpConfig {
        hidden: vec![16],
        ..MlpConfig::default()
    };
    GaussianMlp::new(OBS_DIM, config).expect("valid network")
}

#[test]
fn plato_and_dagger_train_the_point_mass_drone() {
    let plato = TaskTrainer::new(
        ForestTask::new(7),
        learner(),
        Plato { lambda: 3.0 },
        tiny_loop(),
        7,
    );
    let records = plato.expect("valid setup").run(&mut ()).expect("trains");
    assert_eq!(records.len(), 2);
    for (i, r) in records.iter().enumerate() {
        assert_eq!(r.method, "plato(lambda=3)");
        assert_eq!(r.iteration, i);
        assert_eq!(r.training_steps, 60, "3 s at dt = 0.05 s");
        assert_eq!(r.dataset_size, 60 * (i + 1), "every step labelled");
        assert!(r.mttf_s > 0.0 && r.mttf_s <= 4.0, "{}", r.mttf_s);
        assert_eq!(r.eval_flight_times_s.len(), 3);
        assert_eq!(r.learner_fraction, 0.0, "PLATO never lets the learner act");
    }
    // Iteration 1 has a fitted learner: the teacher is pulled toward it.
    assert!(records[1].mean_teacher_kl > 0.0);

    let dagger = Dagger {
        schedule: BetaSchedule::OneZero,
    };
    let mut trainer = TaskTrainer::new(ForestTask::new(7), learner(), dagger, tiny_loop(), 7)
        .expect("valid setup");
    let records = trainer.run(&mut ()).expect("trains");
    assert_eq!(records[0].learner_fraction, 0.0, "β = 1 at iteration 0");
    assert_eq!(records[1].learner_fraction, 1.0, "β = 0 afterwards");
    assert!(
        trainer
            .state()
            .is_some_and(|x| x.iter().all(|v| v.is_finite()))
    );
}

/// Records, per training step, what DART executed and labelled.
#[derive(Default)]
struct Steps(Vec<(usize, ActionSource, Option<ActionSource>, bool)>);

impl StepObserver<4, 2> for Steps {
    fn on_step(&mut self, i: &StepInfo<'_, 4, 2>) {
        let label_is_expert = i.label_mean.is_some() && i.label_mean == i.expert_mean;
        self.0
            .push((i.iteration, i.executed, i.labelled, label_is_expert));
    }
}

#[test]
fn dart_executes_the_noisy_expert_and_labels_the_noise_free_one() {
    let mut trainer = TaskTrainer::new(
        ForestTask::new(5),
        learner(),
        Dart::<2>::new(1.0),
        tiny_loop(),
        5,
    )
    .expect("valid setup");
    assert!(trainer.method().noise().is_none(), "no noise before a fit");
    let mut steps = Steps::default();
    let records = trainer.run(&mut steps).expect("trains");
    assert_eq!(records[1].method, "dart(scale=1)");
    // The expert acts at every step and labels it with its noise-free mean.
    assert_eq!(steps.0.len(), 120);
    for (_, executed, labelled, label_is_expert) in &steps.0 {
        assert_eq!(*executed, ActionSource::Expert);
        assert_eq!(*labelled, Some(ActionSource::Expert));
        assert!(label_is_expert);
    }
    assert!(records.iter().all(|r| r.learner_fraction == 0.0));
    // After each fit the noise is the learner's error covariance: symmetric,
    // positive semi-definite and not zero.
    let noise = *trainer.method().noise().expect("fitted");
    assert!((noise - noise.transpose()).amax() < 1e-12);
    let eig = noise.symmetric_eigenvalues();
    assert!(eig.iter().all(|&e| e >= -1e-12) && eig.max() > 0.0, "{eig}");
    // A bad scale is refused with its field.
    let err = TaskTrainer::new(
        ForestTask::new(5),
        learner(),
        Dart::<2>::new(-1.0),
        tiny_loop(),
        5,
    )
    .expect_err("negative scale");
    assert!(err.to_string().contains("Method::Dart::scale"), "{err}");
}

#[test]
fn a_learner_of_the_wrong_size_is_refused() {
    let wrong = GaussianMlp::<2>::new(OBS_DIM + 1, MlpConfig::default()).expect("valid network");
    let err = TaskTrainer::new(
        ForestTask::new(1),
        wrong,
        Plato { lambda: 1.0 },
        tiny_loop(),
        1,
    )
    .expect_err("observation lengths differ");
    assert!(err.to_string().contains("observation_dim"), "{err}");
}

#[test]
fn the_robot_jacobians_match_finite_differences() {
    let states = [
        State::new(0.0, 0.0, 2.0, 0.0),
        State::new(3.0, -1.5, 1.0, 0.7),
        State::new(10.0, 2.0, -0.5, -1.0),
    ];
    for (i, x) in states.iter().enumerate() {
        let u = SVector::<f64, 2>::new(0.5 * i as f64, -1.0);
        let report = check_jacobians(&PointMass, x, &u, DEFAULT_EPS, DEFAULT_ABS_FLOOR)
            .expect("valid check");
        assert!(report.max_error() < 1e-6, "{report:?}");
    }
}

#[test]
fn the_robot_cost_gradient_matches_finite_differences() {
    let task = ForestTask::new(3);
    let cost: ForestCost<'_> = task.cost(&State::zeros());
    // Points near trunks, so the hinge is active.
    let mut near = Vec::new();
    task.forest().for_each_near(20.0, 10.0, |d| {
        near.push(State::new(
            d.centre.x + d.radius + 0.5,
            d.centre.y + 0.1,
            1.5,
            0.3,
        ))
    });
    assert!(!near.is_empty(), "the forest has trunks near x = 20 m");
    let u = SVector::<f64, 2>::new(0.3, -0.2);
    let mut active = 0;
    for x in near {
        let mut e = StageExpansion::<4, 2>::zeros();
        let l = cost.stage_expansion(0, &x, &u, &mut e);
        assert!((l - cost.stage_cost(0, &x, &u)).abs() < 1e-12);
        if task.forest().clearance(&Vector2::new(x[0], x[1]), 2.0) < 0.6 {
            active += 1;
        }
        let h = 1e-6;
        for k in 0..4 {
            let mut dx = SMatrix::<f64, 4, 1>::zeros();
            dx[k] = h;
            let fd =
                (cost.stage_cost(0, &(x + dx), &u) - cost.stage_cost(0, &(x - dx), &u)) / (2.0 * h);
            assert!(
                (fd - e.lx[k]).abs() < 1e-5 * (1.0 + fd.abs()),
                "lx[{k}] {fd} vs {}",
                e.lx[k]
            );
        }
        for k in 0..2 {
            let mut du = SVector::<f64, 2>::zeros();
            du[k] = h;
            let fd =
                (cost.stage_cost(0, &x, &(u + du)) - cost.stage_cost(0, &x, &(u - du))) / (2.0 * h);
            assert!((fd - e.lu[k]).abs() < 1e-6, "lu[{k}]");
        }
    }
    assert!(active > 0, "some test points are within the hinge");
}

#[test]
fn a_trunk_contact_is_a_crash_and_the_corridor_edge_an_envelope_exit() {
    let mut task = ForestTask::new(3);
    let mut trunk = None;
    task.forest().for_each_near(30.0, 5.0, |d| trunk = Some(*d));
    let trunk = trunk.expect("a trunk near x = 30 m");
    let inside = State::new(trunk.centre.x, trunk.centre.y, 2.0, 0.0);
    assert_eq!(task.failure(&inside), Some(Failure::Crash));
    let out = State::new(1.0, 5.5, 2.0, 0.0);
    assert_eq!(task.failure(&out), Some(Failure::LeftEnvelope));
    let mut rng = TaskRng::seed_from_u64(0);
    let x = task.respawn(&inside, &mut rng).expect("a free spot");
    assert!(x[0] >= inside[0] + 5.0 && task.failure(&x).is_none());
}
