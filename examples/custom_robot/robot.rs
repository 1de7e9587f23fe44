//! A robot that is not the quadrotor, written only against the public APIs
//! of plato-dynamics, plato-ilqg and plato-algos, as an outside project
//! would: a point-mass drone ([`PointMass`]: state `[p_x, p_y, v_x, v_y]` in
//! m and m/s, control the acceleration in m/s², box ±4, linear drag, 20 Hz)
//! flying along +x through a 10 m wide corridor of trunks ([`DiscForest`])
//! at 2 m/s ([`ForestCost`]: analytic gradient, Gauss–Newton Hessian),
//! sensing them with 15 range beams over ±90° ([`ForestTask`]: a trunk
//! contact is a crash, leaving the corridor an envelope exit).

#![allow(dead_code)]

use nalgebra::{SMatrix, SVector, Vector2};
use plato_algos::{
    AlgoError, EvaluationFlights, Failure, Stream, Task, TaskRng, derive_seed, standard_normal,
};
use plato_dynamics::Dynamics;
use plato_ilqg::{Cost, StageExpansion, TerminalExpansion};
use rand::{Rng, SeedableRng};

pub type State = SVector<f64, 4>; // [p_x, p_y, v_x, v_y] (m, m/s)
pub type Control = SVector<f64, 2>; // [a_x, a_y] (m/s²)

// The robot's constants.
pub const DT: f64 = 0.05; // control period (s)
pub const DRAG: f64 = 0.5; // linear drag (1/s)
pub const MAX_ACCEL: f64 = 4.0; // acceleration bound (m/s²)
pub const ROBOT_RADIUS: f64 = 0.2; // radius of the drone's collision disc (m)
pub const HALF_WIDTH: f64 = 5.0; // half width of the corridor (m)
pub const CRUISE: f64 = 2.0; // cruise speed along +x (m/s)
pub const BEAMS: usize = 15; // number of range beams
pub const MAX_RANGE: f64 = 6.0; // range of the beams (m)
pub const OBS_DIM: usize = 3 + BEAMS; // observation length: lateral offset, velocity (2), ranges
pub const OBSERVATION_NOISE: f64 = 0.02; // noise on the velocity (m/s) and on each range (m) in training

/// A point mass with linear drag.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointMass;

impl Dynamics<4, 4, 2> for PointMass {
    fn dt(&self) -> f64 {
        DT
    }

    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
        fx: &mut SMatrix<f64, 4, 4>,
        fu: &mut SMatrix<f64, 4, 2>,
    ) -> State {
        let damp = 1.0 - DRAG * DT;
        let clamped = self.clamp_control(u);
        fx.fill_with_identity();
        fu.fill(0.0);
        for i in 0..2 {
            fx[(i, 2 + i)] = DT * damp;
            fx[(2 + i, 2 + i)] = damp;
            // A saturated control does not move the state.
            if clamped[i] == u[i] {
                fu[(i, i)] = DT * DT;
                fu[(2 + i, i)] = DT;
            }
        }
        let v = Vector2::new(x[2], x[3]) * damp + clamped * DT;
        State::new(x[0] + DT * v.x, x[1] + DT * v.y, v.x, v.y)
    }

    fn control_lower(&self) -> Control {
        Control::repeat(-MAX_ACCEL)
    }

    fn control_upper(&self) -> Control {
        Control::repeat(MAX_ACCEL)
    }

    fn nominal_control(&self) -> Control {
        Control::new(DRAG * CRUISE, 0.0) // holds the cruise speed against the drag
    }
}

/// A trunk: centre and radius (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub centre: Vector2<f64>,
    pub radius: f64,
}

/// Trunks along a 2 km corridor, bucketed per metre of x.
#[derive(Debug, Clone)]
pub struct DiscForest(Vec<Vec<Disc>>);

