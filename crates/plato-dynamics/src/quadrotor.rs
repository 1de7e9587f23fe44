//! A quadrotor with the rotor-drag model of Martin & Salaün (2010), with the
//! AscTec Hummingbird parameters used by the RotorS simulator.
//!
//! # Frames and layout
//!
//! * **World frame**: z up, gravity `(0, 0, −g)`.
//! * **Body frame** (FLU): x forward, y left, z up along the rotor axes.
//! * **Orientation** `q` is the unit quaternion that maps body vectors to
//!   world vectors, `a_world = R(q) a_body`, stored **scalar first**
//!   `(w, x, y, z)` at state indices 3..7. (nalgebra's `Quaternion::coords`
//!   is scalar *last*; use [`orientation`] and [`state_from_parts`] to
//!   convert.)
//! * **Rotor layout: plus (+) configuration**, arm length `l`: rotor 0 front
//!   `(l, 0, 0)`, rotor 1 left `(0, l, 0)`, rotor 2 back `(−l, 0, 0)`, rotor 3
//!   right `(0, −l, 0)`. Rotors 0 and 2 spin counter-clockwise seen from above
//!   (spin vector +z, `s = +1`), rotors 1 and 3 clockwise (`s = −1`); the
//!   control vector is `u = [ω₀, ω₁, ω₂, ω₃]` in rad/s, in this order.
//!
//! Sign conventions that follow (and are tested): speeding up rotor 1 (left)
//! relative to rotor 3 (right) gives a positive roll rate about body +x (left
//! side rises); speeding up rotor 0 (front) relative to rotor 2 gives a
//! negative pitch rate about body +y (nose rises); speeding up the clockwise
//! pair 1, 3 relative to 0, 2 gives a positive yaw rate about body +z
//! (counter-clockwise seen from above).
//!
//! # State and tangent space
//!
//! `x = [p (3, world, m), q (4, w x y z), v (3, world, m/s), ω (3, body,
//! rad/s)]`, 13 numbers (see [`index`]). The tangent space has 12:
//! `dx = [dp, dθ, dv, dω]` with a **body-frame** rotation vector `dθ`
//! (radians): `x ⊕ dx` has orientation `q ⊗ exp(dθ/2)`, and
//! `x₁ ⊖ x₀` has `dθ = 2 log(q₀* ⊗ q₁)` on the short arc (|dθ| ≤ π).
//!
//! # Model
//!
//! With thrust `Tᵢ = k_f ωᵢ²`, rotor positions `rᵢ`, the projection
//! `P = diag(1, 1, 0)` onto the rotor plane and the body air velocity at each
//! rotor `aᵢ = R(q)ᵀ v + ω × rᵢ` (still air), each rotor applies, in the body
//! frame,
//!
//! * force `Fᵢ = Tᵢ e_z − c_d |ωᵢ| P aᵢ` (thrust plus rotor drag, which
//!   opposes the air velocity's in-plane part) at `rᵢ`;
//! * yaw reaction moment `−sᵢ k_m Tᵢ e_z`;
//! * rolling moment `−sᵢ μ |ωᵢ| P aᵢ` (blade-flapping moment about the
//!   in-plane air-velocity axis, the RotorS convention).
//!
//! The continuous dynamics are
//!
//! ```text
//! p' = v
//! q' = ½ q ⊗ (0, ω)
//! m v' = m (0, 0, −g) + R(q) Σ Fᵢ
//! J ω' = Σ (rᵢ × Fᵢ − sᵢ k_m Tᵢ e_z − sᵢ μ |ωᵢ| P aᵢ) − ω × J ω
//! ```
//!
//! The drag forces' moments `rᵢ × (−c_d |ωᵢ| P aᵢ)` are included; with all
//! rotors in the body xy plane they only act about body z (yaw damping and a
//! velocity-dependent yaw term for unequal rotor speeds).
//!
//! One [`Dynamics::step`] is classical RK4 over the control period `dt` with
//! `u` held constant (zero-order hold), evaluated on the 13-vector (inside a
//! stage the quaternion may leave the unit sphere by O(dt²) and `R(q)` is used
//! in its homogeneous quadratic form, which keeps RK4 fourth-order), followed
//! by renormalisation of `q`. Because the motor speeds are clamped into
//! `[motor_speed_min, motor_speed_max]` with `motor_speed_min ≥ 0`,
//! `|ωᵢ| = ωᵢ`; the derivative of `|ωᵢ|` is taken as `+1` (the one-sided
//! derivative inside the box, also at `ωᵢ = 0`).
//!
//! # Robustness
//!
//! [`Dynamics::step`] never returns NaN or infinity for a finite input state
//! with a nonzero quaternion: controls are clamped into the motor box (NaN →
//! `motor_speed_min`), the input quaternion is renormalised, and positions, velocities and angular velocities are saturated
//! componentwise at [`POSITION_LIMIT`], [`VELOCITY_LIMIT`] and
//! [`ANGULAR_VELOCITY_LIMIT`] (far outside any flight envelope, where the
//! model is meaningless anyway). Non-finite state components propagate to the
//! output, and so does an all-zero quaternion, which has no orientation (no
//! normalisation of it is meaningful): the step returns a NaN orientation
//! (and NaN velocities and Jacobians), which callers count as a failure like
//! any non-finite state. Use [`Quadrotor::validate_state`],
//! [`Quadrotor::try_step`] or [`try_state_from_parts`] to get an error instead.
//!
//! # Jacobians
//!
//! [`Dynamics::step_with_jacobians`] differentiates the RK4 step exactly (up
//! to rounding): each stage's continuous Jacobian is formed analytically and
//! the stage sensitivities are chained in closed form, then mapped into the
//! tangent spaces at the input and output states, including the final
//! renormalisation: an input rotation `dθ` enters as `dq = ½ q ⊗ (0, dθ)`,
//! and a perturbation `dq̃` of the un-normalised RK4 quaternion leaves as
//! `dθ₊ = (2/|q̃|) Im(q₊* ⊗ dq̃)` (the normalisation's radial part drops
//! out). No finite differences are involved; see [`crate::check`] for the
//! checker used to test it. Each RK4 stage costs one 10 × 10 stage Jacobian
//! (minus its structural zeros) times 13 sensitivity directions, about 1,070
//! multiply-adds on fixed-size arrays, with no allocation: about 1.2 µs per
//! call in total on the reference machine (see `docs/BENCHMARKS.md`).

