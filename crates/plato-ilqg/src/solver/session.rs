//! Stepwise solves: [`Ilqg::start`] and the [`Session`] it returns, which
//! borrows the solver and holds the [`Problem`] until the solve is
//! finished.

use std::time::Instant;

use nalgebra::{SMatrix, SVector};
use plato_dynamics::Dynamics;

use super::Ilqg;
use crate::cost::Cost;
use crate::error::IlqgError;
use crate::prior::KlPrior;
use crate::problem::Problem;
use crate::solution::Solution;
use crate::stats::{IterationReport, SolveStats, Termination};

/// A solve in progress: returned by [`Ilqg::start`], it borrows the solver
/// and keeps the [`Problem`], so every [`iterate`](Self::iterate) and the
/// final [`finish`](Self::finish) work on the problem the solve was started
/// with.
///
/// [`run`](Self::run) iterates to a termination criterion and finishes (what
/// [`Ilqg::solve`] does); iterating by hand lets the caller watch each
/// iteration or stop early. Finishing consumes the session and computes the
/// controller covariances and the KL statistic; a session dropped without
/// finishing leaves the plan of its last iteration in the solver, without
/// them.
///
/// ```
/// # use nalgebra::{SVector, Vector2};
/// # use plato_dynamics::{Pendulum, PendulumParams};
/// # use plato_ilqg::{Ilqg, IlqgConfig, Problem, QuadraticCost};
/// # let pendulum = Pendulum::new(PendulumParams::default())?;
/// # let cost = QuadraticCost::diagonal(pendulum.clone(), Pendulum::upright(),
/// #     SVector::zeros(), Vector2::new(0.1, 0.01), SVector::<f64, 1>::new(0.01),
/// #     Vector2::new(100.0, 10.0))?;
/// let mut solver = Ilqg::<2, 2, 1>::new(100, IlqgConfig::default())?;
/// let problem = Problem::without_prior(&pendulum, &cost);
/// let mut session = solver.start(problem, &Vector2::zeros(), None)?;
/// let initial = session.solution().stats.initial_cost;
/// // At most 5 iterations, whatever the configuration says.
/// for _ in 0..5 {
///     let report = session.iterate()?;
///     println!("cost {:.3}, step {}", report.cost, report.step);
///     if report.termination.is_some() {
///         break;
///     }
/// }
/// let solution = session.finish();
/// assert!(solution.stats.cost < initial);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// The session holds the solver's exclusive borrow, so the solver cannot be
/// re-started, and the problem cannot change, in the middle of a solve:
///
/// ```compile_fail,E0499
/// # use nalgebra::{SVector, Vector2};
/// # use plato_dynamics::{Pendulum, PendulumParams};
/// # use plato_ilqg::{Ilqg, IlqgConfig, Problem, QuadraticCost};
/// # let pendulum = Pendulum::new(PendulumParams::default()).unwrap();
/// # let cost = QuadraticCost::diagonal(pendulum.clone(), Pendulum::upright(),
/// #     SVector::zeros(), Vector2::new(0.1, 0.01), SVector::<f64, 1>::new(0.01),
/// #     Vector2::new(100.0, 10.0)).unwrap();
/// let mut solver = Ilqg::<2, 2, 1>::new(100, IlqgConfig::default()).unwrap();
/// let problem = Problem::without_prior(&pendulum, &cost);
/// let mut session = solver.start(problem, &Vector2::zeros(), None).unwrap();
/// solver.start(problem, &Vector2::zeros(), None).unwrap(); // error: `solver` is borrowed
/// session.iterate().unwrap();
/// ```
#[derive(Debug)]
pub struct Session<
    's,
    'p,
    const NX: usize,
    const NDX: usize,
    const NU: usize,
    D: ?Sized,
    C: ?Sized,
    P: ?Sized,
> {
    solver: &'s mut Ilqg<NX, NDX, NU>,
    problem: Problem<'p, D, C, P>,
    // When the initial rollout ended (the time budget counts from here).
    started: Instant,
}