impl DiscForest {
    /// A forest of 0.06 trunks per m² (none in the first 4 m) from `seed`.
    pub fn new(seed: u64) -> Self {
        let mut rng = TaskRng::seed_from_u64(seed);
        let mut buckets = vec![Vec::new(); 2000];
        for (b, trunks) in buckets.iter_mut().enumerate().skip(4) {
            // 0.6 trunks per metre of corridor.
            if rng.random::<f64>() < 0.6 {
                let x = b as f64 + rng.random::<f64>();
                let y = (rng.random::<f64>() * 2.0 - 1.0) * HALF_WIDTH;
                let (centre, radius) = (Vector2::new(x, y), 0.3 + 0.3 * rng.random::<f64>());
                trunks.push(Disc { centre, radius });
            }
        }
        DiscForest(buckets)
    }

    /// Calls `f` with every trunk whose bucket lies within `reach` m of `x`.
    pub fn for_each_near(&self, x: f64, reach: f64, f: impl FnMut(&Disc)) {
        if x.is_finite() {
            let lo = (x - reach - 1.0).floor().max(0.0) as usize;
            let hi = ((x + reach).floor().max(0.0) as usize).min(self.0.len() - 1);
            self.0
                .get(lo..=hi)
                .unwrap_or(&[])
                .iter()
                .flatten()
                .for_each(f);
        }
    }

    /// Distance from the drone's disc at `p` to the nearest trunk (m;
    /// negative inside), at most `cap`.
    pub fn clearance(&self, p: &Vector2<f64>, cap: f64) -> f64 {
        let mut best = cap;
        self.for_each_near(p.x, cap + 0.6, |d| {
            best = best.min((p - d.centre).norm() - d.radius - ROBOT_RADIUS);
        });
        best
    }

    /// Range along the unit direction `dir` from `p` to the first trunk,
    /// at most `MAX_RANGE`.
    pub fn ray(&self, p: &Vector2<f64>, dir: &Vector2<f64>) -> f64 {
        let mut best = MAX_RANGE;
        self.for_each_near(p.x, MAX_RANGE, |d| {
            let m = p - d.centre;
            let b = m.dot(dir);
            let disc = b * b - (m.norm_squared() - d.radius * d.radius);
            let t = -b - disc.max(0.0).sqrt();
            if disc >= 0.0 && t >= 0.0 && t < best {
                best = t;
            }
        });
        best
    }
}

/// The task cost on one forest: weights 1 on the velocity error, 0.05 on
/// the lateral offset, 0.1 on the control and 400 on the squared hinge of
/// the clearance below 0.6 m (all per unit squared).
#[derive(Debug, Clone, Copy)]
pub struct ForestCost<'a>(pub &'a DiscForest);

impl Cost<4, 4, 2> for ForestCost<'_> {
    fn stage_expansion(
        &self,
        _k: usize,
        x: &State,
        u: &Control,
        e: &mut StageExpansion<4, 2>,
    ) -> f64 {
        let mut state = TerminalExpansion::zeros();
        let l = self.terminal_expansion(x, &mut state);
        (e.lx, e.lxx) = (state.lx, state.lxx);
        e.lu = u * 0.1;
        e.luu = SMatrix::identity() * 0.1;
        e.lux = SMatrix::zeros();
        l + 0.05 * u.norm_squared()
    }

    /// The state part: velocity, lateral offset and the clearance hinge.
    fn terminal_expansion(&self, x: &State, e: &mut TerminalExpansion<4>) -> f64 {
        let (dvx, dvy) = (x[2] - CRUISE, x[3]);
        let mut l = 0.5 * (dvx * dvx + dvy * dvy) + 0.025 * x[1] * x[1];
        e.lx = State::new(0.0, 0.05 * x[1], dvx, dvy);
        e.lxx = SMatrix::from_diagonal(&State::new(0.0, 0.05, 1.0, 1.0));
        let p = Vector2::new(x[0], x[1]);
        self.0.for_each_near(p.x, 1.6, |d| {
            let m = p - d.centre;
            let dist = m.norm();
            let h = 0.6 - (dist - d.radius - ROBOT_RADIUS);
            if h > 0.0 && dist > 1e-9 {
                let n = m / dist; // ∂h/∂p = −n
                l += 200.0 * h * h;
                e.lx[0] -= 400.0 * h * n.x;
                e.lx[1] -= 400.0 * h * n.y;
                let mut block = e.lxx.fixed_view_mut::<2, 2>(0, 0);
                block += n * n.transpose() * 400.0;
            }
        });
        l
    }
}

