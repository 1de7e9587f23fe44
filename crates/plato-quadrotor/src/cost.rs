//! The quadrotor navigation task cost of the paper, with a second-order
//! tangent-space expansion usable by iLQG.

use nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use plato_dynamics::quadrotor::{self, index};
use plato_ilqg::{Cost, StageExpansion, TerminalExpansion};
use plato_world::Scene;
use serde::{Deserialize, Serialize};

use crate::geometry::{rotation_error, smoothed_hinge};
use plato_algos::{AlgoError, check_f64};

/// Radius of the vehicle's collision sphere, metres (the original lab code's value).
pub const VEHICLE_RADIUS: f64 = 0.23;

/// Weights and targets of [`TaskCost`].
///
/// The stage cost at state `x = [p, q, v, ω]` and motor speeds `u` (rad/s) is
///
/// ```text
/// l(x, u) = w_v |v − v*|²                     (velocity, m/s)
///         + w_h (p_z − h*)²                   (height, m)
///         + w_q |Log(q*⁻¹ q)|²                (orientation, rotation vector, rad)
///         + w_ω |ω|²                          (angular velocity, rad/s)
///         + w_u |u − u_hover|²                (motor speeds, rad/s)
///         + w_o φ_δ(d_safe − sd(p))           (obstacles, m)
///         + w_c φ_δ(p_z − h_c)                (ceiling, optional, m)
/// ```
///
/// with the paper's weights as defaults (`w_u = 5e-3`, reading the paper's
/// "5^-3" as 5·10⁻³) except the obstacle weight `w_o` (see its field). `sd(p)` is the scene's signed distance from the
/// surface of the vehicle's collision sphere ([`vehicle_radius_m`](Self::vehicle_radius_m))
/// to the nearest obstacle or the ground, and `φ_δ` the smoothed hinge
/// (see [`TaskCost`]).
///
/// *Orientation*: the paper writes `|q − q*|²` on quaternions; this crate
/// uses the rotation-vector error `e = Log(q*⁻¹ q)` (`|e|` is the rotation
/// angle, sign-invariant in `q`). For small errors the quaternion distance is
/// `|q − q*|² ≈ |e|²/4`, so the default `w_q = 1e4` on `|e|²` is four times
/// stiffer than the literal quaternion reading; set `orientation_weight =
/// 2500` for that.
///
/// The target orientation `q*` is level with the body x axis along +x
/// (the identity). The target velocity `v*` is `target_speed_m_s` along +x
/// (or along the track's centre line if `follow_track`), plus an optional
/// lateral centring term (see [`TaskCostConfig::target_velocity`]); with
/// velocity commands the trainer replaces it by the command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskCostConfig {
    /// `w_v`, per (m/s)². Default 1e3. In `[0, 1e9]`.
    pub velocity_weight: f64,
    /// `w_h`, per m². Default 1e3. In `[0, 1e9]`.
    pub height_weight: f64,
    /// `w_q`, per rad². Default 1e4. In `[0, 1e9]`.
    pub orientation_weight: f64,
    /// `w_ω`, per (rad/s)². Default 250. In `[0, 1e9]`.
    pub angular_velocity_weight: f64,
    /// `w_u`, per (rad/s)². Default 5e-3. In `(0, 1e9]` (strictly positive:
    /// it keeps the control Hessian positive definite).
    pub control_weight: f64,
    /// `w_o`, per metre of hinge. Default 5e4; in `[0, 1e9]`. The paper
    /// prints 1e3, but with it this crate's MPC (short horizon, one
    /// iteration per step) trades collisions for velocity tracking: flying
    /// straight at a trunk costs `1e3 · (d_safe + 0.73 m)` per step at most,
    /// less than slowing down or side-stepping under the 1e3 velocity and
    /// 1e4 orientation weights. Measured in the default forest without
    /// noise, 60 s per seed, 4 seeds: 17 crashes per minute with 1e3, 1–7
    /// with 1e4, 0 with 3e4 (horizon ≥ 15) and 0 with 5e4 (horizon ≥ 10).
    pub obstacle_weight: f64,
    /// `d_safe`: clearance (m) between the collision sphere and the nearest
    /// obstacle below which the hinge is active. Default 0.5 m: with the
    /// 0.23 m sphere the penalty starts 0.73 m from an obstacle's surface,
    /// which leaves the MPC about a second of warning at 2 m/s while
    /// still fitting through the forest's typical 1.5 m gaps
    /// (two trunks of 0.5 m radius 2.5 m apart). In `[0, 10]` m.
    pub d_safe_m: f64,
    /// Width `δ` (m) of the quadratic zone of the smoothed hinge. Default
    /// 0.1 m. In `(0, 10]` m.
    pub hinge_width_m: f64,
    /// Radius (m) of the collision sphere used for the signed distance.
    /// Default [`VEHICLE_RADIUS`] = 0.23 m. In `[0, 10]` m.
    pub vehicle_radius_m: f64,
    /// Target speed (m/s). Default 2 (forest); the paper uses 6 in the
    /// canyon. In `[0, 50]` m/s.
    pub target_speed_m_s: f64,
    /// Target height `h*` (m) above the ground. Default 1.2 m. In
    /// `(0, 1e3]` m.
    pub target_height_m: f64,
    /// If true the target velocity points along the track's centre line at
    /// the vehicle's x (canyon); if false along +x (forest, the paper).
    /// Default false.
    pub follow_track: bool,
    /// Lateral centring gain `k_c` (1/s): a target lateral velocity
    /// `−k_c · (y − y_track)`, saturated at `max_centring_speed_m_s`, is
    /// added to `v*`. Default 0 (off). In `[0, 100]` 1/s.
    pub centring_gain_per_s: f64,
    /// Saturation of the centring velocity (m/s). Default 0.5. In `[0, 50]`.
    pub max_centring_speed_m_s: f64,
    /// Multiplier of the state terms in the terminal cost (the terminal cost
    /// is the stage cost without the control term, times this). Default 1.
    /// In `[0, 1e6]`.
    pub terminal_weight: f64,
    /// An optional soft ceiling below the flight envelope's height bound
    /// (see [`CeilingConfig`]). None by default (the paper's cost).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<CeilingConfig>,
}

