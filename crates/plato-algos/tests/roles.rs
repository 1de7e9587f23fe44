//! Who acts and who labels, per method (the paper's Table I), on the
//! slider: iteration 0 is supervised for every method; from iteration 1 on
//! the roles differ.

use plato_algos::{
    ActionSource, BetaSchedule, Coaching, Dagger, IterationRecord, Plato, StepInfo, StepObserver,
    Supervised, TaskTrainer, TrainingMethod,
};

use crate::common::{HoldTask, learner, tiny_loop};

/// (iteration, executed, labelled) of every step.
#[derive(Default)]
struct Roles(Vec<(usize, ActionSource, Option<ActionSource>)>);

impl StepObserver<2, 1> for Roles {
    fn on_step(&mut self, i: &StepInfo<'_, 2, 1>) {
        self.0.push((i.iteration, i.executed, i.labelled));
    }
}

fn roles<M: TrainingMethod<1>>(method: M) -> (Roles, Vec<IterationRecord>) {
    let mut trainer =
        TaskTrainer::new(HoldTask, learner(), method, tiny_loop(), 3).expect("a valid setup");
    let mut roles = Roles::default();
    let records = trainer.run(&mut roles).expect("it trains");
    (roles, records)
}

/// The (executed, labelled) pairs seen after iteration 0.
fn later(r: &Roles) -> Vec<(ActionSource, Option<ActionSource>)> {
    let mut v: Vec<_> = r.0.iter().filter(|s| s.0 > 0).map(|s| (s.1, s.2)).collect();
    v.dedup();
    v
}

#[test]
fn every_method_is_supervised_in_iteration_0() {
    let one_zero = BetaSchedule::OneZero;
    for r in [
        roles(Supervised).0,
        roles(Dagger { schedule: one_zero }).0,
        roles(Coaching {
            schedule: one_zero,
            lambda: 1.0,
        })
        .0,
        roles(Plato { lambda: 1.0 }).0,
    ] {
        assert_eq!(r.0.len(), 60, "3 iterations of 20 steps");
        for s in r.0.iter().filter(|s| s.0 == 0) {
            assert_eq!(
                (s.1, s.2),
                (ActionSource::Expert, Some(ActionSource::Expert))
            );
        }
    }
}

#[test]
fn later_iterations_follow_table_one() {
    use ActionSource::{Adaptive, Expert, Learner};
    let one_zero = BetaSchedule::OneZero;
    assert_eq!(later(&roles(Supervised).0), [(Expert, Some(Expert))]);
    assert_eq!(
        later(&roles(Dagger { schedule: one_zero }).0),
        [(Learner, Some(Expert))]
    );
    let coach = Coaching {
        schedule: one_zero,
        lambda: 1.0,
    };
    assert_eq!(later(&roles(coach).0), [(Learner, Some(Adaptive))]);
    assert_eq!(
        later(&roles(Plato { lambda: 1.0 }).0),
        [(Adaptive, Some(Expert))]
    );
}

#[test]
fn plato_with_lambda_zero_is_supervised_learning_exactly() {
    let (_, plato) = roles(Plato { lambda: 0.0 });
    let (_, supervised) = roles(Supervised);
    let strip = |rs: Vec<IterationRecord>| -> Vec<IterationRecord> {
        rs.into_iter()
            .map(|mut r| {
                r.clear_wall_times();
                r.method.clear();
                r
            })
            .collect()
    };
    assert_eq!(strip(plato), strip(supervised));
}

#[test]
fn dagger_mixes_per_step_with_beta() {
    let (r, records) = roles(Dagger {
        schedule: BetaSchedule::Constant { beta: 0.5 },
    });
    let learner_steps =
        r.0.iter()
            .filter(|s| s.0 > 0 && s.1 == ActionSource::Learner)
            .count();
    assert!(
        (10..=30).contains(&learner_steps),
        "about half of 40 steps: {learner_steps}"
    );
    assert_eq!(records[2].beta, 0.5);
    assert!(records[1].learner_fraction > 0.0 && records[1].learner_fraction < 1.0);
}
