//! A robot that is not the quadrotor, written only against the public APIs
//! of plato-dynamics, plato-ilqg, plato-policy and plato-algos, as an
//! outside project would: a point-mass drone flying along +x through a
//! 2-D forest of discs, sensing the trunks with a fan of range beams.
//!
//! * [`PointMass`]: state `[p_x, p_y, v_x, v_y]` (m, m/s), control the
//!   acceleration `[a_x, a_y]` in m/s² (box ±4), linear drag, semi-implicit
//!   Euler at 20 Hz; analytic Jacobians.
//! * [`DiscForest`]: trunks (discs of radius 0.3-0.6 m) in a 10 m wide
//!   corridor, bucketed by 1 m of x so every query looks at a few buckets.
//! * [`ForestCost`]: fly at 2 m/s along +x near the centre line, small
//!   controls, a squared hinge on the clearance to every trunk (analytic
//!   gradient, Gauss–Newton Hessian).
//! * [`ForestTask`]: the [`Task`]: observation = lateral offset, velocity
//!   and 15 normalised ranges over ±90°; a crash is a trunk contact, leaving
//!   the corridor is an envelope exit; respawn 5 m further on at cruise speed.

#![allow(dead_code)]

use nalgebra::{SMatrix, SVector, Vector2};
use plato_algos::{AlgoError, EvalProtocol, Failure, Task, TaskRng};
use plato_dynamics::Dynamics;
use plato_ilqg::{Cost, StageExpansion, TerminalExpansion};
use rand::{Rng, SeedableRng};

/// State `[p_x, p_y, v_x, v_y]`.
pub type State = SVector<f64, 4>;
/// Control `[a_x, a_y]` (m/s²).
pub type Control = SVector<f64, 2>;

/// Control period (s).
pub const DT: f64 = 0.05;
/// Linear drag (1/s).
pub const DRAG: f64 = 0.5;
/// Acceleration bound (m/s²).
pub const MAX_ACCEL: f64 = 4.0;
/// Radius of the drone's collision disc (m).
pub const ROBOT_RADIUS: f64 = 0.2;
/// Half width of the corridor (m).
pub const HALF_WIDTH: f64 = 5.0;
/// Cruise speed along +x (m/s).
pub const CRUISE: f64 = 2.0;
/// Number of range beams.
pub const BEAMS: usize = 15;
/// Range of the beams (m).
pub const MAX_RANGE: f64 = 6.0;
/// Observation length: lateral offset, velocity (2), ranges.
pub const OBS_DIM: usize = 3 + BEAMS;

/// A point mass with linear drag.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointMass;

impl Dynamics<4, 4, 2> for PointMass {
    fn dt(&self) -> f64 {
        DT
    }

    fn step(&self, x: &State, u: &Control) -> State {
        let u = self.clamp_control(u);
        let damp = 1.0 - DRAG * DT;
        let v = Vector2::new(x[2], x[3]) * damp + u * DT;
        State::new(x[0] + DT * v.x, x[1] + DT * v.y, v.x, v.y)
    }

    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
        fx: &mut SMatrix<f64, 4, 4>,
        fu: &mut SMatrix<f64, 4, 2>,
    ) -> State {
        let damp = 1.0 - DRAG * DT;
        fx.fill_with_identity();
        fu.fill(0.0);
        let clamped = self.clamp_control(u);
        for i in 0..2 {
            fx[(i, 2 + i)] = DT * damp;
            fx[(2 + i, 2 + i)] = damp;
            // A saturated control does not move the state.
            let free = (clamped[i] - u[i]).abs() == 0.0;
            if free {
                fu[(i, i)] = DT * DT;
                fu[(2 + i, i)] = DT;
            }
        }
        self.step(x, u)
    }

    fn integrate(&self, x: &State, dx: &State) -> State {
        x + dx
    }

    fn difference(&self, x0: &State, x1: &State) -> State {
        x1 - x0
    }

    fn control_lower(&self) -> Control {
        Control::repeat(-MAX_ACCEL)
    }

    fn control_upper(&self) -> Control {
        Control::repeat(MAX_ACCEL)
    }

    fn nominal_control(&self) -> Control {
        // Holds the cruise speed against the drag.
        Control::new(DRAG * CRUISE, 0.0)
    }
}

/// A trunk: centre (m) and radius (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre.
    pub centre: Vector2<f64>,
    /// Radius.
    pub radius: f64,
}

/// Trunks along a corridor, bucketed per metre of x.
#[derive(Debug, Clone)]
pub struct DiscForest {
    buckets: Vec<Vec<Disc>>,
}