/// The ceiling term `w_c φ_δ(p_z − h_c)` of [`TaskCostConfig`]: zero below
/// the height `h_c`, the obstacles' smoothed hinge (width
/// [`TaskCostConfig::hinge_width_m`]) above it, with the same Gauss–Newton
/// curvature. It makes the task cost steep, and its curvature large, as the
/// vehicle climbs toward the envelope's ceiling
/// ([`FlightEnvelope::max_height_m`](crate::FlightEnvelope::max_height_m)),
/// which the quadratic height term alone does not: its curvature is the
/// same at any height, so a KL trust region on the teacher's cost model
/// (plato-algos' `trust_region` λ adaptation) cannot see a climb coming
/// (docs/experiments/strict/exits).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CeilingConfig {
    /// `w_c`, per metre of hinge. Default 5e4 (the obstacle weight). In
    /// `(0, 1e9]`.
    pub weight: f64,
    /// `h_c` (m above the ground), where the hinge starts. Default 3 m, one
    /// metre below the default envelope. In `(0, 1e3]` m.
    pub height_m: f64,
}

impl Default for CeilingConfig {
    fn default() -> Self {
        Self {
            weight: 5e4,
            height_m: 3.0,
        }
    }
}

impl CeilingConfig {
    /// Checks both fields; the error names the field and its range.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), AlgoError> {
        check_f64(
            "TaskCostConfig::ceiling.weight",
            self.weight,
            |x| x > 0.0 && x <= 1e9,
            "a weight in (0, 1e9]",
        )?;
        check_f64(
            "TaskCostConfig::ceiling.height_m",
            self.height_m,
            |x| x > 0.0 && x <= 1e3,
            "a height in (0, 1000] m",
        )
    }

    /// The term's value, its derivative in `p_z` and its Gauss–Newton
    /// curvature at height `z` (m), with hinge width `delta` (m).
    pub(crate) fn terms(&self, z: f64, delta: f64) -> (f64, f64, f64) {
        let (phi, dphi, curv) = smoothed_hinge(z - self.height_m, delta);
        (self.weight * phi, self.weight * dphi, self.weight * curv)
    }
}

