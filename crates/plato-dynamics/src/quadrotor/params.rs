//! Physical parameters of the quadrotor and their validation.

use serde::{Deserialize, Serialize};

use crate::error::DynamicsError;

/// Physical parameters of [`Quadrotor`](super::Quadrotor). [`Default`] is the AscTec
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
