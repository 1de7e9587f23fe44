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

mod jacobian;
mod model;
mod params;

use nalgebra::{
    Matrix3, Matrix3x4, Quaternion, SMatrix, SVector, UnitQuaternion, Vector3, Vector4,
};

use jacobian::*;
pub use params::QuadrotorParams;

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
    #[inline(always)]
    fn reduced_derivative_jac(&self, wr: &Wrench, z: &Reduced, jac: &mut StageJacobian) -> Reduced {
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
        let dv = Vector3::new(0.0, 0.0, -self.params.gravity) + self.inv_mass * rf;
        let jw = self.inertia.component_mul(&w);
        let dw = self.inv_inertia.component_mul(&(m - w.cross(&jw)));
        let xi = so3::xi(&q);
        let dq = 0.5 * (xi * w);
        let stage = StagePoint {
            q,
            v,
            w,
            r,
            c0,
            c1,
            vbx,
            vby,
            f,
            jw,
        };

        // q' = ½ Ω(ω) q = ½ Ξ(q) ω (the v columns stay zero).
        let om = so3::omega_right(&w);
        for i in 0..4 {
            for j in 0..4 {
                jac.a[i][j] = 0.5 * om[(i, j)];
            }
            for j in 0..3 {
                jac.a[i][7 + j] = 0.5 * xi[(i, j)];
            }
        }
        self.air_velocity_rows(wr, &stage, &mut jac.a);
        self.rate_rows_in_rate(wr, &stage, &mut jac.a);
        self.control_columns(wr, &stage, &mut jac.b);

        let mut k = Reduced::zeros();
        k.fixed_rows_mut::<4>(0).copy_from(&dq);
        k.fixed_rows_mut::<3>(4).copy_from(&dv);
        k.fixed_rows_mut::<3>(7).copy_from(&dw);
        k
    }

    /// The v' rows in (q, v, ω) and the ω' rows in (q, v), all through the
    /// body air velocity (part of [`reduced_derivative_jac`](Self::reduced_derivative_jac)).
    #[inline(always)]
    fn air_velocity_rows(&self, wr: &Wrench, s: &StagePoint, a: &mut [[f64; 10]; 10]) {
        let (im, ji) = (self.inv_mass, &self.inv_inertia);
        let (c0, c1) = (&s.c0, &s.c1);
        // ∂(v_bx, v_by)/∂q: the first two rows of ∂(Rᵀ v)/∂q.
        let wq = so3::d_rotate_transpose_dq(&s.q, &s.v);
        // ∂(R F)/∂q at fixed F.
        let drf = so3::d_rotate_dq(&s.q, &s.f);
        let (alpha, beta) = (wr.alpha, wr.beta);
        let [cdx, cdy] = wr.cd_rho;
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
    }

    /// The ω' rows in ω: ∂M/∂ω (ω_z column only) − ([ω]× J − [Jω]×).
    #[inline(always)]
    fn rate_rows_in_rate(&self, wr: &Wrench, s: &StagePoint, a: &mut [[f64; 10]; 10]) {
        let [msx, msy] = wr.mu_rho_s;
        let (sw, sjw) = (so3::skew(&s.w), so3::skew(&s.jw));
        let dm_dwz = [msy, -msx, -wr.k_zz];
        for i in 0..3 {
            for j in 0..3 {
                let dm = if j == 2 { dm_dwz[i] } else { 0.0 };
                let gyro = sw[(i, j)] * self.inertia[j] - sjw[(i, j)];
                a[7 + i][7 + j] = self.inv_inertia[i] * (dm - gyro);
            }
        }
    }

    /// The control columns of v' and ω' (rotor speeds).
    #[inline(always)]
    fn control_columns(&self, wr: &Wrench, s: &StagePoint, b: &mut [[f64; 4]; 6]) {
        let p = &self.params;
        let (cd, mu, km, kf) = (
            p.rotor_drag_coefficient,
            p.rolling_moment_coefficient,
            p.moment_constant,
            p.thrust_coefficient,
        );
        let (im, ji, w) = (self.inv_mass, &self.inv_inertia, &s.w);
        for (i, (ri, &spin)) in self.rotors.iter().zip(&ROTOR_SPIN).enumerate() {
            // In-plane air velocity at the rotor: v_b + ω × rᵢ, projected.
            let pax = s.vbx - w.z * ri.y;
            let pay = s.vby + w.z * ri.x;
            let t2 = 2.0 * kf * wr.u[i];
            let df = Vector3::new(-cd * pax, -cd * pay, t2);
            let dm = Vector3::new(
                t2 * ri.y - mu * spin * pax,
                -t2 * ri.x - mu * spin * pay,
                -t2 * spin * km - cd * (ri.x * pay - ri.y * pax),
            );
            let rdf = s.r * df;
            for k in 0..3 {
                b[k][i] = im * rdf[k];
                b[3 + k][i] = ji[k] * dm[k];
            }
        }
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

/// The kinematic quantities of one RK4 stage that the Jacobian's parts
/// share: quaternion, world velocity (m/s), body rates (rad/s), rotation
/// and its first two columns, the body air velocity's x and y (m/s), the
/// body force (N) and `J ω`.
struct StagePoint {
    q: Vector4<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
    r: Matrix3<f64>,
    c0: Vector3<f64>,
    c1: Vector3<f64>,
    vbx: f64,
    vby: f64,
    f: Vector3<f64>,
    jw: Vector3<f64>,
}