impl Default for TaskCostConfig {
    fn default() -> Self {
        Self {
            velocity_weight: 1e3,
            height_weight: 1e3,
            orientation_weight: 1e4,
            angular_velocity_weight: 250.0,
            control_weight: 5e-3,
            obstacle_weight: 5e4,
            d_safe_m: 0.5,
            hinge_width_m: 0.1,
            vehicle_radius_m: VEHICLE_RADIUS,
            target_speed_m_s: 2.0,
            target_height_m: 1.2,
            follow_track: false,
            centring_gain_per_s: 0.0,
            max_centring_speed_m_s: 0.5,
            terminal_weight: 1.0,
            ceiling: None,
        }
    }
}

impl TaskCostConfig {
    /// The forest task: 2 m/s along +x (the default).
    pub fn forest() -> Self {
        Self::default()
    }

    /// The canyon task: 6 m/s along the canyon's centre line, with a
    /// centring gain of 0.5 1/s (at most 1 m/s) keeping the vehicle off the
    /// walls on long flights.
    pub fn canyon() -> Self {
        Self {
            target_speed_m_s: 6.0,
            follow_track: true,
            centring_gain_per_s: 0.5,
            max_centring_speed_m_s: 1.0,
            ..Self::default()
        }
    }

    /// Checks every field; the error names the field and its range.
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), AlgoError> {
        let w = |name: &str, v: f64| {
            check_f64(
                &format!("TaskCostConfig::{name}"),
                v,
                |x| (0.0..=1e9).contains(&x),
                "a weight in [0, 1e9]",
            )
        };
        w("velocity_weight", self.velocity_weight)?;
        w("height_weight", self.height_weight)?;
        w("orientation_weight", self.orientation_weight)?;
        w("angular_velocity_weight", self.angular_velocity_weight)?;
        w("obstacle_weight", self.obstacle_weight)?;
        check_f64(
            "TaskCostConfig::control_weight",
            self.control_weight,
            |x| x > 0.0 && x <= 1e9,
            "a weight in (0, 1e9]",
        )?;
        check_f64(
            "TaskCostConfig::d_safe_m",
            self.d_safe_m,
            |x| (0.0..=10.0).contains(&x),
            "a clearance in [0, 10] m",
        )?;
        check_f64(
            "TaskCostConfig::hinge_width_m",
            self.hinge_width_m,
            |x| x > 0.0 && x <= 10.0,
            "a width in (0, 10] m",
        )?;
        check_f64(
            "TaskCostConfig::vehicle_radius_m",
            self.vehicle_radius_m,
            |x| (0.0..=10.0).contains(&x),
            "a radius in [0, 10] m",
        )?;
        check_f64(
            "TaskCostConfig::target_speed_m_s",
            self.target_speed_m_s,
            |x| (0.0..=50.0).contains(&x),
            "a speed in [0, 50] m/s",
        )?;
        check_f64(
            "TaskCostConfig::target_height_m",
            self.target_height_m,
            |x| x > 0.0 && x <= 1e3,
            "a height in (0, 1000] m",
        )?;
        check_f64(
            "TaskCostConfig::centring_gain_per_s",
            self.centring_gain_per_s,
            |x| (0.0..=100.0).contains(&x),
            "a gain in [0, 100] 1/s",
        )?;
        check_f64(
            "TaskCostConfig::max_centring_speed_m_s",
            self.max_centring_speed_m_s,
            |x| (0.0..=50.0).contains(&x),
            "a speed in [0, 50] m/s",
        )?;
        check_f64(
            "TaskCostConfig::terminal_weight",
            self.terminal_weight,
            |x| (0.0..=1e6).contains(&x),
            "a multiplier in [0, 1e6]",
        )?;
        self.ceiling
            .as_ref()
            .map_or(Ok(()), CeilingConfig::validate)
    }

    /// The target velocity `v*` (world frame, m/s) for a vehicle at
    /// `position` (m): `target_speed_m_s` along +x, or along the track's
    /// heading at `position.x` if `follow_track`; plus the saturated lateral
    /// centring velocity `−k_c (y − y_track(x))` perpendicular to it. Its
    /// vertical component is 0 (height is held by the height term).
    pub fn target_velocity(&self, scene: &dyn Scene, position: &Vector3<f64>) -> Vector3<f64> {
        let needs_track = self.follow_track || self.centring_gain_per_s > 0.0;
        let (heading, y_track) = if needs_track && position.x.is_finite() {
            let tp = scene.track_point(position.x);
            (if self.follow_track { tp.heading } else { 0.0 }, tp.y)
        } else {
            (0.0, position.y)
        };
        let along = Vector3::new(heading.cos(), heading.sin(), 0.0);
        let left = Vector3::new(-heading.sin(), heading.cos(), 0.0);
        let mut v = along * self.target_speed_m_s;
        if self.centring_gain_per_s > 0.0 && position.y.is_finite() {
            // Lateral offset measured perpendicular to the track direction.
            let offset = (position.y - y_track) * heading.cos();
            let lateral = (-self.centring_gain_per_s * offset)
                .clamp(-self.max_centring_speed_m_s, self.max_centring_speed_m_s);
            v += left * lateral;
        }
        v
    }
}

