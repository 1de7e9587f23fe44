//! A method that is not in the paper, written through the public API
//! alone: the learner acts, and the expert takes over and labels only
//! where the learner's action is far from its own (an HG-DAgger-like
//! gate, Kelly et al. 2019).

use plato_algos::{
    ActionSource, AlgoError, Choice, Controllers, StepContext, StepInfo, StepObserver, TaskRng,
    TaskTrainer, TrainingMethod,
};

use crate::common::{HoldTask, learner, tiny_loop};

/// The expert intervenes where `|μ_θ − μ*| > threshold` (N).
#[derive(Debug, Clone, Copy)]
struct Gated {
    threshold: f64,
}

impl TrainingMethod<1> for Gated {
    fn name(&self) -> String {
        format!("gated(threshold={})", self.threshold)
    }

    fn queries_learner(&self) -> bool {
        true
    }

    fn beta(&self, _iteration: usize, _iterations: usize) -> f64 {
        0.0
    }

    fn choose(
        &self,
        step: &StepContext,
        c: &Controllers<1>,
        _rng: &mut TaskRng,
    ) -> Result<Choice<1>, AlgoError> {
        let expert = c
            .expert
            .ok_or_else(|| AlgoError::component_message("gated", "no expert"))?;
        let learner = c
            .learner
            .ok_or_else(|| AlgoError::component_message("gated", "no learner"))?;
        let far = (learner.action.mean - expert.action.mean).norm() > self.threshold;
        Ok(if !step.fitted || far {
            Choice {
                executed: expert,
                label: Some(expert),
            }
        } else {
            Choice {
                executed: learner,
                label: None,
            }
        })
    }
}

#[derive(Default)]
struct Log(Vec<(usize, ActionSource, Option<ActionSource>, f64)>);

impl StepObserver<2, 1> for Log {
    fn on_step(&mut self, i: &StepInfo<'_, 2, 1>) {
        let gap = match (i.learner_mean, i.expert_mean) {
            (Some(l), Some(e)) => (l - e).norm(),
            _ => f64::NAN,
        };
        self.0.push((i.iteration, i.executed, i.labelled, gap));
    }
}

#[test]
fn a_user_method_decides_who_acts_and_who_labels() {
    let gated = Gated { threshold: 0.5 };
    let mut trainer = TaskTrainer::new(HoldTask, learner(), gated, tiny_loop(), 11).expect("setup");
    let mut log = Log::default();
    let records = trainer.run(&mut log).expect("it trains");
    assert_eq!(records[0].method, "gated(threshold=0.5)");
    for &(iteration, executed, labelled, gap) in &log.0 {
        if iteration == 0 || gap > 0.5 {
            assert_eq!(
                (executed, labelled),
                (ActionSource::Expert, Some(ActionSource::Expert))
            );
        } else {
            assert_eq!(
                (executed, labelled),
                (ActionSource::Learner, None),
                "gap {gap}"
            );
        }
    }
    // Only interventions are labelled: the dataset grows by fewer than the steps.
    let labelled: usize = log.0.iter().filter(|s| s.2.is_some()).count();
    assert_eq!(trainer.dataset().len(), labelled);
    assert_eq!(records[0].dataset_size, 20);
}

#[test]
fn an_episodic_method_needs_an_episodic_task() {
    let gps = plato_algos::MpcGps {
        lambda: 1.0,
        conditions: 2,
    };
    let err =
        TaskTrainer::new(HoldTask, learner(), gps, tiny_loop(), 1).expect_err("no conditions");
    assert!(err.to_string().contains("as_episodic"), "{err}");
}