use nalgebra::{Matrix3x4, Quaternion, SMatrix, SVector, UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::dynamics::Dynamics;
use crate::error::DynamicsError;
use crate::so3;

/// A quadrotor state: `[p (3), q (4, w x y z), v (3), ω (3)]`.
pub type State = SVector<f64, 13>;
/// A quadrotor tangent vector: `[dp (3), dθ (3, body), dv (3), dω (3)]`.
pub type Tangent = SVector<f64, 12>;
/// Motor angular velocities `[ω₀, ω₁, ω₂, ω₃]`, rad/s.
pub type Control = SVector<f64, 4>;

/// Start indices of the blocks of [`State`] and [`Tangent`] vectors.
pub mod index {
    /// Position `p` (world, m): state indices 0..3.
    pub const POSITION: usize = 0;
    /// Orientation quaternion `(w, x, y, z)`: state indices 3..7.
    pub const ORIENTATION: usize = 3;
    /// Linear velocity `v` (world, m/s): state indices 7..10.
    pub const VELOCITY: usize = 7;
    /// Angular velocity `ω` (body, rad/s): state indices 10..13.
    pub const ANGULAR_VELOCITY: usize = 10;
    /// Tangent position block `dp`: tangent indices 0..3.
    pub const TANGENT_POSITION: usize = 0;
    /// Tangent rotation block `dθ` (body frame, rad): tangent indices 3..6.
    pub const TANGENT_ROTATION: usize = 3;
    /// Tangent velocity block `dv`: tangent indices 6..9.
    pub const TANGENT_VELOCITY: usize = 6;
    /// Tangent angular-velocity block `dω`: tangent indices 9..12.
    pub const TANGENT_ANGULAR_VELOCITY: usize = 9;
}

/// Saturation of each position component inside [`Dynamics::step`], metres.
pub const POSITION_LIMIT: f64 = 1e9;
/// Saturation of each linear-velocity component inside [`Dynamics::step`], m/s.
pub const VELOCITY_LIMIT: f64 = 1e3;
/// Saturation of each angular-velocity component inside [`Dynamics::step`], rad/s.
pub const ANGULAR_VELOCITY_LIMIT: f64 = 1e3;

/// Position `p` (world frame, metres).
pub fn position(x: &State) -> Vector3<f64> {
    x.fixed_rows::<3>(index::POSITION).into_owned()
}

/// Orientation as a nalgebra unit quaternion (normalised; the identity if the
/// stored quaternion is zero or not finite).
pub fn orientation(x: &State) -> UnitQuaternion<f64> {
    let q = x.fixed_rows::<4>(index::ORIENTATION).into_owned();
    match so3::normalize(&q) {
        Some(q) => UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3])),
        None => UnitQuaternion::identity(),
    }
}

/// Orientation quaternion exactly as stored, `(w, x, y, z)`.
pub fn orientation_wxyz(x: &State) -> Vector4<f64> {
    x.fixed_rows::<4>(index::ORIENTATION).into_owned()
}

/// Linear velocity `v` (world frame, m/s).
pub fn velocity(x: &State) -> Vector3<f64> {
    x.fixed_rows::<3>(index::VELOCITY).into_owned()
}

/// Angular velocity `ω` (body frame, rad/s).
pub fn angular_velocity(x: &State) -> Vector3<f64> {
    x.fixed_rows::<3>(index::ANGULAR_VELOCITY).into_owned()
}

/// Assemble a state from position (m, world), orientation (body to world),
/// linear velocity (m/s, world) and angular velocity (rad/s, body).
///
/// The quaternion is stored as given. A `UnitQuaternion` built with
/// `new_unchecked` from a zero quaternion gives a state that
/// [`Dynamics::step`] maps to NaN; [`try_state_from_parts`] checks instead.
pub fn state_from_parts(
    p: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
) -> State {
    let mut x = State::zeros();
    x.fixed_rows_mut::<3>(index::POSITION).copy_from(p);
    x[index::ORIENTATION] = q.w;
    x[index::ORIENTATION + 1] = q.i;
    x[index::ORIENTATION + 2] = q.j;
    x[index::ORIENTATION + 3] = q.k;
    x.fixed_rows_mut::<3>(index::VELOCITY).copy_from(v);
    x.fixed_rows_mut::<3>(index::ANGULAR_VELOCITY).copy_from(w);
    x
}

/// Checked [`state_from_parts`] from a raw quaternion `q = (w, x, y, z)`
/// (any nonzero scale; it is normalised, its sign kept).
///
/// # Errors
/// [`DynamicsError::InvalidState`] for a non-finite component, a component
/// beyond the saturation limits, or a zero quaternion (see
/// [`Quadrotor::validate_state`]).
pub fn try_state_from_parts(
    p: &Vector3<f64>,
    q: &Vector4<f64>,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
) -> Result<State, DynamicsError> {
    let mut x = state_at_rest(p);
    x.fixed_rows_mut::<4>(index::ORIENTATION).copy_from(q);
    x.fixed_rows_mut::<3>(index::VELOCITY).copy_from(v);
    x.fixed_rows_mut::<3>(index::ANGULAR_VELOCITY).copy_from(w);
    checked_state(&x)
}