/// The task cost `l(x, u)` of [`TaskCostConfig`] on one scene, as a
/// [`Cost<13, 12, 4>`](Cost) for the quadrotor
/// (`[p, q (w x y z), v, ω]`, tangent `[dp, dθ (body), dv, dω]`).
///
/// # Expansion
///
/// The expansion is of Gauss–Newton type, so `lxx` is positive
/// semi-definite and `luu = 2 w_u I` positive definite:
///
/// * velocity, height, angular-velocity and control terms are quadratic and
///   expanded exactly;
/// * orientation: `lx = 2 w_q Jᵀ e`, `lxx = 2 w_q Jᵀ J` with
///   `J = ∂e/∂dθ = J_r⁻¹(e)` the inverse right Jacobian of SO(3) (the
///   gradient is exact; the Hessian omits `Σ e_i ∇²e_i`, which is `O(|e|)`);
/// * obstacles: with `s = d_safe − sd(p)` and `g = ∇sd(p)` (unit), the
///   smoothed hinge
///   `φ_δ(s) = 0 (s ≤ 0), s²/(2δ) (0 < s < δ), s − δ/2 (s ≥ δ)`
///   has gradient `lx_p = −w_o φ_δ'(s) g` and Gauss–Newton Hessian
///   `lxx_pp = w_o c(s) g gᵀ` with `c(s) = φ_δ'(s)² / (2 φ_δ(s))`, the
///   curvature of `φ_δ` written as a squared residual: exactly `1/δ` in
///   the quadratic zone, `1/(2s − δ)` in the linear zone (where the exact
///   curvature is 0 and a pure gradient would leave the obstacle invisible to
///   the Riccati recursion). The curvature of the distance field itself
///   (`−w_o φ' ∇²sd`, negative semi-definite around convex obstacles) is
///   dropped.
///
/// The terminal cost is the state part of the stage cost times
/// [`TaskCostConfig::terminal_weight`].
#[derive(Clone, Copy)]
pub struct TaskCost<'a> {
    scene: &'a dyn Scene,
    config: TaskCostConfig,
    target_velocity: Vector3<f64>,
    target_orientation: UnitQuaternion<f64>,
    hover: SVector<f64, 4>,
}

impl std::fmt::Debug for TaskCost<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TaskCost")
            .field("config", &self.config)
            .field("target_velocity", &self.target_velocity)
            .field("hover", &self.hover)
            .finish_non_exhaustive()
    }
}

/// Parts of the state the cost reads.
struct Parts {
    p: Vector3<f64>,
    e: Vector3<f64>,
    j: Matrix3<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
}

impl<'a> TaskCost<'a> {
    /// The cost on `scene` with target velocity `config.target_velocity`
    /// evaluated at the origin of the track, and hover motor speeds
    /// `hover` (rad/s; e.g. [`Quadrotor::hover_control`](plato_dynamics::Quadrotor::hover_control)).
    ///
    /// # Errors
    /// [`AlgoError::InvalidConfig`] if the configuration is invalid or
    /// `hover` is not finite.
    pub fn new(
        scene: &'a dyn Scene,
        config: TaskCostConfig,
        hover: SVector<f64, 4>,
    ) -> Result<Self, AlgoError> {
        config.validate()?;
        if hover.iter().any(|h| !h.is_finite()) {
            return Err(AlgoError::config(
                "TaskCost::hover",
                format!("{hover:?}"),
                "finite motor speeds in rad/s",
            ));
        }
        let target_velocity = Vector3::new(config.target_speed_m_s, 0.0, 0.0);
        Ok(Self::from_valid(scene, config, hover, target_velocity))
    }

