//! Per-step instrumentation hook.

use nalgebra::SVector;

use crate::training_method::ActionSource;

/// What happened at one training control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo<'a, const NX: usize, const NU: usize> {
    /// Training iteration, from 0.
    pub iteration: usize,
    /// Control step within the iteration, from 0.
    pub step: usize,
    /// True state before the step.
    pub state: &'a SVector<f64, NX>,
    /// The observation the learner saw (noisy).
    pub observation: &'a [f64],
    /// Which controller's sample was executed.
    pub executed: ActionSource,
    /// The executed control after noise and clamping (control units).
    pub control: &'a SVector<f64, NU>,
    /// Which controller provided the label, if a sample was appended.
    pub labelled: Option<ActionSource>,
    /// The label mean appended to the dataset.
    pub label_mean: Option<&'a SVector<f64, NU>>,
    /// The learner's mean at this observation (when it was queried).
    pub learner_mean: Option<&'a SVector<f64, NU>>,
    /// The expert `π*`'s mean (when solved).
    pub expert_mean: Option<&'a SVector<f64, NU>>,
    /// The adaptive teacher `π_λ`'s mean (when solved).
    pub adaptive_mean: Option<&'a SVector<f64, NU>>,
    /// Whether the step ended in a failure (followed by a respawn).
    pub crashed: bool,
}

/// Receives every training control step; used for instrumented tests and
/// logging. `()` ignores everything.
pub trait StepObserver<const NX: usize, const NU: usize> {
    /// Called after every control step of a training flight.
    fn on_step(&mut self, info: &StepInfo<'_, NX, NU>);
}

impl<const NX: usize, const NU: usize> StepObserver<NX, NU> for () {
    #[inline]
    fn on_step(&mut self, _info: &StepInfo<'_, NX, NU>) {}
}