/// The checks of [`Quadrotor::validate_state`] (they need no parameters).
fn checked_state(x: &State) -> Result<State, DynamicsError> {
    if x.iter().any(|c| !c.is_finite()) {
        return Err(DynamicsError::InvalidState {
            reason: "a component is not finite",
        });
    }
    if position(x).amax() > POSITION_LIMIT {
        return Err(DynamicsError::InvalidState {
            reason: "a position component exceeds POSITION_LIMIT (1e9 m)",
        });
    }
    if velocity(x).amax() > VELOCITY_LIMIT {
        return Err(DynamicsError::InvalidState {
            reason: "a velocity component exceeds VELOCITY_LIMIT (1e3 m/s)",
        });
    }
    if angular_velocity(x).amax() > ANGULAR_VELOCITY_LIMIT {
        return Err(DynamicsError::InvalidState {
            reason: "an angular velocity component exceeds ANGULAR_VELOCITY_LIMIT (1e3 rad/s)",
        });
    }
    let q = so3::normalize(&orientation_wxyz(x)).ok_or(DynamicsError::InvalidState {
        reason: "the orientation quaternion (state indices 3..7) is zero and has no orientation",
    })?;
    let mut out = *x;
    out.fixed_rows_mut::<4>(index::ORIENTATION).copy_from(&q);
    Ok(out)
}

/// A level vehicle at rest at position `p` (metres).
pub fn state_at_rest(p: &Vector3<f64>) -> State {
    state_from_parts(
        p,
        &UnitQuaternion::identity(),
        &Vector3::zeros(),
        &Vector3::zeros(),
    )
}

/// Physical parameters of [`Quadrotor`]. [`Default`] is the AscTec
/// Hummingbird of the RotorS simulator with a 0.03 s control period.
///
/// Serialises with serde; missing fields take their default values, unknown
/// fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuadrotorParams {
    /// Vehicle mass `m`, kg. Must be finite and > 0. Default 0.68.
    pub mass: f64,
    /// Distance from the centre of mass to each rotor axis `l`, m. Must be
    /// finite and > 0. Default 0.17.
    pub arm_length: f64,
    /// Principal moments of inertia `(J_xx, J_yy, J_zz)` about the body axes,
    /// kg m². Each must be finite and > 0, and they must satisfy the
    /// triangle inequality of a rigid body. Default (0.007, 0.007, 0.012).
    pub inertia: [f64; 3],
    /// Thrust coefficient `k_f` (thrust `k_f ωᵢ²` along body z), N s².
    /// Must be finite and > 0. Default 8.54858e-6.
    pub thrust_coefficient: f64,
    /// Rotor moment constant `k_m` (yaw reaction moment `k_m Tᵢ` per rotor),
    /// m. Must be finite and ≥ 0. Default 0.016.
    pub moment_constant: f64,
    /// Rotor drag coefficient `c_d` (force `c_d |ωᵢ|` times the in-plane air
    /// velocity), N s² / m. Must be finite and ≥ 0. Default 8.06428e-5.
    pub rotor_drag_coefficient: f64,
    /// Rolling moment coefficient `μ` (moment `μ |ωᵢ|` times the in-plane air
    /// velocity, about that velocity's axis), N s². Must be finite and ≥ 0.
    /// Default 1e-6.
    pub rolling_moment_coefficient: f64,
    /// Gravitational acceleration `g` (acts along world −z), m/s². Must be
    /// finite and ≥ 0. Default 9.81.
    pub gravity: f64,
    /// Lower motor speed bound, rad/s. Must be finite and ≥ 0 (the model uses
    /// `|ωᵢ| = ωᵢ`) and at most the hover speed. Default 0.
    pub motor_speed_min: f64,
    /// Upper motor speed bound, rad/s. Must be finite, > `motor_speed_min`
    /// and at least the hover speed `sqrt(m g / (4 k_f))`. Default 838.
    pub motor_speed_max: f64,
    /// Control period (zero-order hold) of one step, s. Must be finite and in
    /// (0, 1]. Default 0.03 (the MPC knot spacing).
    pub dt: f64,
}

impl Default for QuadrotorParams {
    fn default() -> Self {
        Self {
            mass: 0.68,
            arm_length: 0.17,
            inertia: [0.007, 0.007, 0.012],
            thrust_coefficient: 8.54858e-6,
            moment_constant: 0.016,
            rotor_drag_coefficient: 8.06428e-5,
            rolling_moment_coefficient: 1e-6,
            gravity: 9.81,
            motor_speed_min: 0.0,
            motor_speed_max: 838.0,
            dt: 0.03,
        }
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), DynamicsError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            field,
            value,
            allowed: "finite and > 0",
        })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), DynamicsError> {
    if value >= 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            field,
            value,
            allowed: "finite and >= 0",
        })
    }
}

impl QuadrotorParams {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        positive("mass", self.mass)?;
        positive("arm_length", self.arm_length)?;
        let names = ["inertia[0]", "inertia[1]", "inertia[2]"];
        for (name, &j) in names.iter().zip(&self.inertia) {
            positive(name, j)?;
        }
        for (k, &field) in names.iter().enumerate() {
            let (a, b, c) = (
                self.inertia[k],
                self.inertia[(k + 1) % 3],
                self.inertia[(k + 2) % 3],
            );
            if a > b + c {
                return Err(DynamicsError::InvalidParameter {
                    field,
                    value: a,
                    allowed: "at most the sum of the other two principal moments (rigid body)",
                });
            }
        }
        positive("thrust_coefficient", self.thrust_coefficient)?;
        non_negative("moment_constant", self.moment_constant)?;
        non_negative("rotor_drag_coefficient", self.rotor_drag_coefficient)?;
        non_negative(
            "rolling_moment_coefficient",
            self.rolling_moment_coefficient,
        )?;
        non_negative("gravity", self.gravity)?;
        non_negative("motor_speed_min", self.motor_speed_min)?;
        if !(self.motor_speed_max > self.motor_speed_min && self.motor_speed_max.is_finite()) {
            return Err(DynamicsError::InvalidParameter {
                field: "motor_speed_max",
                value: self.motor_speed_max,
                allowed: "finite and > motor_speed_min",
            });
        }
        if !(self.dt > 0.0 && self.dt <= 1.0) {
            return Err(DynamicsError::InvalidParameter {
                field: "dt",
                value: self.dt,
                allowed: "in (0, 1] seconds",
            });
        }
        let hover = self.hover_speed();
        if hover < self.motor_speed_min {
            return Err(DynamicsError::InvalidParameter {
                field: "motor_speed_min",
                value: self.motor_speed_min,
                allowed: "at most the hover speed sqrt(m g / (4 k_f))",
            });
        }
        if hover > self.motor_speed_max {
            return Err(DynamicsError::InvalidParameter {
                field: "motor_speed_max",
                value: self.motor_speed_max,
                allowed: "at least the hover speed sqrt(m g / (4 k_f))",
            });
        }
        Ok(())
    }

    /// Motor speed at which the four rotors together balance gravity,
    /// `sqrt(m g / (4 k_f))`, rad/s (≈ 441.7 for the Hummingbird).
    pub fn hover_speed(&self) -> f64 {
        (self.mass * self.gravity / (4.0 * self.thrust_coefficient)).sqrt()
    }
}

