//! Linear-quadratic problems: one iteration equals an independent Riccati
//! recursion; the KL priors have their closed-form effect.

use nalgebra::{SMatrix, SVector};
use plato_ilqg::{
    ActionPrior, Ilqg, IlqgConfig, LinearGaussianPrior, Problem, QuadraticCost,
    RegularisationConfig, Termination,
};
use proptest::prelude::*;

use crate::strategies::{lq_problem, lq_problem_with, matrix, spd, vector};
use crate::systems::{LqStage, rel_diff, riccati};

const N: usize = 4;
const M: usize = 2;
const T: usize = 12;

/// One iteration, no regularisation.
fn exact_config() -> IlqgConfig {
    IlqgConfig {
        max_iterations: 1,
        regularisation: RegularisationConfig {
            initial: 0.0,
            ..Default::default()
        },
        ..Default::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn one_iteration_equals_riccati((sys, q, r, qf, xr, ur, x0) in lq_problem::<N, M>()) {
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        let mut solver = Ilqg::<N, N, M>::new(T, exact_config()).unwrap();
        let sol = solver.solve(Problem::without_prior(&sys, &cost), &x0, None).unwrap();
        prop_assert_eq!(sol.stats.iterations, 1);
        prop_assert_eq!(sol.stats.step, 1.0);

        let stages = vec![LqStage::tracking(&q, &r, &xr, &ur); T];
        let ric = riccati(&sys, &stages, &qf, &xr);
        let optimal = ric.cost(&x0);
        prop_assert!(((sol.stats.cost - optimal) / optimal.abs().max(1.0)).abs() < 1e-9,
            "cost {} vs Riccati {}", sol.stats.cost, optimal);
        let (xs, us) = ric.rollout(&sys, &x0);
        for t in 0..T {
            prop_assert!(rel_diff(&sol.gains[t], &ric.gains[t]) < 1e-9, "gain at {}", t);
            prop_assert!(rel_diff(&sol.controls[t], &us[t]) < 1e-9, "control at {}", t);
            prop_assert!(rel_diff(&sol.states[t + 1], &xs[t + 1]) < 1e-9, "state at {}", t + 1);
            // No prior: Σ_t = α Quu⁻¹ with α = 1.
            let cov = ric.quu[t].try_inverse().unwrap();
            prop_assert!(rel_diff(&sol.covariances[t], &cov) < 1e-9, "covariance at {}", t);
        }
        // The predicted improvement of an exact LQ step is the actual one.
        let s = sol.stats;
        prop_assert!(((s.expected_improvement - s.actual_improvement) / s.actual_improvement.max(1e-12)).abs() < 1e-7);
        // A second iteration finds nothing left to gain.
        let mut cfg = exact_config();
        cfg.max_iterations = 5;
        solver.set_config(cfg).unwrap();
        let sol2 = solver.solve(Problem::without_prior(&sys, &cost), &x0, None).unwrap();
        prop_assert!(sol2.stats.converged);
        prop_assert!(((sol2.stats.cost - optimal) / optimal.abs().max(1.0)).abs() < 1e-9);
    }

    /// PLATO's teacher on an LQ problem: the first control is the
    /// precision-weighted combination of the unconstrained optimum and the
    /// prior mean, its covariance `(α + λ)(Quu + λP)⁻¹`; later knots are
    /// unaffected by the prior's covariance formula.
    #[test]
    fn action_prior_combines_optimum_and_prior(
        (sys, q, r, qf, xr, ur, x0) in lq_problem::<N, M>(),
        mu in vector::<M>(2.0),
        sigma in spd::<M>(1.0, 0.2),
        lambda in 0.01f64..10.0,
        alpha in 0.1f64..3.0,
    ) {
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        let prior = ActionPrior::new(mu, sigma).unwrap();
        let mut cfg = exact_config();
        cfg.temperature = alpha;
        let mut solver = Ilqg::<N, N, M>::new(T, cfg).unwrap();
        let sol = solver.solve(Problem::new(&sys, &cost, &prior, lambda).unwrap(), &x0, None).unwrap();

        let stages = vec![LqStage::tracking(&q, &r, &xr, &ur); T];
        let ric = riccati(&sys, &stages, &qf, &xr);
        let u_opt = ric.gains[0] * x0 + ric.offsets[0];
        let quu = ric.quu[0];
        let p = sigma.try_inverse().unwrap();
        let combined = (quu + p * lambda).try_inverse().unwrap() * (quu * u_opt + p * mu * lambda);
        prop_assert!(rel_diff(&sol.controls[0], &combined) < 1e-8,
            "{} vs {}", sol.controls[0], combined);
        let cov0 = (quu + p * lambda).try_inverse().unwrap() * (alpha + lambda);
        prop_assert!(rel_diff(&sol.covariances[0], &cov0) < 1e-8);
        for t in 1..T {
            let cov = ric.quu[t].try_inverse().unwrap() * alpha;
            prop_assert!(rel_diff(&sol.covariances[t], &cov) < 1e-8);
        }
        // The whole plan is the Riccati optimum of the augmented cost.
        let mut aug = stages.clone();
        aug[0].add_prior(lambda, &mu, &SMatrix::zeros(), &SVector::zeros(), &p);
        let ric_aug = riccati(&sys, &aug, &qf, &xr);
        let (_, us) = ric_aug.rollout(&sys, &x0);
        for t in 0..T {
            prop_assert!(rel_diff(&sol.controls[t], &us[t]) < 1e-8);
            prop_assert!(rel_diff(&sol.gains[t], &ric_aug.gains[t]) < 1e-8);
        }
        let c = ric_aug.cost(&x0);
        prop_assert!(((sol.stats.cost - c) / c.abs().max(1.0)).abs() < 1e-9);
        prop_assert!(sol.stats.kl >= 0.0 && sol.stats.kl.is_finite());
    }

    /// MPC-GPS: a linear-Gaussian prior at every knot, with feedback.
    #[test]
    fn linear_gaussian_prior_equals_augmented_riccati(
        (sys, q, r, qf, xr, ur, x0) in lq_problem::<N, M>(),
        ks in prop::collection::vec(vector::<M>(1.0), T),
        kps in prop::collection::vec(matrix::<M, N>(0.5), T),
        refs in prop::collection::vec(vector::<N>(1.0), T),
        sigma in spd::<M>(1.0, 0.2),
        lambda in 0.01f64..10.0,
    ) {
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        let prior = LinearGaussianPrior::new(ks.clone(), kps.clone(), refs.clone(), vec![sigma; T]).unwrap();
        let mut solver = Ilqg::<N, N, M>::new(T, exact_config()).unwrap();
        let sol = solver.solve(Problem::new(&sys, &cost, &prior, lambda).unwrap(), &x0, None).unwrap();
        let p = sigma.try_inverse().unwrap();
        let mut aug = vec![LqStage::tracking(&q, &r, &xr, &ur); T];
        for t in 0..T {
            aug[t].add_prior(lambda, &ks[t], &kps[t], &refs[t], &p);
        }
        let ric = riccati(&sys, &aug, &qf, &xr);
        let (_, us) = ric.rollout(&sys, &x0);
        for t in 0..T {
            prop_assert!(rel_diff(&sol.controls[t], &us[t]) < 1e-8);
            prop_assert!(rel_diff(&sol.gains[t], &ric.gains[t]) < 1e-8);
            let cov = ric.quu[t].try_inverse().unwrap() * (1.0 + lambda);
            prop_assert!(rel_diff(&sol.covariances[t], &cov) < 1e-8);
        }
        let c = ric.cost(&x0);
        prop_assert!(((sol.stats.cost - c) / c.abs().max(1.0)).abs() < 1e-9);
    }

    /// λ = 0 gives exactly (bit for bit) the solve without a prior.
    #[test]
    fn zero_lambda_changes_nothing(
        (sys, q, r, qf, xr, ur, x0) in lq_problem::<N, M>(),
        mu in vector::<M>(2.0),
        sigma in spd::<M>(1.0, 0.2),
        kp in matrix::<M, N>(0.5),
    ) {
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        let cfg = IlqgConfig { max_iterations: 3, ..Default::default() };
        let mut solver = Ilqg::<N, N, M>::new(T, cfg).unwrap();
        let none = solver.solve(Problem::without_prior(&sys, &cost), &x0, None).unwrap().clone();
        let action = ActionPrior::new(mu, sigma).unwrap();
        let with_action = solver.solve(Problem::new(&sys, &cost, &action, 0.0).unwrap(), &x0, None).unwrap().clone();
        let lg = LinearGaussianPrior::new(vec![mu; T], vec![kp; T], vec![xr; T], vec![sigma; T]).unwrap();
        let with_lg = solver.solve(Problem::new(&sys, &cost, &lg, 0.0).unwrap(), &x0, None).unwrap().clone();
        for other in [&with_action, &with_lg] {
            prop_assert_eq!(&none.states, &other.states);
            prop_assert_eq!(&none.controls, &other.controls);
            prop_assert_eq!(&none.gains, &other.gains);
            prop_assert_eq!(&none.covariances, &other.covariances);
            prop_assert_eq!(none.stats.cost, other.stats.cost);
        }
    }

    /// λ → ∞ (1e9): the first control is the prior mean, its covariance the
    /// prior's; with a linear-Gaussian prior every knot follows the prior.
    /// (The deviation is O(|∇ task cost| / λ), which grows with the
    /// instability of the open loop and of the prior's closed loop: both are
    /// kept near neutral stability for a fixed "infinity".)
    #[test]
    fn huge_lambda_gives_the_prior(
        (sys, q, r, qf, xr, ur, x0) in lq_problem_with::<N, M>(0.1),
        mu in vector::<M>(2.0),
        sigma in spd::<M>(1.0, 0.2),
        kp in matrix::<M, N>(0.05),
        xref in vector::<N>(1.0),
    ) {
        let lambda = 1e9;
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        let mut solver = Ilqg::<N, N, M>::new(T, IlqgConfig::default()).unwrap();
        let action = ActionPrior::new(mu, sigma).unwrap();
        let sol = solver.solve(Problem::new(&sys, &cost, &action, lambda).unwrap(), &x0, None).unwrap();
        prop_assert!((sol.controls[0] - mu).amax() < 1e-6 * (1.0 + mu.amax()), "{} vs {}", sol.controls[0], mu);
        prop_assert!(rel_diff(&sol.covariances[0], &sigma) < 1e-6);
        prop_assert!(sol.stats.kl < 1e-6);

        let lg = LinearGaussianPrior::new(vec![mu; T], vec![kp; T], vec![xref; T], vec![sigma; T]).unwrap();
        let sol = solver.solve(Problem::new(&sys, &cost, &lg, lambda).unwrap(), &x0, None).unwrap();
        for t in 0..T {
            let target = mu + kp * (sol.states[t] - xref);
            prop_assert!((sol.controls[t] - target).amax() < 1e-4 * target.amax().max(1.0),
                "t {}: {} vs {}", t, sol.controls[t], target);
            prop_assert!(rel_diff(&sol.covariances[t], &sigma) < 1e-4,
                "t {}: {} vs {}", t, sol.covariances[t], sigma);
        }
    }
}

/// `m` rescaled to spectral radius exactly `rho`; with `all_modes`, first
/// replaced by its orthogonal QR factor, so that every eigenvalue has
/// modulus `rho` (the hardest case: every pair of modes grows like ρ²).
fn with_spectral_radius(m: SMatrix<f64, N, N>, rho: f64, all_modes: bool) -> SMatrix<f64, N, N> {
    let m = if all_modes { m.qr().q() } else { m };
    let radius = m
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    m * (rho / radius)
}

/// Largest relative gain error `max_t max|K_t − K*_t| / max|K*_t|` of one
/// exact iteration against the reference Riccati recursion, on the open-loop
/// unstable system `x₊ = A x + B u` with `ρ(A) = rho` (zero references, so
/// the nominal plan stays at the origin and only the gains are non-trivial).
fn unstable_gain_error(
    a: SMatrix<f64, N, N>,
    b: SMatrix<f64, N, M>,
    q: SMatrix<f64, N, N>,
    r: SMatrix<f64, M, M>,
    qf: SMatrix<f64, N, N>,
    horizon: usize,
) -> f64 {
    let sys = crate::systems::LinearSystem::<N, M>::unbounded(a, b, SVector::zeros());
    let (xr, ur, x0) = (SVector::zeros(), SVector::zeros(), SVector::zeros());
    let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
    let mut solver = Ilqg::<N, N, M>::new(horizon, exact_config()).unwrap();
    let sol = solver
        .solve(Problem::without_prior(&sys, &cost), &x0, None)
        .unwrap();
    let stages = vec![LqStage::tracking(&q, &r, &xr, &ur); horizon];
    let ric = riccati(&sys, &stages, &qf, &xr);
    (0..horizon)
        .map(|t| rel_diff(&sol.gains[t], &ric.gains[t]))
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Open-loop unstable systems (spectral radius up to 1.3) over long
    /// horizons (up to 200 knots): the feedback gains stay within a relative
    /// 1e-9 of the (symmetrised) Riccati recursion at every knot. Without
    /// symmetrising `Qxx`, `Quu` and `Vxx`, the antisymmetric rounding error
    /// of `fxᵀ V fx` grows like ρ² per knot and the gains drift (2.5e-6 at
    /// ρ = 1.3, T = 50).
    #[test]
    fn unstable_long_horizon_gains_equal_riccati(
        m in matrix::<N, N>(1.0),
        b in matrix::<N, M>(1.0),
        q in spd::<N>(1.0, 0.1),
        r in spd::<M>(1.0, 0.1),
        qf in spd::<N>(2.0, 1.0),
        rho in 1.0f64..1.3,
        horizon in 50usize..=200,
        all_modes in any::<bool>(),
    ) {
        let a = with_spectral_radius(m, rho, all_modes);
        let err = unstable_gain_error(a, b, q, r, qf, horizon);
        prop_assert!(err < 1e-9, "relative gain error {:e} at rho {}, T {}", err, rho, horizon);
    }
}

/// The corners of the range above, deterministic: ρ = 1.15 and 1.3 at
/// T = 50, 100 and 200.
#[test]
fn unstable_gains_at_the_range_corners() {
    // Fixed pseudo-random entries in [-1, 1].
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let m = SMatrix::<f64, N, N>::from_fn(|_, _| next());
    let b = SMatrix::<f64, N, M>::from_fn(|_, _| next());
    let l = SMatrix::<f64, N, N>::from_fn(|_, _| next());
    let q = l * l.transpose() + SMatrix::identity() * 0.1;
    let lr = SMatrix::<f64, M, M>::from_fn(|_, _| next());
    let r = lr * lr.transpose() + SMatrix::identity() * 0.1;
    let qf = q * 2.0 + SMatrix::identity();
    let mut worst = (0.0, 0.0, 0);
    for rho in [1.15, 1.3] {
        for horizon in [50, 100, 200] {
            let a = with_spectral_radius(m, rho, true);
            let err = unstable_gain_error(a, b, q, r, qf, horizon);
            println!("rho {rho} T {horizon}: relative gain error {err:e}");
            if err.is_nan() || err > worst.0 {
                worst = (err, rho, horizon);
            }
        }
    }
    let (err, rho, horizon) = worst;
    assert!(
        err < 1e-9,
        "relative gain error {err:e} at rho {rho}, T {horizon}"
    );
}

#[test]
fn termination_reports_max_iterations_and_stepwise_use_matches_solve() {
    let sys = crate::systems::LinearSystem::<2, 1>::unbounded(
        SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0),
        SMatrix::<f64, 2, 1>::new(0.005, 0.1),
        SVector::zeros(),
    );
    let cost = QuadraticCost::diagonal(
        sys.clone(),
        SVector::<f64, 2>::new(1.0, 0.0),
        SVector::zeros(),
        SVector::<f64, 2>::new(1.0, 0.1),
        SVector::<f64, 1>::new(0.01),
        SVector::<f64, 2>::new(100.0, 10.0),
    )
    .unwrap();
    let mut solver = Ilqg::<2, 2, 1>::new(20, exact_config()).unwrap();
    let x0 = SVector::<f64, 2>::zeros();
    let sol = solver
        .solve(Problem::without_prior(&sys, &cost), &x0, None)
        .unwrap()
        .clone();
    assert_eq!(sol.stats.termination, Termination::MaxIterations);
    assert!(!sol.stats.converged);
    let mut session = solver
        .start(Problem::without_prior(&sys, &cost), &x0, None)
        .unwrap();
    assert_eq!(
        session.solution().stats.initial_cost,
        sol.stats.initial_cost
    );
    assert_eq!(session.problem().lambda(), 0.0);
    let report = session.iterate().unwrap();
    assert_eq!(report.termination, Some(Termination::MaxIterations));
    // Once stopped, iterating again changes nothing.
    assert_eq!(session.iterate().unwrap(), report);
    assert_eq!(session.finish(), &sol);
    assert_eq!(solver.solution(), &sol);
    // `run` is the rest of `solve`.
    let session = solver
        .start(Problem::without_prior(&sys, &cost), &x0, None)
        .unwrap();
    assert_eq!(session.run().unwrap(), &sol);
}
