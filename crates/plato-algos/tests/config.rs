//! Loop configuration defaults and validation, and records built by users.

use plato_algos::{EvalProtocol, IterationRecord, LoopConfig, Plato, TaskTrainer};
use plato_policy::TrainConfig;

use crate::common::{HoldTask, learner, tiny_loop};

#[test]
fn defaults_are_valid_and_errors_name_the_field() {
    assert!(LoopConfig::<TrainConfig>::default().validate().is_ok());
    assert!(EvalProtocol::default().validate().is_ok());
    let mut c = tiny_loop();
    c.flight_time_s = -1.0;
    let e = TaskTrainer::new(HoldTask, learner(), Plato { lambda: 1.0 }, c, 0).unwrap_err();
    assert!(e.to_string().contains("LoopConfig::flight_time_s"), "{e}");
    let mut c = tiny_loop();
    c.evaluation.flights = 0;
    let e = TaskTrainer::new(HoldTask, learner(), Plato { lambda: 1.0 }, c, 0).unwrap_err();
    assert!(e.to_string().contains("EvalProtocol::flights"), "{e}");
    let e =
        TaskTrainer::new(HoldTask, learner(), Plato { lambda: -1.0 }, tiny_loop(), 0).unwrap_err();
    assert!(e.to_string().contains("Method::Plato::lambda"), "{e}");
}

#[test]
fn a_record_is_built_through_its_constructor() {
    let mut r = IterationRecord::new("mine", 4, 1);
    r.training_crashes = 2;
    r.training_envelope_exits = 3;
    assert_eq!(r.training_failures(), 5);
    let back: IterationRecord =
        serde_json::from_str(&serde_json::to_string(&r).expect("serialises")).expect("parses");
    assert_eq!(back, r);
}