    /// Builds from an already validated configuration (no checks).
    pub(crate) fn from_valid(
        scene: &'a dyn Scene,
        config: TaskCostConfig,
        hover: SVector<f64, 4>,
        target_velocity: Vector3<f64>,
    ) -> Self {
        Self {
            scene,
            config,
            target_velocity,
            target_orientation: UnitQuaternion::identity(),
            hover,
        }
    }

    /// Replaces the target velocity `v*` (world frame, m/s). Non-finite
    /// components are replaced by 0.
    pub fn set_target_velocity(&mut self, v: Vector3<f64>) {
        self.target_velocity = v.map(|c| if c.is_finite() { c } else { 0.0 });
    }

    /// Builder form of [`set_target_velocity`](Self::set_target_velocity).
    pub fn with_target_velocity(mut self, v: Vector3<f64>) -> Self {
        self.set_target_velocity(v);
        self
    }

    /// The target velocity `v*` (world frame, m/s).
    pub fn target_velocity(&self) -> Vector3<f64> {
        self.target_velocity
    }

    /// The configuration.
    pub fn config(&self) -> &TaskCostConfig {
        &self.config
    }

    /// The obstacle term `w_o φ_δ(d_safe − sd(p))` alone, at position `p` (m).
    pub fn obstacle_cost(&self, p: &Vector3<f64>) -> f64 {
        let sd = self.scene.signed_distance(p, self.config.vehicle_radius_m);
        let s = self.config.d_safe_m - sd.distance;
        self.config.obstacle_weight * smoothed_hinge(s, self.config.hinge_width_m).0
    }

    /// The ceiling term's value, `p_z` derivative and Gauss–Newton curvature
    /// at height `z` (m); zeros without a ceiling.
    fn ceiling_terms(&self, z: f64) -> (f64, f64, f64) {
        self.config.ceiling.map_or((0.0, 0.0, 0.0), |ceiling| {
            ceiling.terms(z, self.config.hinge_width_m)
        })
    }

    fn parts(&self, x: &SVector<f64, 13>) -> Parts {
        let q = quadrotor::orientation(x);
        let (e, j) = rotation_error(&q, &self.target_orientation);
        Parts {
            p: quadrotor::position(x),
            e,
            j,
            v: quadrotor::velocity(x),
            w: quadrotor::angular_velocity(x),
        }
    }

    /// State part of the stage cost (everything but the control term).
    fn state_cost(&self, x: &SVector<f64, 13>) -> f64 {
        let c = &self.config;
        let s = self.parts(x);
        let dv = s.v - self.target_velocity;
        let dh = s.p.z - c.target_height_m;
        let value = c.velocity_weight * dv.norm_squared()
            + c.height_weight * dh * dh
            + c.orientation_weight * s.e.norm_squared()
            + c.angular_velocity_weight * s.w.norm_squared()
            + self.obstacle_cost(&s.p)
            + self.ceiling_terms(s.p.z).0;
        finite_or_max(value)
    }

