//! Proptest strategies shared by the test modules.

use nalgebra::{SVector, UnitQuaternion, Vector3};
use plato_dynamics::quadrotor;
use proptest::prelude::*;

/// A forest seed.
pub fn forest_seed() -> impl Strategy<Value = u64> {
    0u64..1000
}

/// A position inside the forest band and flight height range (m).
pub fn forest_position() -> impl Strategy<Value = Vector3<f64>> {
    (6.0f64..40.0, -6.0f64..6.0, 0.4f64..2.5).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A quadrotor state `[p, q, v, ω]` near `position`-like flight conditions:
/// orientation within 1 rad of level, velocities within ±3 m/s, rates
/// within ±2 rad/s.
pub fn flight_state() -> impl Strategy<Value = SVector<f64, 13>> {
    (
        forest_position(),
        prop::array::uniform3(-0.6f64..0.6),
        prop::array::uniform3(-3.0f64..3.0),
        prop::array::uniform3(-2.0f64..2.0),
    )
        .prop_map(|(p, r, v, w)| {
            let q = UnitQuaternion::from_scaled_axis(Vector3::from(r));
            quadrotor::state_from_parts(&p, &q, &Vector3::from(v), &Vector3::from(w))
        })
}

/// Motor speeds inside the box (rad/s).
pub fn motor_speeds() -> impl Strategy<Value = SVector<f64, 4>> {
    prop::array::uniform4(250.0f64..650.0).prop_map(SVector::from)
}
