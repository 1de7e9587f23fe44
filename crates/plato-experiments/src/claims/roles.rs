//! The role of each arm in the claims (see the [parent module](super)):
//! which arm is PLATO, which are the paper's baselines. Roles come from the
//! arms' methods and trainer configurations, never from their labels.

use plato_algos::Method;
use plato_quadrotor::ObservationKind;

use crate::config::Arm;

/// What an arm is to the claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    /// A paper baseline: supervised learning (including PLATO with `λ = 0`),
    /// DAgger, coaching.
    Baseline,
    /// PLATO proper (`Method::Plato` with `λ > 0`).
    Plato,
    /// MPC-GPS (a baseline of claim 8 only).
    MpcGps,
    /// Any other PLATO variant (PLATO on the episodic conditions, methods
    /// added later): never a baseline.
    OtherPlato,
}

/// The role of `arm`.
pub(super) fn role(arm: &Arm) -> Role {
    let m = &arm.method;
    if matches!(m, Method::Plato { lambda } if *lambda > 0.0) {
        Role::Plato
    } else if matches!(
        m,
        Method::Supervised
            | Method::Plato { .. }
            | Method::Dagger { .. }
            | Method::DaggerCoaching { .. }
    ) {
        Role::Baseline
    } else if matches!(m, Method::MpcGps { .. }) {
        Role::MpcGps
    } else {
        Role::OtherPlato
    }
}

/// Whether `arm` is PLATO proper (`λ > 0`; PLATO with `λ = 0` is
/// supervised learning).
pub(super) fn is_plato(arm: &Arm) -> bool {
    role(arm) == Role::Plato
}

/// Whether `arm` is one of the paper's baselines of claims 3 and 4.
pub(super) fn is_baseline(arm: &Arm) -> bool {
    role(arm) == Role::Baseline
}

/// Whether `arm` is DAgger.
pub(super) fn is_dagger(arm: &Arm) -> bool {
    matches!(arm.method, Method::Dagger { .. })
}

/// Whether `arm` is DAgger with coaching.
pub(super) fn is_coaching(arm: &Arm) -> bool {
    matches!(arm.method, Method::DaggerCoaching { .. })
}

/// Whether `arm` executes a mixture with the learner (DAgger or coaching).
pub(super) fn is_mixture(arm: &Arm) -> bool {
    is_dagger(arm) || is_coaching(arm)
}

/// Whether `arm` observes the sensor (not the full state).
pub(super) fn observes_sensor(arm: &Arm) -> bool {
    matches!(arm.trainer.observation, ObservationKind::Sensor(_))
}

/// The PLATO arm the claims are about, or why there is none. Without
/// `label`: the first PLATO arm (`λ > 0`) observing the sensor, else the
/// first PLATO arm. With `label`: that arm, which must be PLATO proper or
/// another PLATO variant.
pub(super) fn primary_plato<'a>(arms: &'a [Arm], label: Option<&str>) -> Result<&'a Arm, String> {
    match label {
        None => arms
            .iter()
            .find(|a| is_plato(a) && observes_sensor(a))
            .or_else(|| arms.iter().find(|a| is_plato(a)))
            .ok_or_else(|| "no PLATO method (lambda > 0) in this experiment".to_string()),
        Some(l) => match arms.iter().find(|a| a.label == l) {
            None => Err(format!("no method labelled `{l}` (the chosen PLATO arm)")),
            Some(a) if matches!(role(a), Role::Plato | Role::OtherPlato) => Ok(a),
            Some(_) => Err(format!(
                "`{l}` (the chosen PLATO arm) is not a PLATO method with lambda > 0"
            )),
        },
    }
}
