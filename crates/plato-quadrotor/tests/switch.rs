//! A change of world during training (the switching experiment).

use plato_algos::{AlgoError, Method, StepInfo, StepObserver};
use plato_quadrotor::{
    EvalConfig, TaskCostConfig, Trainer, TrainerConfig, WorldSwitch, evaluate_policy,
};
use plato_world::{CanyonConfig, ForestConfig, WorldConfig};

/// Canyon at 6 m/s for iteration 0, forest at 2 m/s from iteration 1.
fn switching() -> TrainerConfig {
    let mut c = TrainerConfig {
        iterations: 3,
        flight_time_s: 2.0,
        world: WorldConfig::Canyon(CanyonConfig::default()),
        cost: TaskCostConfig::canyon(),
        evaluation: EvalConfig {
            flights: 2,
            max_flight_time_s: 2.0,
            ..EvalConfig::default()
        },
        switch: Some(WorldSwitch {
            at_iteration: 1,
            world: WorldConfig::Forest(ForestConfig::default()),
            cost: TaskCostConfig::forest(),
        }),
        ..TrainerConfig::quick()
    };
    c.training.epochs = 5;
    c
}

/// First state and speed seen in each iteration.
#[derive(Default)]
struct Starts(Vec<(usize, f64, f64)>);

impl StepObserver<13, 4> for Starts {
    fn on_step(&mut self, i: &StepInfo<'_, 13, 4>) {
        if i.step == 0 {
            let v = nalgebra::Vector3::new(i.state[7], i.state[8], i.state[9]);
            self.0.push((i.iteration, i.state[0], v.norm()));
        }
    }
}

#[test]
fn the_flight_moves_to_the_new_world_and_task_at_the_switch() {
    let mut starts = Starts::default();
    let mut t = Trainer::new(switching(), Method::Supervised, 7).unwrap();
    let records = t.run(&mut starts).unwrap();
    assert_eq!(records.len(), 3);
    let (_, x0, v0) = starts.0[0];
    let (_, x1, v1) = starts.0[1];
    let (_, x2, _) = starts.0[2];
    // Iteration 0 starts the canyon flight at 6 m/s; iteration 1 a new
    // forest flight at its start at 2 m/s; iteration 2 continues it.
    assert!((v0 - 6.0).abs() < 1e-9, "{v0}");
    assert!((v1 - 2.0).abs() < 1e-9, "{v1}");
    assert!(
        x1 < x0 + 1.0,
        "the forest flight starts near x = 0: {x0} {x1}"
    );
    assert!(
        x2 > x1 + 2.0,
        "iteration 2 continues the forest flight: {x1} {x2}"
    );
    // The first iteration is the canyon run without any switch.
    let mut plain = switching();
    plain.switch = None;
    let mut p = Trainer::new(plain, Method::Supervised, 7)
        .unwrap()
        .run(&mut ())
        .unwrap();
    let mut a = records[0].clone();
    a.clear_wall_times();
    p[0].clear_wall_times();
    assert_eq!(a, p[0]);
}

#[test]
fn each_iteration_is_evaluated_in_its_own_world() {
    let config = switching();
    let mut t = Trainer::new(config.clone(), Method::Supervised, 3).unwrap();
    t.run(&mut ()).unwrap();
    let policy = t.policy();
    let forest = TrainerConfig {
        world: WorldConfig::Forest(ForestConfig::default()),
        cost: TaskCostConfig::forest(),
        switch: None,
        ..config.clone()
    };
    let canyon = TrainerConfig {
        switch: None,
        ..config.clone()
    };
    assert_eq!(
        evaluate_policy(policy, &config, 3, 2).unwrap(),
        evaluate_policy(policy, &forest, 3, 2).unwrap()
    );
    assert_eq!(
        evaluate_policy(policy, &config, 3, 0).unwrap(),
        evaluate_policy(policy, &canyon, 3, 0).unwrap()
    );
    assert_eq!(config.for_iteration(0).world, config.world);
    assert_eq!(config.for_iteration(1).world, forest.world);
}

#[test]
fn a_switch_outside_the_run_is_refused_by_name() {
    for at in [0, 3] {
        let mut c = switching();
        if let Some(s) = c.switch.as_mut() {
            s.at_iteration = at;
        }
        match Trainer::new(c, Method::Supervised, 0) {
            Err(AlgoError::InvalidConfig { field, .. }) => {
                assert_eq!(field, "WorldSwitch::at_iteration")
            }
            other => panic!("at {at}: expected InvalidConfig, got {other:?}"),
        }
    }
}