impl DiscForest {
    /// A forest `length_m` long with `density` trunks per m² (none in the
    /// first 4 m), drawn from `seed`.
    pub fn new(seed: u64, length_m: usize, density: f64) -> Self {
        let mut rng = TaskRng::seed_from_u64(seed);
        let per_bucket = density * 2.0 * HALF_WIDTH;
        let buckets = (0..length_m)
            .map(|b| {
                let mut trunks = Vec::new();
                if b >= 4 {
                    // Bernoulli draws that average `per_bucket` trunks.
                    let mut expected = per_bucket;
                    while expected > 0.0 {
                        if rng.random::<f64>() < expected.min(1.0) {
                            trunks.push(Disc {
                                centre: Vector2::new(
                                    b as f64 + rng.random::<f64>(),
                                    (rng.random::<f64>() * 2.0 - 1.0) * HALF_WIDTH,
                                ),
                                radius: 0.3 + 0.3 * rng.random::<f64>(),
                            });
                        }
                        expected -= 1.0;
                    }
                }
                trunks
            })
            .collect();
        DiscForest { buckets }
    }

    /// Calls `f` with every trunk whose bucket lies within `reach` m of `x`.
    pub fn for_each_near(&self, x: f64, reach: f64, mut f: impl FnMut(&Disc)) {
        if !x.is_finite() {
            return;
        }
        let lo = (x - reach - 1.0).floor().max(0.0) as usize;
        let hi = ((x + reach).floor().max(0.0) as usize).min(self.buckets.len().saturating_sub(1));
        for bucket in self.buckets.get(lo..=hi).unwrap_or(&[]) {
            bucket.iter().for_each(&mut f);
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
            let c = m.norm_squared() - d.radius * d.radius;
            let disc = b * b - c;
            if disc >= 0.0 {
                let t = -b - disc.sqrt();
                if t >= 0.0 && t < best {
                    best = t;
                }
            }
        });
        best
    }
}

/// Weights of [`ForestCost`].
#[derive(Debug, Clone, Copy)]
pub struct CostWeights {
    /// On the velocity error, 1/(m/s)².
    pub velocity: f64,
    /// On the lateral offset, 1/m².
    pub lateral: f64,
    /// On the control, 1/(m/s²)².
    pub control: f64,
    /// On the squared clearance hinge, 1/m².
    pub obstacle: f64,
    /// Clearance below which the hinge is active (m).
    pub safe_distance: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights {
            velocity: 1.0,
            lateral: 0.05,
            control: 0.1,
            obstacle: 400.0,
            safe_distance: 0.6,
        }
    }
}

/// The task cost on one forest.
#[derive(Debug, Clone, Copy)]
pub struct ForestCost<'a> {
    /// The forest.
    pub forest: &'a DiscForest,
    /// The weights.
    pub weights: CostWeights,
}

impl ForestCost<'_> {
    /// State part of the cost, its gradient and Gauss–Newton Hessian.
    fn state_terms(&self, x: &State, grad: &mut State, hess: &mut SMatrix<f64, 4, 4>) -> f64 {
        let w = &self.weights;
        let (dvx, dvy) = (x[2] - CRUISE, x[3]);
        let mut l = 0.5 * w.velocity * (dvx * dvx + dvy * dvy) + 0.5 * w.lateral * x[1] * x[1];
        *grad = State::new(0.0, w.lateral * x[1], w.velocity * dvx, w.velocity * dvy);
        hess.fill(0.0);
        hess[(1, 1)] = w.lateral;
        hess[(2, 2)] = w.velocity;
        hess[(3, 3)] = w.velocity;
        let p = Vector2::new(x[0], x[1]);
        self.forest.for_each_near(p.x, w.safe_distance + 1.0, |d| {
            let m = p - d.centre;
            let dist = m.norm();
            let h = w.safe_distance - (dist - d.radius - ROBOT_RADIUS);
            if h > 0.0 && dist > 1e-9 {
                let n = m / dist;
                l += 0.5 * w.obstacle * h * h;
                // ∂h/∂p = −n.
                grad[0] -= w.obstacle * h * n.x;
                grad[1] -= w.obstacle * h * n.y;
                hess[(0, 0)] += w.obstacle * n.x * n.x;
                hess[(0, 1)] += w.obstacle * n.x * n.y;
                hess[(1, 0)] += w.obstacle * n.x * n.y;
                hess[(1, 1)] += w.obstacle * n.y * n.y;
            }
        });
        l
    }
}

impl Cost<4, 4, 2> for ForestCost<'_> {
    fn stage_cost(&self, _knot: usize, x: &State, u: &Control) -> f64 {
        let mut g = State::zeros();
        let mut h = SMatrix::zeros();
        self.state_terms(x, &mut g, &mut h) + 0.5 * self.weights.control * u.norm_squared()
    }

    fn stage_expansion(
        &self,
        _knot: usize,
        x: &State,
        u: &Control,
        out: &mut StageExpansion<4, 2>,
    ) -> f64 {
        let l = self.state_terms(x, &mut out.lx, &mut out.lxx);
        out.lu = u * self.weights.control;
        out.luu = SMatrix::<f64, 2, 2>::identity() * self.weights.control;
        out.lux.fill(0.0);
        l + 0.5 * self.weights.control * u.norm_squared()
    }

    fn terminal_cost(&self, x: &State) -> f64 {
        let mut g = State::zeros();
        let mut h = SMatrix::zeros();
        self.state_terms(x, &mut g, &mut h)
    }

    fn terminal_expansion(&self, x: &State, out: &mut TerminalExpansion<4>) -> f64 {
        self.state_terms(x, &mut out.lx, &mut out.lxx)
    }
}