/// The point-mass drone in a disc forest, as a plato-algos [`Task`].
#[derive(Debug, Clone)]
pub struct ForestTask {
    forest: DiscForest,
    seed: u64,
    /// Observation noise (m, m/s): [`OBSERVATION_NOISE`] in training, 0 in
    /// evaluation flights.
    noise: f64,
}

impl ForestTask {
    /// The training task of run `seed`.
    pub fn new(seed: u64) -> Self {
        ForestTask {
            forest: DiscForest::new(seed),
            seed,
            noise: OBSERVATION_NOISE,
        }
    }

    /// The forest.
    pub fn forest(&self) -> &DiscForest {
        &self.forest
    }

    /// A collision-free cruise state near `x` m along the corridor.
    fn cruise_state_near(&self, x: f64) -> Result<State, AlgoError> {
        let spots =
            (0..40).flat_map(|k| [0.0, 1.0, -1.0, 2.0, -2.0].map(|y| (x + 0.5 * k as f64, y)));
        for (px, py) in spots {
            if self.forest.clearance(&Vector2::new(px, py), 1.0) > 0.5 {
                return Ok(State::new(px, py, CRUISE, 0.0));
            }
        }
        Err(AlgoError::component_message(
            "custom_robot",
            format!("no free start near x = {x} m"),
        ))
    }
}

impl Task<4, 4, 2> for ForestTask {
    type Dynamics = PointMass;
    type StepCost<'a> = ForestCost<'a>;

    fn dynamics(&self) -> &PointMass {
        &PointMass
    }

    fn observation_dim(&self) -> usize {
        OBS_DIM
    }

    fn start(&mut self, _rng: &mut TaskRng) -> Result<State, AlgoError> {
        self.cruise_state_near(0.0)
    }

    fn cost(&self, _x: &State) -> ForestCost<'_> {
        ForestCost(&self.forest)
    }

    fn observe(&self, x: &State, rng: &mut TaskRng, out: &mut [f64]) -> Result<(), AlgoError> {
        let noise = standard_normal::<{ 2 + BEAMS }>(rng) * self.noise;
        out[..3].copy_from_slice(&[x[1], x[2] + noise[0], x[3] + noise[1]]);
        let p = Vector2::new(x[0], x[1]);
        for (b, o) in out[3..].iter_mut().enumerate() {
            let angle = std::f64::consts::PI * (b as f64 / (BEAMS - 1) as f64 - 0.5);
            let range = self.forest.ray(&p, &Vector2::new(angle.cos(), angle.sin()));
            *o = (range + noise[2 + b]).clamp(0.0, MAX_RANGE) / MAX_RANGE;
        }
        Ok(())
    }

    fn failure(&self, x: &State) -> Option<Failure> {
        let p = Vector2::new(x[0], x[1]);
        if x.iter().any(|v| !v.is_finite()) || self.forest.clearance(&p, 1.0) <= 0.0 {
            return Some(Failure::Crash);
        }
        (x[1].abs() > HALF_WIDTH).then_some(Failure::LeftEnvelope)
    }

    fn respawn(&mut self, last: &State, _rng: &mut TaskRng) -> Result<State, AlgoError> {
        self.cruise_state_near(if last[0].is_finite() { last[0] } else { 0.0 } + 5.0)
    }

    fn progress_m(&self, x: &State) -> f64 {
        x[0]
    }
}

/// Evaluation flight `k` flies a fresh forest without observation noise,
/// the same at every iteration (common random numbers).
impl EvaluationFlights<4, 4, 2> for ForestTask {
    fn evaluation_flight(&self, _iteration: usize, k: usize) -> Result<(Self, u64), AlgoError> {
        let world = derive_seed(self.seed, Stream::EVAL_WORLD, 0, k as u64);
        let task = ForestTask {
            noise: 0.0,
            ..ForestTask::new(world)
        };
        let noise_seed = derive_seed(self.seed, Stream::EVAL_NOISE, 0, k as u64);
        Ok((task, noise_seed))
    }
}
