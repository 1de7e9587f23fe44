//! The problem a solve works on: dynamics, task cost, KL prior and the
//! prior's weight `λ`.

use crate::error::{IlqgError, check_range};

/// What [`Ilqg`](crate::Ilqg) optimises: the `dynamics`, the task `cost`,
/// the KL `prior` and its weight `λ >= 0` (see the crate docs for the
/// objective).
///
/// A `Problem` only borrows its parts, so it is cheap and `Copy`. It is
/// handed to [`Ilqg::start`](crate::Ilqg::start), and the
/// [`Session`](crate::Session) it returns keeps it: every iteration of a
/// solve, and its [`finish`](crate::Session::finish), see the same problem.
/// The trait bounds (`D: Dynamics<NX, NDX, NU>`, `C: Cost<NX, NDX, NU>`,
/// `P: KlPrior<NX, NDX, NU>`) are checked where the problem is solved.
///
/// ```
/// # use plato_dynamics::{Pendulum, PendulumParams};
/// # use plato_ilqg::{ActionPrior, Problem, QuadraticCost};
/// # use nalgebra::{SMatrix, SVector, Vector2};
/// # let pendulum = Pendulum::new(PendulumParams::default())?;
/// # let cost = QuadraticCost::diagonal(pendulum.clone(), Pendulum::upright(),
/// #     SVector::zeros(), Vector2::new(0.1, 0.01), SVector::<f64, 1>::new(0.01),
/// #     Vector2::new(100.0, 10.0))?;
/// // No prior (λ = 0): plain max-entropy iLQG.
/// let plain = Problem::without_prior(&pendulum, &cost);
/// assert_eq!(plain.lambda(), 0.0);
/// // A Gaussian prior on the first torque, weighted by λ = 2.
/// let prior = ActionPrior::new(SVector::<f64, 1>::new(0.5), SMatrix::identity())?;
/// let pulled = Problem::new(&pendulum, &cost, &prior, 2.0)?;
/// assert_eq!(pulled.lambda(), 2.0);
/// // λ must be finite and non-negative.
/// assert!(Problem::new(&pendulum, &cost, &prior, -1.0).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Problem<'a, D: ?Sized, C: ?Sized, P: ?Sized> {
    pub(crate) dynamics: &'a D,
    pub(crate) cost: &'a C,
    pub(crate) prior: &'a P,
    pub(crate) lambda: f64,
}

impl<'a, D: ?Sized, C: ?Sized, P: ?Sized> Problem<'a, D, C, P> {
    /// The problem of `dynamics`, `cost` and `prior` weighted by `lambda`.
    ///
    /// Errors: [`IlqgError::InvalidParameter`] (field `"lambda"`) unless
    /// `lambda` is finite and `>= 0`.
    pub fn new(dynamics: &'a D, cost: &'a C, prior: &'a P, lambda: f64) -> Result<Self, IlqgError> {
        check_range("lambda", lambda, lambda >= 0.0, ">= 0 and finite")?;
        Ok(Self {
            dynamics,
            cost,
            prior,
            lambda,
        })
    }

    /// The dynamics.
    pub fn dynamics(&self) -> &'a D {
        self.dynamics
    }

    /// The task cost.
    pub fn cost(&self) -> &'a C {
        self.cost
    }

    /// The KL prior.
    pub fn prior(&self) -> &'a P {
        self.prior
    }

    /// The weight `λ >= 0` of the KL prior.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }
}

impl<'a, D: ?Sized, C: ?Sized> Problem<'a, D, C, ()> {
    /// The problem without a prior (`()`, `λ = 0`): plain max-entropy iLQG.
    pub fn without_prior(dynamics: &'a D, cost: &'a C) -> Self {
        Self {
            dynamics,
            cost,
            prior: &(),
            lambda: 0.0,
        }
    }
}

// By hand: the derives would require `D: Clone` etc., but only references
// are copied.
impl<D: ?Sized, C: ?Sized, P: ?Sized> Clone for Problem<'_, D, C, P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: ?Sized, C: ?Sized, P: ?Sized> Copy for Problem<'_, D, C, P> {}