    /// Writes the state part of the expansion into `lx`, `lxx` (scaled by
    /// `scale`) and returns the scaled state cost.
    fn state_expansion(
        &self,
        x: &SVector<f64, 13>,
        scale: f64,
        lx: &mut SVector<f64, 12>,
        lxx: &mut nalgebra::SMatrix<f64, 12, 12>,
    ) -> f64 {
        let c = &self.config;
        lx.fill(0.0);
        lxx.fill(0.0);
        if x.iter().any(|v| !v.is_finite()) {
            // No usable expansion; the solver rejects the (infinite) cost.
            return f64::MAX;
        }
        let s = self.parts(x);
        // Velocity.
        let dv = s.v - self.target_velocity;
        let tv = index::TANGENT_VELOCITY;
        for i in 0..3 {
            lx[tv + i] = 2.0 * c.velocity_weight * dv[i];
            lxx[(tv + i, tv + i)] = 2.0 * c.velocity_weight;
        }
        // Height, and the ceiling's hinge (Gauss-Newton curvature).
        let dh = s.p.z - c.target_height_m;
        let (ceiling, ceiling_slope, ceiling_curv) = self.ceiling_terms(s.p.z);
        lx[2] += 2.0 * c.height_weight * dh + ceiling_slope;
        lxx[(2, 2)] += 2.0 * c.height_weight + ceiling_curv;
        // Orientation (Gauss-Newton).
        let tr = index::TANGENT_ROTATION;
        let g_rot = 2.0 * c.orientation_weight * s.j.tr_mul(&s.e);
        let h_rot = 2.0 * c.orientation_weight * s.j.tr_mul(&s.j);
        lx.fixed_rows_mut::<3>(tr).copy_from(&g_rot);
        lxx.fixed_view_mut::<3, 3>(tr, tr).copy_from(&h_rot);
        // Angular velocity.
        let tw = index::TANGENT_ANGULAR_VELOCITY;
        for i in 0..3 {
            lx[tw + i] = 2.0 * c.angular_velocity_weight * s.w[i];
            lxx[(tw + i, tw + i)] = 2.0 * c.angular_velocity_weight;
        }
        // Obstacles (smoothed hinge, Gauss-Newton curvature).
        let sd = self.scene.signed_distance(&s.p, c.vehicle_radius_m);
        let arg = c.d_safe_m - sd.distance;
        let (phi, dphi, curv) = smoothed_hinge(arg, c.hinge_width_m);
        let mut obstacle = 0.0;
        if phi > 0.0 && sd.gradient.iter().all(|g| g.is_finite()) {
            let g = sd.gradient;
            obstacle = c.obstacle_weight * phi;
            let gp = -c.obstacle_weight * dphi * g;
            for i in 0..3 {
                lx[i] += gp[i];
            }
            let hp = c.obstacle_weight * curv * g * g.transpose();
            let mut block = lxx.fixed_view_mut::<3, 3>(0, 0);
            block += hp;
        } else if phi > 0.0 {
            obstacle = c.obstacle_weight * phi;
        }
        let value = c.velocity_weight * dv.norm_squared()
            + c.height_weight * dh * dh
            + c.orientation_weight * s.e.norm_squared()
            + c.angular_velocity_weight * s.w.norm_squared()
            + obstacle
            + ceiling;
        if scale != 1.0 {
            *lx *= scale;
            *lxx *= scale;
        }
        finite_or_max(scale * value)
    }
}

/// A non-finite cost (e.g. from a NaN state inside a line-search trial)
/// becomes `f64::MAX` so the solver rejects it, never NaN.
#[inline]
fn finite_or_max(v: f64) -> f64 {
    if v.is_finite() { v } else { f64::MAX }
}

impl Cost<13, 12, 4> for TaskCost<'_> {
    fn stage_cost(&self, _knot: usize, x: &SVector<f64, 13>, u: &SVector<f64, 4>) -> f64 {
        let du = u - self.hover;
        finite_or_max(self.state_cost(x) + self.config.control_weight * du.norm_squared())
    }

    fn stage_expansion(
        &self,
        _knot: usize,
        x: &SVector<f64, 13>,
        u: &SVector<f64, 4>,
        out: &mut StageExpansion<12, 4>,
    ) -> f64 {
        let state = self.state_expansion(x, 1.0, &mut out.lx, &mut out.lxx);
        let du = u - self.hover;
        let wu = self.config.control_weight;
        out.lu = 2.0 * wu * du;
        out.luu = nalgebra::SMatrix::<f64, 4, 4>::identity() * (2.0 * wu);
        out.lux.fill(0.0);
        if !out.lu.iter().all(|v| v.is_finite()) {
            out.lu.fill(0.0);
        }
        finite_or_max(state + wu * du.norm_squared())
    }

    fn terminal_cost(&self, x: &SVector<f64, 13>) -> f64 {
        finite_or_max(self.config.terminal_weight * self.state_cost(x))
    }

    fn terminal_expansion(&self, x: &SVector<f64, 13>, out: &mut TerminalExpansion<12>) -> f64 {
        self.state_expansion(x, self.config.terminal_weight, &mut out.lx, &mut out.lxx)
    }
}