/// Rotor positions in the body frame (plus configuration), metres / `l`.
const ROTOR_DIRECTIONS: [[f64; 2]; 4] = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
/// Spin direction of each rotor: +1 counter-clockwise seen from above.
const ROTOR_SPIN: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// The Martin & Salaün rotor-drag quadrotor as a [`Dynamics`]`<13, 12, 4>`
/// (see the [module docs](self) for frames, layout and equations).
///
/// ```
/// use plato_dynamics::{Dynamics, Quadrotor, QuadrotorParams};
/// use plato_dynamics::quadrotor::{position, state_at_rest};
/// use nalgebra::Vector3;
///
/// let quad = Quadrotor::new(QuadrotorParams::default())?;
/// let x0 = state_at_rest(&Vector3::new(0.0, 0.0, 1.0));
/// let x1 = quad.step(&x0, &quad.hover_control());
/// assert!((position(&x1) - position(&x0)).norm() < 1e-9);
/// # Ok::<(), plato_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Quadrotor {
    params: QuadrotorParams,
    inv_mass: f64,
    inertia: Vector3<f64>,
    inv_inertia: Vector3<f64>,
    rotors: [Vector3<f64>; 4],
    hover: f64,
}

/// Control-dependent terms of the body wrench, constant over one step.
///
/// All rotors lie in the body xy plane, so with `P = diag(1, 1, 0)` the
/// body force and moment are affine in `(v_bx, v_by, ω_z)` only:
///
/// ```text
/// F = (−α v_bx + c_d ρ_y ω_z,  −α v_by − c_d ρ_x ω_z,  T)
/// M = M_u + (−β v_bx + μ ρˢ_y ω_z,  −β v_by − μ ρˢ_x ω_z,
///            c_d (ρ_y v_bx − ρ_x v_by) − k_zz ω_z)
/// ```
///
/// with `α = c_d Σωᵢ`, `β = μ Σ sᵢωᵢ`, `ρ = Σ ωᵢ rᵢ`, `ρˢ = Σ sᵢ ωᵢ rᵢ`,
/// `k_zz = c_d Σ ωᵢ |rᵢ|²`, thrust `T = Σ k_f ωᵢ²` and the thrust and yaw
/// moments `M_u = Σ k_f ωᵢ² (rᵢ × e_z − sᵢ k_m e_z)`.
#[derive(Debug, Clone, Copy)]
struct Wrench {
    u: [f64; 4],
    thrust: f64,
    moment_u: Vector3<f64>,
    alpha: f64,
    beta: f64,
    cd_rho: [f64; 2],
    mu_rho_s: [f64; 2],
    k_zz: f64,
}

impl Wrench {
    /// Body force and moment for in-plane body air velocity `(vbx, vby)` and
    /// yaw rate `wz`.
    #[inline]
    fn eval(&self, vbx: f64, vby: f64, wz: f64) -> (Vector3<f64>, Vector3<f64>) {
        let f = Vector3::new(
            -self.alpha * vbx + self.cd_rho[1] * wz,
            -self.alpha * vby - self.cd_rho[0] * wz,
            self.thrust,
        );
        let m = self.moment_u
            + Vector3::new(
                -self.beta * vbx + self.mu_rho_s[1] * wz,
                -self.beta * vby - self.mu_rho_s[0] * wz,
                self.cd_rho[1] * vbx - self.cd_rho[0] * vby - self.k_zz * wz,
            );
        (f, m)
    }
}

/// Reduced state of an RK4 stage: `(q, v, ω)` (position does not enter `f`).
type Reduced = SVector<f64, 10>;
/// Number of sensitivity directions: `[dθ (3), dv (3), dω (3), du (4)]`.
const NDIR: usize = 13;
/// Sensitivities of a reduced stage state, row-major: `s[r][c]` is the
/// derivative of reduced component `r` (q 0..4, v 4..7, ω 7..10) along
/// direction `c`. Rows are contiguous so that the stage products below are
/// vectorised axpys.
type Sens = [[f64; NDIR]; 10];
/// Continuous-time Jacobian of the reduced derivative at a stage:
/// `a[r][j] = ∂k_r/∂z_j` (row-major) and `b[r][i] = ∂k_{4+r}/∂u_i`.
struct StageJacobian {
    a: [[f64; 10]; 10],
    b: [[f64; 4]; 6],
}

/// `z + c k` on reduced vectors (a plain loop, which unrolls).
#[inline(always)]
fn lin(z: &Reduced, c: f64, k: &Reduced) -> Reduced {
    let mut out = *z;
    for i in 0..10 {
        out[i] += c * k[i];
    }
    out
}