/// Noise and protocol of [`ForestTask`].
#[derive(Debug, Clone, Copy)]
pub struct ForestSettings {
    /// Trunks per m².
    pub density: f64,
    /// Noise on each range (m) and on the velocity (m/s).
    pub observation_noise: f64,
    /// Evaluation flights per policy.
    pub eval_flights: usize,
    /// Cap of each evaluation flight (s).
    pub eval_cap_s: f64,
    /// The cost.
    pub weights: CostWeights,
}

impl Default for ForestSettings {
    fn default() -> Self {
        ForestSettings {
            density: 0.06,
            observation_noise: 0.02,
            eval_flights: 20,
            eval_cap_s: 30.0,
            weights: CostWeights::default(),
        }
    }
}

/// The point-mass drone in a disc forest, as a plato-algos [`Task`].
#[derive(Debug, Clone)]
pub struct ForestTask {
    forest: DiscForest,
    settings: ForestSettings,
    seed: u64,
    /// Observation noise on (false for evaluation flights).
    noisy: bool,
}

/// Length of every forest (m): longer than any flight here.
const FOREST_LENGTH_M: usize = 2000;

impl ForestTask {
    /// The training task of run `seed`.
    pub fn new(seed: u64, settings: ForestSettings) -> Self {
        ForestTask {
            forest: DiscForest::new(seed, FOREST_LENGTH_M, settings.density),
            settings,
            seed,
            noisy: true,
        }
    }

    /// The forest.
    pub fn forest(&self) -> &DiscForest {
        &self.forest
    }

    /// A collision-free cruise state near `x` m along the corridor.
    fn cruise_state_near(&self, x: f64) -> Result<State, AlgoError> {
        for k in 0..40 {
            let px = x + 0.5 * k as f64;
            for py in [0.0, 1.0, -1.0, 2.0, -2.0, 3.0, -3.0] {
                if self.forest.clearance(&Vector2::new(px, py), 1.0) > 0.5 {
                    return Ok(State::new(px, py, CRUISE, 0.0));
                }
            }
        }
        Err(AlgoError::NoFreePosition {
            x_m: x,
            height_m: 0.0,
            clearance_m: 0.5,
        })
    }
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut TaskRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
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
        ForestCost {
            forest: &self.forest,
            weights: self.settings.weights,
        }
    }

    fn observe(&self, x: &State, rng: &mut TaskRng, out: &mut [f64]) -> Result<(), AlgoError> {
        if out.len() != OBS_DIM {
            return Err(AlgoError::config(
                "ForestTask::observe(out.len())",
                out.len(),
                OBS_DIM.to_string(),
            ));
        }
        let sigma = if self.noisy {
            self.settings.observation_noise
        } else {
            0.0
        };
        out[0] = x[1];
        out[1] = x[2] + sigma * normal(rng);
        out[2] = x[3] + sigma * normal(rng);
        let p = Vector2::new(x[0], x[1]);
        for (b, o) in out[3..].iter_mut().enumerate() {
            let angle =
                -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * b as f64 / (BEAMS - 1) as f64;
            let dir = Vector2::new(angle.cos(), angle.sin());
            let range = (self.forest.ray(&p, &dir) + sigma * normal(rng)).clamp(0.0, MAX_RANGE);
            *o = range / MAX_RANGE;
        }
        Ok(())
    }

    fn failure(&self, x: &State) -> Option<Failure> {
        if x.iter().any(|v| !v.is_finite()) {
            return Some(Failure::Crash);
        }
        if self.forest.clearance(&Vector2::new(x[0], x[1]), 1.0) <= 0.0 {
            return Some(Failure::Crash);
        }
        (x[1].abs() > HALF_WIDTH).then_some(Failure::LeftEnvelope)
    }

    fn respawn(&mut self, last: &State, _rng: &mut TaskRng) -> Result<State, AlgoError> {
        let from = if last[0].is_finite() { last[0] } else { 0.0 };
        self.cruise_state_near(from + 5.0)
    }

    fn progress_m(&self, x: &State) -> f64 {
        x[0]
    }

    fn proprioceptive_dim(&self) -> usize {
        3
    }

    fn proprioceptive_jacobian(&self, _x: &State, out: &mut [f64]) {
        out.fill(0.0);
        // Rows: p_y, v_x, v_y; columns: the state tangent [p_x, p_y, v_x, v_y].
        out[1] = 1.0;
        out[4 + 2] = 1.0;
        out[8 + 3] = 1.0;
    }

    fn evaluation_flight(
        &self,
        _iteration: usize,
        flight: usize,
    ) -> Result<(Self, u64), AlgoError> {
        // The same fresh forests at every iteration (common random numbers).
        let world = self.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (flight as u64 + 1);
        let mut task = ForestTask::new(world, self.settings);
        task.noisy = false;
        Ok((task, world.rotate_left(17)))
    }

    fn evaluation_protocol(&self) -> EvalProtocol {
        EvalProtocol {
            flights: self.settings.eval_flights,
            max_flight_time_s: self.settings.eval_cap_s,
            control_noise: 0.0,
        }
    }
}
