//! Configuration validation and serialisation.

use plato_algos::{AlgoError, BetaSchedule, IterationRecord, Method};
use plato_quadrotor::{
    CommandConfig, LocalMapConfig, ObservationKind, TaskCostConfig, Trainer, TrainerConfig,
};
use plato_world::{CanyonConfig, WorldConfig};

/// Asserts that `config` is rejected with an error naming `field`.
fn rejects(config: &TrainerConfig, field: &str) {
    let err = config.validate().expect_err(field);
    let msg = err.to_string();
    assert!(msg.contains(field), "error `{msg}` does not name `{field}`");
    assert!(matches!(err, AlgoError::InvalidConfig { .. }));
    // The trainer refuses it too, without panicking.
    assert!(Trainer::new(config.clone(), Method::Supervised, 0).is_err());
}

#[test]
fn presets_are_valid() {
    for c in [
        TrainerConfig::default(),
        TrainerConfig::quick(),
        TrainerConfig::forest_laser(),
        TrainerConfig::forest_camera(),
    ] {
        c.validate().unwrap();
    }
    let canyon = TrainerConfig {
        world: WorldConfig::Canyon(CanyonConfig::default()),
        cost: TaskCostConfig::canyon(),
        ..TrainerConfig::default()
    };
    canyon.validate().unwrap();
    TaskCostConfig::forest().validate().unwrap();
}

#[test]
fn invalid_fields_are_named_with_their_range() {
    let base = TrainerConfig::quick();
    let mut c = base.clone();
    c.iterations = 0;
    rejects(&c, "TrainerConfig::iterations");
    let mut c = base.clone();
    c.flight_time_s = f64::NAN;
    rejects(&c, "TrainerConfig::flight_time_s");
    let mut c = base.clone();
    c.cost.d_safe_m = -0.1;
    rejects(&c, "TaskCostConfig::d_safe_m");
    let mut c = base.clone();
    c.cost.hinge_width_m = 0.0;
    rejects(&c, "TaskCostConfig::hinge_width_m");
    let mut c = base.clone();
    c.cost.control_weight = 0.0;
    rejects(&c, "TaskCostConfig::control_weight");
    let mut c = base.clone();
    c.cost.obstacle_weight = f64::INFINITY;
    rejects(&c, "TaskCostConfig::obstacle_weight");
    let mut c = base.clone();
    c.cost.target_height_m = 0.0;
    rejects(&c, "TaskCostConfig::target_height_m");
    let mut c = base.clone();
    c.teacher.horizon = 0;
    rejects(&c, "TeacherConfig::horizon");
    let mut c = base.clone();
    c.teacher.mpc.solver.temperature = -1.0;
    rejects(&c, "TeacherConfig::mpc");
    let mut c = base.clone();
    c.teacher.label_iterations = 0;
    rejects(&c, "TeacherConfig::label_iterations");
    let mut c = base.clone();
    c.noise.control_rad_s = -1.0;
    rejects(&c, "NoiseConfig::control_rad_s");
    let mut c = base.clone();
    c.noise.proprioceptive.linear_velocity = f64::NAN;
    rejects(&c, "NoiseConfig::proprioceptive::linear_velocity");
    let mut c = base.clone();
    c.evaluation.flights = 0;
    rejects(&c, "EvalConfig::flights");
    let mut c = base.clone();
    c.evaluation.max_flight_time_s = 0.0;
    rejects(&c, "EvalConfig::max_flight_time_s");
    let mut c = base.clone();
    c.reset.clearance_m = 0.0;
    rejects(&c, "ResetConfig::clearance_m");
    let mut c = base.clone();
    c.envelope.max_height_m = 1.0;
    rejects(&c, "FlightEnvelope::max_height_m");
    let mut c = base.clone();
    c.commands = Some(CommandConfig {
        forward_min_m_s: 2.0,
        forward_max_m_s: 1.0,
        ..CommandConfig::default()
    });
    rejects(&c, "CommandConfig::forward_max_m_s");
    let mut c = base.clone();
    c.observation = ObservationKind::FullState(LocalMapConfig {
        cells: 4,
        ..LocalMapConfig::default()
    });
    rejects(&c, "LocalMapConfig::cells");
    let mut c = base.clone();
    c.training.learning_rate = 0.0;
    rejects(&c, "TrainerConfig::training");
    let mut c = base.clone();
    c.policy.hidden = vec![0];
    rejects(&c, "TrainerConfig::policy");
    let mut c = base.clone();
    c.quadrotor.mass = -1.0;
    rejects(&c, "TrainerConfig::quadrotor");
    let mut c = base;
    if let WorldConfig::Forest(f) = &mut c.world {
        f.radius = -1.0;
    }
    rejects(&c, "TrainerConfig::world");
    // The message states the allowed range.
    let mut c = TrainerConfig::quick();
    c.cost.d_safe_m = 11.0;
    let msg = c.validate().unwrap_err().to_string();
    assert!(msg.contains("[0, 10] m"), "{msg}");
}