/// The RK4 result (before renormalisation) from the stage states
/// `z = [z₁, z₂, z₃, z₄]` (z₁ = z₀), their derivatives `k` and `p₀`:
/// `z₊ = z₀ + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`, `p₊ = p₀ + h/6 Σ wᵢ v(zᵢ)`.
#[inline(always)]
fn rk4_result(x0: &State, z: [&Reduced; 4], k: [&Reduced; 4], h: f64) -> State {
    let c = h / 6.0;
    let mut out = State::zeros();
    for i in 0..3 {
        out[i] = x0[i] + c * (z[0][4 + i] + 2.0 * z[1][4 + i] + 2.0 * z[2][4 + i] + z[3][4 + i]);
    }
    for i in 0..10 {
        out[3 + i] = z[0][i] + c * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    out
}

/// `dst[t] += c * src[t]` over one sensitivity row.
#[inline(always)]
fn axpy(dst: &mut [f64; NDIR], c: f64, src: &[f64; NDIR]) {
    for t in 0..NDIR {
        dst[t] += c * src[t];
    }
}

/// `Σ_col a[r][col] S[col]` over the listed columns, accumulated in
/// registers.
// Index loops with constant bounds: they unroll and vectorise reliably.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn row_combination<const N: usize>(a: &[f64; 10], s: &Sens, cols: [usize; N]) -> [f64; NDIR] {
    let mut k = [0.0; NDIR];
    for col in cols {
        let c = a[col];
        for t in 0..NDIR {
            k[t] += c * s[col][t];
        }
    }
    k
}

/// Row `r` of a stage's `K = A S + [0 | B]` (the sensitivities of the stage
/// derivative). Structural zeros of `A` are skipped: q' does not depend on
/// v, v' depends on ω only through ω_z; q' receives no direct control input.
#[inline(always)]
fn stage_row(j: &StageJacobian, s: &Sens, r: usize) -> [f64; NDIR] {
    let mut k = match r {
        0..4 => return row_combination(&j.a[r], s, [0, 1, 2, 3, 7, 8, 9]),
        4..7 => row_combination(&j.a[r], s, [0, 1, 2, 3, 4, 5, 6, 9]),
        _ => row_combination(&j.a[r], s, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
    };
    for i in 0..4 {
        k[9 + i] += j.b[r - 4][i];
    }
    k
}

/// Stages 1 to 3: the next stage's input sensitivities `S₀ + c K`.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn stage_next(j: &StageJacobian, s: &Sens, s0: &Sens, c: f64) -> Sens {
    let mut next = *s0;
    for r in 0..10 {
        let k = stage_row(j, s, r);
        for t in 0..NDIR {
            next[r][t] += c * k[t];
        }
    }
    next
}

/// Stage 4 and the RK4 combination of sensitivities:
/// `S₊ = S₀ + h/6 (K₁ + 2K₂ + 2K₃ + K₄) = (S₂ + 2S₃ + S₄ − S₀)/3 + h/6 K₄`
/// (using `S₂ = S₀ + h/2 K₁`, `S₃ = S₀ + h/2 K₂`, `S₄ = S₀ + h K₃`).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn stage_last(j: &StageJacobian, s: [&Sens; 4], h: f64) -> Sens {
    let [s0, s2, s3, s4] = s;
    let third = 1.0 / 3.0;
    let c = h / 6.0;
    let mut out = *s4;
    for r in 0..10 {
        let k = stage_row(j, s4, r);
        for t in 0..NDIR {
            out[r][t] = third * (s2[r][t] + 2.0 * s3[r][t] + s4[r][t] - s0[r][t]) + c * k[t];
        }
    }
    out
}

impl Quadrotor {
    /// A quadrotor with the given parameters, validated (see
    /// [`QuadrotorParams`] for each field's range).
    pub fn new(params: QuadrotorParams) -> Result<Self, DynamicsError> {
        params.validate()?;
        Ok(Self::from_valid(params))
    }

    /// Build from parameters that passed [`QuadrotorParams::validate`].
    fn from_valid(params: QuadrotorParams) -> Self {
        let l = params.arm_length;
        let rotors = ROTOR_DIRECTIONS.map(|[a, b]| Vector3::new(a * l, b * l, 0.0));
        let inertia = Vector3::from(params.inertia);
        Self {
            params,
            inv_mass: 1.0 / params.mass,
            inertia,
            inv_inertia: inertia.map(|j| 1.0 / j),
            rotors,
            hover: params.hover_speed(),
        }
    }

    /// The AscTec Hummingbird ([`QuadrotorParams::default`]).
    pub fn hummingbird() -> Self {
        // The defaults pass validation (tested in `defaults_are_valid`).
        Self::from_valid(QuadrotorParams::default())
    }

    /// The parameters this model was built with.
    pub fn params(&self) -> &QuadrotorParams {
        &self.params
    }

    /// The four equal motor speeds that balance gravity, rad/s.
    pub fn hover_control(&self) -> Control {
        Control::repeat(self.hover)
    }

    /// Body-frame rotor positions (plus configuration, see module docs), m.
    pub fn rotor_positions(&self) -> [Vector3<f64>; 4] {
        self.rotors
    }

    /// Spin direction of each rotor: +1 counter-clockwise seen from above.
    pub fn rotor_spins(&self) -> [f64; 4] {
        ROTOR_SPIN
    }

    /// Check a state: every component finite, each velocity, angular velocity
    /// and position component inside the saturation limits ([`VELOCITY_LIMIT`]
    /// etc.) and a nonzero quaternion. Returns a copy with the quaternion
    /// normalised (a non-unit but nonzero quaternion is accepted and scaled to
    /// unit norm; its sign is kept).
    ///
    /// # Errors
    /// [`DynamicsError::InvalidState`] naming what is wrong.
    pub fn validate_state(&self, x: &State) -> Result<State, DynamicsError> {
        checked_state(x)
    }

    /// [`Dynamics::step`] with checked input: the state must pass
    /// [`Quadrotor::validate_state`] and every control must be finite
    /// (finite out-of-range controls are still clamped).
    pub fn try_step(&self, x: &State, u: &Control) -> Result<State, DynamicsError> {
        let x = self.validate_state(x)?;
        if let Some(&bad) = u.iter().find(|c| !c.is_finite()) {
            return Err(DynamicsError::InvalidParameter {
                field: "control",
                value: bad,
                allowed: "finite motor speeds in rad/s (finite values are clamped into the motor box)",
            });
        }
        Ok(self.step(&x, u))
    }

