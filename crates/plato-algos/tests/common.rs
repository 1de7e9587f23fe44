//! A small robot of the tests' own: a double integrator on a line that must
//! hold still at the origin, observing its noisy state, failing beyond ±3 m.

use nalgebra::{SMatrix, Vector1, Vector2};
use plato_algos::{AlgoError, EvaluationFlights, Failure, LoopConfig, Task, TaskRng};
use plato_dynamics::Dynamics;
use plato_ilqg::{Cost, StageExpansion};
use plato_policy::{GaussianMlp, MlpConfig, TrainConfig};
use rand::Rng;

/// x = [position m, velocity m/s], u = force N on 1 kg, dt = 0.1 s, |u| ≤ 5 N.
#[derive(Debug, Clone, Copy)]
pub struct Slider;

impl Dynamics<2, 2, 1> for Slider {
    fn dt(&self) -> f64 {
        0.1
    }
    fn step_with_jacobians(
        &self,
        x: &Vector2<f64>,
        u: &Vector1<f64>,
        fx: &mut SMatrix<f64, 2, 2>,
        fu: &mut SMatrix<f64, 2, 1>,
    ) -> Vector2<f64> {
        *fx = SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0);
        *fu = SMatrix::<f64, 2, 1>::new(0.01, 0.1);
        *fx * x + *fu * self.clamp_control(u)
    }
    fn control_lower(&self) -> Vector1<f64> {
        Vector1::new(-5.0)
    }
    fn control_upper(&self) -> Vector1<f64> {
        Vector1::new(5.0)
    }
}

/// `x² + 0.1 v² + 0.01 u²`.
pub struct Hold;

impl Cost<2, 2, 1> for Hold {
    fn stage_expansion(
        &self,
        _k: usize,
        x: &Vector2<f64>,
        u: &Vector1<f64>,
        e: &mut StageExpansion<2, 1>,
    ) -> f64 {
        let w = Vector2::new(1.0, 0.1);
        e.lx = 2.0 * w.component_mul(x);
        e.lxx = SMatrix::from_diagonal(&(2.0 * w));
        e.lu = Vector1::new(0.02 * u[0]);
        e.luu = SMatrix::identity() * 0.02;
        e.lux = SMatrix::zeros();
        w.dot(&x.component_mul(x)) + 0.01 * u[0] * u[0]
    }
}

/// The task: start anywhere in [−1, 1] m at rest.
#[derive(Debug, Clone)]
pub struct HoldTask;

impl Task<2, 2, 1> for HoldTask {
    type Dynamics = Slider;
    type StepCost<'a> = Hold;
    fn dynamics(&self) -> &Slider {
        &Slider
    }
    fn observation_dim(&self) -> usize {
        2
    }
    fn start(&mut self, rng: &mut TaskRng) -> Result<Vector2<f64>, AlgoError> {
        Ok(Vector2::new(rng.random_range(-1.0..1.0), 0.0))
    }
    fn cost(&self, _x: &Vector2<f64>) -> Hold {
        Hold
    }
    fn observe(
        &self,
        x: &Vector2<f64>,
        rng: &mut TaskRng,
        out: &mut [f64],
    ) -> Result<(), AlgoError> {
        out[0] = x[0] + 0.01 * rng.random_range(-1.0..1.0);
        out[1] = x[1];
        Ok(())
    }
    fn failure(&self, x: &Vector2<f64>) -> Option<Failure> {
        (x[0].is_nan() || x[0].abs() >= 3.0).then_some(Failure::LeftEnvelope)
    }
}

impl EvaluationFlights<2, 2, 1> for HoldTask {
    fn evaluation_flight(&self, _i: usize, k: usize) -> Result<(Self, u64), AlgoError> {
        Ok((self.clone(), k as u64))
    }
}

/// Three iterations of 2 s, a short fit, two 2 s evaluation flights.
pub fn tiny_loop() -> LoopConfig<TrainConfig> {
    let mut c = LoopConfig::<TrainConfig>::default();
    (c.iterations, c.flight_time_s, c.control_noise) = (3, 2.0, 0.1);
    c.fit.epochs = 3;
    (c.evaluation.flights, c.evaluation.max_flight_time_s) = (2, 2.0);
    c.teacher.horizon = 10;
    c.teacher.mpc.solver.temperature = 0.1;
    c
}

/// A small Gaussian MLP for the slider's observation.
pub fn learner() -> GaussianMlp<1> {
    let config = MlpConfig {
        hidden: vec![8],
        ..MlpConfig::default()
    };
    GaussianMlp::new(2, config).expect("a valid network")
}