#[test]
fn invalid_methods_are_rejected_by_the_trainer() {
    for (m, field) in [
        (Method::Plato { lambda: -1.0 }, "Method::Plato::lambda"),
        (
            Method::DaggerCoaching {
                schedule: BetaSchedule::OneZero,
                lambda: f64::NAN,
            },
            "Method::DaggerCoaching::lambda",
        ),
        (
            Method::Dagger {
                schedule: BetaSchedule::Constant { beta: 2.0 },
            },
            "Method::Dagger::schedule::Constant::beta",
        ),
        (
            Method::MpcGps {
                lambda: 1.0,
                conditions: 100,
            },
            "Method::MpcGps::conditions",
        ),
    ] {
        let err = Trainer::new(TrainerConfig::quick(), m, 0).unwrap_err();
        assert!(err.to_string().contains(field), "{err}");
    }
}

#[test]
fn trainer_config_round_trips_through_json_and_toml() {
    let mut c = TrainerConfig::quick();
    c.commands = Some(CommandConfig::default());
    c.cost.d_safe_m = 0.7;
    let json = serde_json::to_string(&c).unwrap();
    let back: TrainerConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, c);
    let text = toml::to_string(&c).unwrap();
    let back: TrainerConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, c);
    // Without commands (None is omitted in TOML).
    let c = TrainerConfig::default();
    let back: TrainerConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn partial_files_take_defaults_and_unknown_fields_are_rejected() {
    let c: TrainerConfig = toml::from_str(
        "iterations = 3\nflight_time_s = 10.0\n[evaluation]\nflights = 2\n[cost]\nd_safe_m = 0.6\n",
    )
    .unwrap();
    assert_eq!(c.iterations, 3);
    assert_eq!(c.evaluation.flights, 2);
    assert_eq!(c.evaluation.max_flight_time_s, 60.0);
    assert_eq!(c.cost.d_safe_m, 0.6);
    assert_eq!(c.cost.velocity_weight, 1e3);
    c.validate().unwrap();
    let err = toml::from_str::<TrainerConfig>("iterations = 3\nbogus = 1\n").unwrap_err();
    assert!(err.to_string().contains("bogus"), "{err}");
    let err = toml::from_str::<TrainerConfig>("[cost]\nd_saf_m = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("d_saf_m"), "{err}");
    let err = serde_json::from_str::<TaskCostConfig>(r#"{"weight": 1}"#).unwrap_err();
    assert!(err.to_string().contains("weight"), "{err}");
}

#[test]
fn methods_read_from_toml() {
    #[derive(serde::Deserialize)]
    struct File {
        method: Method,
    }
    let read = |s: &str| toml::from_str::<File>(s).map(|f| f.method);
    assert_eq!(
        read("[method]\nkind = \"plato\"\nlambda = 10.0\n").unwrap(),
        Method::Plato { lambda: 10.0 }
    );
    assert_eq!(
        read("[method]\nkind = \"supervised\"\n").unwrap(),
        Method::Supervised
    );
    assert_eq!(
        read("[method]\nkind = \"dagger\"\nschedule = \"one_zero\"\n").unwrap(),
        Method::Dagger {
            schedule: BetaSchedule::OneZero
        }
    );
    assert_eq!(
        read("[method]\nkind = \"dagger_coaching\"\nlambda = 1.0\nschedule = { constant = { beta = 0.25 } }\n")
            .unwrap(),
        Method::DaggerCoaching {
            schedule: BetaSchedule::Constant { beta: 0.25 },
            lambda: 1.0
        }
    );
    assert_eq!(
        read("[method]\nkind = \"mpc_gps\"\nlambda = 1.0\nconditions = 4\n").unwrap(),
        Method::MpcGps {
            lambda: 1.0,
            conditions: 4
        }
    );
    assert!(read("[method]\nkind = \"plato\"\nlambda = 1.0\nbeta = 2.0\n").is_err());
    assert!(read("[method]\nkind = \"reinforce\"\n").is_err());
    // Round trip of every variant through JSON.
    for m in [
        Method::Supervised,
        Method::Plato { lambda: 3.0 },
        Method::Dagger {
            schedule: BetaSchedule::LinearQuarter,
        },
    ] {
        let back: Method = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
    }
}

#[test]
fn records_round_trip_through_json() {
    let mut r = IterationRecord::new(Method::Plato { lambda: 1.0 }.name(), 3, 2);
    r.training_crashes = 1;
    r.training_steps = 4000;
    r.mean_task_cost = 1234.5;
    r.mttf_s = 12.5;
    r.mttf_std_s = 3.25;
    r.eval_flight_times_s = vec![10.0, 15.0];
    r.eval_distances_m = vec![20.0, 30.5];
    r.eval_completed = 1;
    r.dataset_size = 12000;
    r.mean_teacher_kl = 4.5;
    r.training_loss = 0.125;
    r.wall_time_s = 1.5;
    let back: IterationRecord = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert_eq!(back, r);
}