    /// Time derivative of the state `(p', q', v', ω')` at `x` under motor
    /// speeds `u` (clamped), in SI units. `q'` is `½ q ⊗ (0, ω)`.
    pub fn state_derivative(&self, x: &State, u: &Control) -> State {
        let wr = self.wrench(&self.clamp_control(u));
        let z = x.fixed_rows::<10>(index::ORIENTATION).into_owned();
        let k = self.reduced_derivative(&wr, &z);
        let mut out = State::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&velocity(x));
        out.fixed_rows_mut::<10>(3).copy_from(&k);
        out
    }

    /// Body-frame force (N) and moment (N m) on the vehicle at state `x` under
    /// motor speeds `u` (clamped), excluding gravity and the gyroscopic term.
    pub fn body_wrench(&self, x: &State, u: &Control) -> (Vector3<f64>, Vector3<f64>) {
        let wr = self.wrench(&self.clamp_control(u));
        let q = orientation(x);
        let r = q.to_rotation_matrix().into_inner();
        let v = velocity(x);
        let (f, m) = wr.eval(
            r.column(0).dot(&v),
            r.column(1).dot(&v),
            angular_velocity(x).z,
        );
        (f, m)
    }

    /// Saturate and renormalise the input state (see module docs).
    fn sanitize(&self, x: &State) -> State {
        let mut s = *x;
        for i in 0..3 {
            s[index::POSITION + i] = s[index::POSITION + i].clamp(-POSITION_LIMIT, POSITION_LIMIT);
            s[index::VELOCITY + i] = s[index::VELOCITY + i].clamp(-VELOCITY_LIMIT, VELOCITY_LIMIT);
            s[index::ANGULAR_VELOCITY + i] = s[index::ANGULAR_VELOCITY + i]
                .clamp(-ANGULAR_VELOCITY_LIMIT, ANGULAR_VELOCITY_LIMIT);
        }
        // A NaN or all-zero quaternion has no orientation: NaN, which the
        // step propagates (see the module docs).
        let q = orientation_wxyz(&s);
        let qn = so3::normalize(&q).unwrap_or(Vector4::repeat(f64::NAN));
        s.fixed_rows_mut::<4>(index::ORIENTATION).copy_from(&qn);
        s
    }

    /// Precompute the control-dependent wrench terms for clamped `u`.
    fn wrench(&self, u: &Control) -> Wrench {
        let p = &self.params;
        let (cd, mu, km, kf) = (
            p.rotor_drag_coefficient,
            p.rolling_moment_coefficient,
            p.moment_constant,
            p.thrust_coefficient,
        );
        let mut thrust = 0.0;
        let mut moment_u = Vector3::zeros();
        let (mut sigma, mut sigma_s, mut r2) = (0.0, 0.0, 0.0);
        let mut rho = [0.0; 2];
        let mut rho_s = [0.0; 2];
        for ((&ui, r), &s) in u.iter().zip(&self.rotors).zip(&ROTOR_SPIN) {
            let t = kf * ui * ui;
            thrust += t;
            // r × e_z = (r_y, −r_x, 0) for an in-plane rotor.
            moment_u += t * Vector3::new(r.y, -r.x, -s * km);
            sigma += ui;
            sigma_s += s * ui;
            r2 += ui * (r.x * r.x + r.y * r.y);
            rho[0] += ui * r.x;
            rho[1] += ui * r.y;
            rho_s[0] += s * ui * r.x;
            rho_s[1] += s * ui * r.y;
        }
        Wrench {
            u: [u[0], u[1], u[2], u[3]],
            thrust,
            moment_u,
            alpha: cd * sigma,
            beta: mu * sigma_s,
            cd_rho: [cd * rho[0], cd * rho[1]],
            mu_rho_s: [mu * rho_s[0], mu * rho_s[1]],
            k_zz: cd * r2,
        }
    }

    /// `(q', v', ω')` at reduced stage state `z = (q, v, ω)`.
    #[inline]
    fn reduced_derivative(&self, wr: &Wrench, z: &Reduced) -> Reduced {
        let q = z.fixed_rows::<4>(0).into_owned();
        let v = z.fixed_rows::<3>(4).into_owned();
        let w = z.fixed_rows::<3>(7).into_owned();
        let r = so3::rotation(&q);
        // In-plane body air velocity: the first two rows of Rᵀ v.
        let vbx = r.column(0).dot(&v);
        let vby = r.column(1).dot(&v);
        let (f, m) = wr.eval(vbx, vby, w.z);
        let dv = Vector3::new(0.0, 0.0, -self.params.gravity) + self.inv_mass * (r * f);
        let jw = self.inertia.component_mul(&w);
        let dw = self.inv_inertia.component_mul(&(m - w.cross(&jw)));
        let dq = 0.5 * (so3::xi(&q) * w);
        let mut k = Reduced::zeros();
        k.fixed_rows_mut::<4>(0).copy_from(&dq);
        k.fixed_rows_mut::<3>(4).copy_from(&dv);
        k.fixed_rows_mut::<3>(7).copy_from(&dw);
        k
    }

    /// `(q', v', ω')` at reduced stage state `z` and its Jacobian with respect
    /// to `z` and `u` (see [`Wrench`] for the sparse wrench used here).
    #[inline]
    fn reduced_derivative_jac(&self, wr: &Wrench, z: &Reduced, jac: &mut StageJacobian) -> Reduced {
        let p = &self.params;
        let q = z.fixed_rows::<4>(0).into_owned();
        let v = z.fixed_rows::<3>(4).into_owned();
        let w = z.fixed_rows::<3>(7).into_owned();
        let r = so3::rotation(&q);
        let c0 = r.column(0).into_owned();
        let c1 = r.column(1).into_owned();
        let vbx = c0.dot(&v);
        let vby = c1.dot(&v);
        let (f, m) = wr.eval(vbx, vby, w.z);
        let rf = r * f;
        let dv = Vector3::new(0.0, 0.0, -p.gravity) + self.inv_mass * rf;
        let jw = self.inertia.component_mul(&w);
        let dw = self.inv_inertia.component_mul(&(m - w.cross(&jw)));
        let xi = so3::xi(&q);
        let dq = 0.5 * (xi * w);
        let a = &mut jac.a;
        let im = self.inv_mass;
        let ji = &self.inv_inertia;

        // q' = ½ Ω(ω) q = ½ Ξ(q) ω (the v columns stay zero).
        let om = so3::omega_right(&w);
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] = 0.5 * om[(i, j)];
            }
            for j in 0..3 {
                a[i][7 + j] = 0.5 * xi[(i, j)];
            }
        }

        // ∂(v_bx, v_by)/∂q: the first two rows of ∂(Rᵀ v)/∂q.
        let wq = so3::d_rotate_transpose_dq(&q, &v);
        // ∂(R F)/∂q at fixed F.
        let drf = so3::d_rotate_dq(&q, &f);
        let (alpha, beta) = (wr.alpha, wr.beta);
        let [cdx, cdy] = wr.cd_rho;
        let [msx, msy] = wr.mu_rho_s;
        // ∂M/∂(v_bx, v_by), rows x, y, z.
        let dm_dvb = [[-beta, 0.0], [0.0, -beta], [cdy, -cdx]];
        // R ∂F/∂ω_z.
        let rfw = cdy * c0 - cdx * c1;
        for i in 0..3 {
            // v' rows: m v' = R F.
            for j in 0..4 {
                a[4 + i][j] =
                    im * (drf[(i, j)] - alpha * (c0[i] * wq[(0, j)] + c1[i] * wq[(1, j)]));
            }
            for j in 0..3 {
                a[4 + i][4 + j] = -im * alpha * (c0[i] * c0[j] + c1[i] * c1[j]);
            }
            a[4 + i][7] = 0.0;
            a[4 + i][8] = 0.0;
            a[4 + i][9] = im * rfw[i];
            // ω' rows through the body air velocity.
            let [d0, d1] = dm_dvb[i];
            for j in 0..4 {
                a[7 + i][j] = ji[i] * (d0 * wq[(0, j)] + d1 * wq[(1, j)]);
            }
            for j in 0..3 {
                a[7 + i][4 + j] = ji[i] * (d0 * c0[j] + d1 * c1[j]);
            }
        }
        // ω' rows in ω: ∂M/∂ω (ω_z column only) − ([ω]× J − [Jω]×).
        let (sw, sjw) = (so3::skew(&w), so3::skew(&jw));
        let dm_dwz = [msy, -msx, -wr.k_zz];
        for i in 0..3 {
            for j in 0..3 {
                let dm = if j == 2 { dm_dwz[i] } else { 0.0 };
                let gyro = sw[(i, j)] * self.inertia[j] - sjw[(i, j)];
                a[7 + i][7 + j] = ji[i] * (dm - gyro);
            }
        }

        // Control columns.
        let (cd, mu, km, kf) = (
            p.rotor_drag_coefficient,
            p.rolling_moment_coefficient,
            p.moment_constant,
            p.thrust_coefficient,
        );
        for (i, (ri, &s)) in self.rotors.iter().zip(&ROTOR_SPIN).enumerate() {
            // In-plane air velocity at the rotor: v_b + ω × rᵢ, projected.
            let pax = vbx - w.z * ri.y;
            let pay = vby + w.z * ri.x;
            let t2 = 2.0 * kf * wr.u[i];
            let df = Vector3::new(-cd * pax, -cd * pay, t2);
            let dm = Vector3::new(
                t2 * ri.y - mu * s * pax,
                -t2 * ri.x - mu * s * pay,
                -t2 * s * km - cd * (ri.x * pay - ri.y * pax),
            );
            let rdf = r * df;
            for k in 0..3 {
                jac.b[k][i] = im * rdf[k];
                jac.b[3 + k][i] = ji[k] * dm[k];
            }
        }

        let mut k = Reduced::zeros();
        k.fixed_rows_mut::<4>(0).copy_from(&dq);
        k.fixed_rows_mut::<3>(4).copy_from(&dv);
        k.fixed_rows_mut::<3>(7).copy_from(&dw);
        k
    }

    /// Renormalise the quaternion of an RK4 result; returns the state and the
    /// pre-normalisation norm (or `None` if the fallback was used).
    #[inline]
    fn finish(x: &mut State, fallback_q: &Vector4<f64>) -> Option<f64> {
        let q = orientation_wxyz(x);
        let n = q.norm();
        if n > 1e-150 && n.is_finite() {
            x.fixed_rows_mut::<4>(index::ORIENTATION)
                .copy_from(&(q / n));
            Some(n)
        } else if let Some(qn) = so3::normalize(&q) {
            x.fixed_rows_mut::<4>(index::ORIENTATION).copy_from(&qn);
            None
        } else {
            x.fixed_rows_mut::<4>(index::ORIENTATION)
                .copy_from(fallback_q);
            None
        }
    }
}