impl<const NX: usize, const NDX: usize, const NU: usize> Ilqg<NX, NDX, NU> {
    /// Starts a stepwise solve of `problem` from `x0`: validates the
    /// arguments, rolls out `initial_controls` (length `T`, clamped into the
    /// box) or, if `None`, the dynamics' nominal control at every knot, and
    /// returns the [`Session`] to iterate and finish.
    ///
    /// The initial objective is the session's
    /// `solution().stats.initial_cost`. Errors: a non-finite `x0`
    /// ([`IlqgError::NonFiniteInitialState`]), `initial_controls` of the
    /// wrong length or with a non-finite entry, a non-finite initial rollout.
    pub fn start<'p, D, C, P>(
        &mut self,
        problem: Problem<'p, D, C, P>,
        x0: &SVector<f64, NX>,
        initial_controls: Option<&[SVector<f64, NU>]>,
    ) -> Result<Session<'_, 'p, NX, NDX, NU, D, C, P>, IlqgError>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        check_initial_state(x0)?;
        let dynamics = problem.dynamics;
        if let Some(us) = initial_controls {
            if us.len() != self.horizon {
                return Err(IlqgError::LengthMismatch {
                    field: "initial_controls",
                    expected: self.horizon,
                    got: us.len(),
                });
            }
            if let Some(t) = us.iter().position(|u| !u.iter().all(|v| v.is_finite())) {
                return Err(IlqgError::NonFinite {
                    stage: "initial controls",
                    knot: t,
                });
            }
            self.sol.controls.copy_from_slice(us);
        } else {
            let nominal = dynamics.nominal_control();
            self.sol.controls.fill(nominal);
        }
        for u in self.sol.controls.iter_mut() {
            *u = dynamics.clamp_control(u);
        }
        self.sol.gains.fill(SMatrix::zeros());
        self.sol.feedforward.fill(SVector::zeros());
        self.jac_valid.fill(false);
        self.start_from_plan(problem, x0)
    }

    /// Starts from the plan held in `self.sol` (controls, states, gains):
    /// the initial rollout is `u_t = ū_t + K_t (x_t ⊖ x̄_t)`, clamped.
    pub(crate) fn start_from_plan<'p, D, C, P>(
        &mut self,
        problem: Problem<'p, D, C, P>,
        x0: &SVector<f64, NX>,
    ) -> Result<Session<'_, 'p, NX, NDX, NU, D, C, P>, IlqgError>
    where
        D: Dynamics<NX, NDX, NU> + ?Sized,
        C: Cost<NX, NDX, NU> + ?Sized,
        P: KlPrior<NX, NDX, NU> + ?Sized,
    {
        check_initial_state(x0)?;
        self.x0 = *x0;
        self.has_backward = false;
        self.pins.fill([super::Pin::Free; NU]);
        self.sol.stats.rollouts = 0;
        self.sol.stats.jacobian_evaluations = 0;
        let (total, bad) = self.forward(&problem, 0.0, true);
        if let Some(knot) = bad {
            self.sol.stats = SolveStats::new();
            return Err(IlqgError::NonFinite {
                stage: "initial rollout",
                knot,
            });
        }
        let (rollouts, jacobians) = (self.sol.stats.rollouts, self.sol.stats.jacobian_evaluations);
        self.accept_trial(total);
        self.reg = self
            .reg_override
            .unwrap_or(self.config.regularisation.initial);
        let mut stats = SolveStats::new();
        stats.rollouts = rollouts;
        stats.jacobian_evaluations = jacobians;
        stats.initial_cost = total;
        stats.cost = total;
        stats.task_cost = self.task_cost;
        stats.regularisation = self.reg;
        self.sol.stats = stats;
        Ok(Session {
            solver: self,
            problem,
            started: Instant::now(),
        })
    }
}

fn check_initial_state<const NX: usize>(x0: &SVector<f64, NX>) -> Result<(), IlqgError> {
    if x0.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(IlqgError::NonFiniteInitialState)
    }
}

impl<'s, 'p, const NX: usize, const NDX: usize, const NU: usize, D, C, P>
    Session<'s, 'p, NX, NDX, NU, D, C, P>
where
    D: Dynamics<NX, NDX, NU> + ?Sized,
    C: Cost<NX, NDX, NU> + ?Sized,
    P: KlPrior<NX, NDX, NU> + ?Sized,
{
    /// One iteration: backward pass (retried with more regularisation while
    /// `Quu` is not positive definite), convergence tests, then the
    /// backtracking line search. Once the solve has stopped (the report's
    /// `termination` is `Some`) it does nothing and returns the final
    /// report.
    ///
    /// Errors: non-finite derivatives along the plan, or a backward pass
    /// that cannot be factored in the first iteration even at the largest
    /// regularisation. The solve has then stopped; the plan is the last
    /// finite one.
    pub fn iterate(&mut self) -> Result<IterationReport, IlqgError> {
        self.solver.iterate(&self.problem, self.started)
    }

    /// Iterates until a termination criterion, then
    /// [`finish`](Self::finish)es: the rest of [`Ilqg::solve`].
    pub fn run(mut self) -> Result<&'s Solution<NX, NDX, NU>, IlqgError> {
        while self.solver.sol.stats.termination == Termination::Running {
            self.iterate()?;
        }
        Ok(self.finish())
    }

    /// Ends the solve, whether or not it has stopped: computes the controller
    /// covariances `Σ_t = (α + λ_t) Q̃uu,t⁻¹` and the KL statistic of the
    /// current plan, and returns the solution. `Q̃uu` is the unregularised
    /// control Hessian of the last backward pass, prior precision included;
    /// if it is not positive definite (non-convex costs), the regularised
    /// one is used.
    pub fn finish(self) -> &'s Solution<NX, NDX, NU> {
        let solver = self.solver;
        solver.finish(&self.problem);
        &solver.sol
    }

    /// The current plan and its statistics (covariances and `stats.kl` are
    /// only computed by [`finish`](Self::finish)).
    pub fn solution(&self) -> &Solution<NX, NDX, NU> {
        &self.solver.sol
    }

    /// The problem being solved.
    pub fn problem(&self) -> &Problem<'p, D, C, P> {
        &self.problem
    }
}