impl Dynamics<13, 12, 4> for Quadrotor {
    fn dt(&self) -> f64 {
        self.params.dt
    }

    fn step(&self, x: &State, u: &Control) -> State {
        let x0 = self.sanitize(x);
        let wr = self.wrench(&self.clamp_control(u));
        let h = self.params.dt;
        let z0 = x0.fixed_rows::<10>(index::ORIENTATION).into_owned();
        let k1 = self.reduced_derivative(&wr, &z0);
        let z2 = lin(&z0, 0.5 * h, &k1);
        let k2 = self.reduced_derivative(&wr, &z2);
        let z3 = lin(&z0, 0.5 * h, &k2);
        let k3 = self.reduced_derivative(&wr, &z3);
        let z4 = lin(&z0, h, &k3);
        let k4 = self.reduced_derivative(&wr, &z4);
        let mut out = rk4_result(&x0, [&z0, &z2, &z3, &z4], [&k1, &k2, &k3, &k4], h);
        Self::finish(&mut out, &orientation_wxyz(&x0));
        out
    }

    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
        fx: &mut SMatrix<f64, 12, 12>,
        fu: &mut SMatrix<f64, 12, 4>,
    ) -> State {
        let x0 = self.sanitize(x);
        let wr = self.wrench(&self.clamp_control(u));
        let h = self.params.dt;
        let z0 = x0.fixed_rows::<10>(index::ORIENTATION).into_owned();
        let q0 = orientation_wxyz(&x0);

        // Initial sensitivities to [dθ, dv, dω, du]: dq = ½ Ξ(q) dθ.
        let mut s0: Sens = [[0.0; NDIR]; 10];
        let xi0 = so3::xi(&q0);
        for (i, row) in s0.iter_mut().enumerate().take(4) {
            for j in 0..3 {
                row[j] = 0.5 * xi0[(i, j)];
            }
        }
        for i in 0..3 {
            s0[4 + i][3 + i] = 1.0;
            s0[7 + i][6 + i] = 1.0;
        }

        let mut jac = StageJacobian {
            a: [[0.0; 10]; 10],
            b: [[0.0; 4]; 6],
        };
        let k1 = self.reduced_derivative_jac(&wr, &z0, &mut jac);
        let s2 = stage_next(&jac, &s0, &s0, 0.5 * h);
        let z2 = lin(&z0, 0.5 * h, &k1);
        let k2 = self.reduced_derivative_jac(&wr, &z2, &mut jac);
        let s3 = stage_next(&jac, &s2, &s0, 0.5 * h);
        let z3 = lin(&z0, 0.5 * h, &k2);
        let k3 = self.reduced_derivative_jac(&wr, &z3, &mut jac);
        let s4 = stage_next(&jac, &s3, &s0, h);
        let z4 = lin(&z0, h, &k3);
        let k4 = self.reduced_derivative_jac(&wr, &z4, &mut jac);
        let s_end = stage_last(&jac, [&s0, &s2, &s3, &s4], h);

        // p₊ = p + h/6 Σ wᵢ vᵢ, so its sensitivities are h/6 Σ wᵢ Sᵢ[v rows].
        let mut sp = [[0.0; NDIR]; 3];
        let c = h / 6.0;
        for (i, row) in sp.iter_mut().enumerate() {
            let r = 4 + i;
            for t in 0..NDIR {
                row[t] = c * (s0[r][t] + 2.0 * s2[r][t] + 2.0 * s3[r][t] + s4[r][t]);
            }
        }

        let mut out = rk4_result(&x0, [&z0, &z2, &z3, &z4], [&k1, &k2, &k3, &k4], h);
        let norm = Self::finish(&mut out, &q0);

        // Output rotation rows: dθ₊ = (2/|q̃|) Im(q₊* ⊗ dq̃) = G dq̃.
        let g = match norm {
            Some(n) => (2.0 / n) * so3::im_conj_left(&orientation_wxyz(&out)),
            None => Matrix3x4::zeros(),
        };
        let mut sq = [[0.0; NDIR]; 3];
        for i in 0..3 {
            for j in 0..4 {
                axpy(&mut sq[i], g[(i, j)], &s_end[j]);
            }
        }

        // Assemble: tangent rows/columns [dp, dθ, dv, dω]; sensitivity
        // columns [dθ, dv, dω, du] map to fx columns 3..12 and fu.
        // Nothing depends on p except p₊ itself: the first three columns are
        // [I; 0]. The other entries are all written below.
        for c in 0..3 {
            for i in 0..12 {
                fx[(i, c)] = if i == c { 1.0 } else { 0.0 };
            }
        }
        let rows: [&[f64; NDIR]; 12] = [
            &sp[0], &sp[1], &sp[2], &sq[0], &sq[1], &sq[2], &s_end[4], &s_end[5], &s_end[6],
            &s_end[7], &s_end[8], &s_end[9],
        ];
        for (i, row) in rows.iter().enumerate() {
            for c in 0..9 {
                fx[(i, 3 + c)] = row[c];
            }
            for c in 0..4 {
                fu[(i, c)] = row[9 + c];
            }
        }
        out
    }

    fn integrate(&self, x: &State, dx: &Tangent) -> State {
        let mut out = *x;
        for (s, t) in [
            (index::POSITION, index::TANGENT_POSITION),
            (index::VELOCITY, index::TANGENT_VELOCITY),
            (index::ANGULAR_VELOCITY, index::TANGENT_ANGULAR_VELOCITY),
        ] {
            for i in 0..3 {
                out[s + i] += dx[t + i];
            }
        }
        let dtheta = dx.fixed_rows::<3>(index::TANGENT_ROTATION).into_owned();
        let q = so3::mul(&orientation_wxyz(x), &so3::exp_rotation(&dtheta));
        let q = so3::normalize(&q).unwrap_or(q);
        out.fixed_rows_mut::<4>(index::ORIENTATION).copy_from(&q);
        out
    }

    fn difference(&self, x0: &State, x1: &State) -> Tangent {
        let mut d = Tangent::zeros();
        for (s, t) in [
            (index::POSITION, index::TANGENT_POSITION),
            (index::VELOCITY, index::TANGENT_VELOCITY),
            (index::ANGULAR_VELOCITY, index::TANGENT_ANGULAR_VELOCITY),
        ] {
            for i in 0..3 {
                d[t + i] = x1[s + i] - x0[s + i];
            }
        }
        let dq = so3::mul(&so3::conj(&orientation_wxyz(x0)), &orientation_wxyz(x1));
        let dq = so3::normalize(&dq).unwrap_or(dq);
        d.fixed_rows_mut::<3>(index::TANGENT_ROTATION)
            .copy_from(&so3::log_rotation(&dq));
        d
    }

    fn control_lower(&self) -> Control {
        Control::repeat(self.params.motor_speed_min)
    }

    fn control_upper(&self) -> Control {
        Control::repeat(self.params.motor_speed_max)
    }

    fn nominal_control(&self) -> Control {
        self.hover_control()
    }
}
