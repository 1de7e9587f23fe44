//! Cost and prior expansions against finite differences.

use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};
use plato_dynamics::quadrotor::state_from_parts;
use plato_dynamics::{Dynamics, Quadrotor};
use plato_ilqg::{
    ActionPrior, Cost, KlPrior, LinearGaussianPrior, QuadraticCost, StageExpansion,
    TangentJacobian, TerminalExpansion, prior_penalty, prior_penalty_expansion,
};
use proptest::prelude::*;

use crate::strategies::{linear_system, matrix, spd, vector};

const N: usize = 4;
const M: usize = 2;

/// Central-difference gradient of `f` at 0.
fn fd_gradient<const K: usize>(f: impl Fn(&SVector<f64, K>) -> f64, h: f64) -> SVector<f64, K> {
    let mut g = SVector::zeros();
    let mut e = SVector::<f64, K>::zeros();
    for i in 0..K {
        e[i] = h;
        let p = f(&e);
        e[i] = -h;
        let m = f(&e);
        e[i] = 0.0;
        g[i] = (p - m) / (2.0 * h);
    }
    g
}

/// Central-difference Jacobian of a vector function at 0.
fn fd_jacobian<const K: usize, const R: usize>(
    f: impl Fn(&SVector<f64, K>) -> SVector<f64, R>,
    h: f64,
) -> SMatrix<f64, R, K> {
    let mut j = SMatrix::<f64, R, K>::zeros();
    let mut e = SVector::<f64, K>::zeros();
    for i in 0..K {
        e[i] = h;
        let p = f(&e);
        e[i] = -h;
        let m = f(&e);
        e[i] = 0.0;
        j.set_column(i, &((p - m) / (2.0 * h)));
    }
    j
}

fn close<const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    tol: f64,
) -> bool {
    (a - b).amax() <= tol * (1.0 + b.amax())
}

/// Checks a stage expansion of `l(x ⊕ dx, u + du)` against finite
/// differences of the value (gradients) and of the gradients (Hessians).
fn check_stage<const NX: usize, const NDX: usize, const NU: usize>(
    integrate: impl Fn(&SVector<f64, NX>, &SVector<f64, NDX>) -> SVector<f64, NX>,
    value: impl Fn(&SVector<f64, NX>, &SVector<f64, NU>) -> f64,
    expand: impl Fn(&SVector<f64, NX>, &SVector<f64, NU>, &mut StageExpansion<NDX, NU>) -> f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    tol: f64,
    check_hessian: bool,
) -> Result<(), TestCaseError> {
    let mut e = StageExpansion::zeros();
    let l = expand(x, u, &mut e);
    prop_assert!((l - value(x, u)).abs() <= 1e-12 * (1.0 + l.abs()));
    let h = 1e-5;
    let lx = fd_gradient(|dx| value(&integrate(x, dx), u), h);
    let lu = fd_gradient(|du| value(x, &(u + du)), h);
    prop_assert!(close(&e.lx, &lx, tol), "lx {} vs {}", e.lx, lx);
    prop_assert!(close(&e.lu, &lu, tol), "lu {} vs {}", e.lu, lu);
    if check_hessian {
        let grad_x = |xx: &SVector<f64, NX>, uu: &SVector<f64, NU>| {
            let mut ee = StageExpansion::zeros();
            expand(xx, uu, &mut ee);
            ee
        };
        let lxx = fd_jacobian(|dx| grad_x(&integrate(x, dx), u).lx, h);
        let luu = fd_jacobian(|du| grad_x(x, &(u + du)).lu, h);
        let lux = fd_jacobian(|dx| grad_x(&integrate(x, dx), u).lu, h);
        prop_assert!(close(&e.lxx, &lxx, tol), "lxx {} vs {}", e.lxx, lxx);
        prop_assert!(close(&e.luu, &luu, tol), "luu");
        prop_assert!(close(&e.lux, &lux, tol), "lux {} vs {}", e.lux, lux);
        prop_assert!(close(&e.lxx, &e.lxx.transpose(), 1e-12));
    }
    Ok(())
}

fn random_quad_state(
    axis: Vector3<f64>,
    angle: f64,
    p: Vector3<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
) -> SVector<f64, 13> {
    let axis = if axis.norm() < 1e-3 {
        Vector3::z()
    } else {
        axis
    };
    let q = UnitQuaternion::from_scaled_axis(axis.normalize() * angle);
    state_from_parts(&p, &q, &v, &w)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn quadratic_cost_on_vector_space(
        sys in linear_system::<N, M>(),
        q in spd::<N>(1.0, 0.0), r in spd::<M>(1.0, 0.0), qf in spd::<N>(1.0, 0.0),
        xr in vector::<N>(2.0), ur in vector::<M>(2.0),
        x in vector::<N>(3.0), u in vector::<M>(3.0),
    ) {
        let cost = QuadraticCost::new(sys.clone(), xr, ur, q, r, qf).unwrap();
        check_stage(
            |x, dx| sys.integrate(x, dx),
            |x, u| cost.stage_cost(3, x, u),
            |x, u, e| cost.stage_expansion(3, x, u, e),
            &x, &u, 1e-6, true,
        )?;
        let mut te = TerminalExpansion::zeros();
        let lf = cost.terminal_expansion(&x, &mut te);
        prop_assert!((lf - cost.terminal_cost(&x)).abs() < 1e-12 * (1.0 + lf));
        let g = fd_gradient(|dx| cost.terminal_cost(&(x + dx)), 1e-5);
        prop_assert!(close(&te.lx, &g, 1e-6));
        prop_assert_eq!(te.lxx, qf);
    }

    #[test]
    fn prior_penalties_on_vector_space(
        sys in linear_system::<N, M>(),
        mu in vector::<M>(2.0), sigma in spd::<M>(1.0, 0.2),
        kp in matrix::<M, N>(1.0), xref in vector::<N>(2.0),
        lambda in 0.0f64..20.0,
        x in vector::<N>(3.0), u in vector::<M>(3.0),
    ) {
        let action = ActionPrior::new(mu, sigma).unwrap();
        let lg = LinearGaussianPrior::new(vec![mu; 2], vec![kp; 2], vec![xref; 2], vec![sigma; 2]).unwrap();
        let terms = [
            KlPrior::<N, N, M>::term(&action, 0).unwrap(),
            lg.term(1).unwrap(),
        ];
        prop_assert!(KlPrior::<N, N, M>::term(&action, 1).is_none());
        prop_assert!(lg.term(2).is_none());
        for term in &terms {
            check_stage(
                |x, dx| sys.integrate(x, dx),
                |x, u| prior_penalty(&sys, term, lambda, x, u),
                |x, u, e| prior_penalty_expansion(&sys, term, lambda, x, u, e),
                &x, &u, 1e-6, true,
            )?;
        }
        // The penalty is the mean-dependent part of λ KL(π ‖ p) for any
        // covariance of π: λ [KL(N(u, S) ‖ p) − KL(N(μ_p, S) ‖ p)].
        let s = SMatrix::<f64, M, M>::identity() * 0.3;
        let term = &terms[1];
        let mu_p = term.mean_at(&sys, &x);
        let kl_diff = plato_ilqg::gaussian_kl(&u, &s, &mu_p, &sigma)
            - plato_ilqg::gaussian_kl(&mu_p, &s, &mu_p, &sigma);
        let pen = prior_penalty(&sys, term, lambda, &x, &u);
        prop_assert!((pen - lambda * kl_diff).abs() < 1e-8 * (1.0 + pen));
    }

    /// On the quadrotor's manifold the finite-difference tangent Jacobian
    /// gives exact gradients and, near the reference, the exact Hessian.
    #[test]
    fn quadratic_cost_on_quadrotor_manifold(
        axis in vector::<3>(1.0), angle in -3.0f64..3.0,
        p in vector::<3>(2.0), v in vector::<3>(2.0), w in vector::<3>(3.0),
        axis_ref in vector::<3>(1.0), angle_ref in -3.0f64..3.0,
        weights in prop::collection::vec(0.0f64..10.0, 12),
        u in vector::<4>(100.0),
    ) {
        let quad = Quadrotor::hummingbird();
        let x = random_quad_state(axis, angle, p, v, w);
        let xr = random_quad_state(axis_ref, angle_ref, Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let q = SVector::<f64, 12>::from_column_slice(&weights);
        let uh = quad.hover_control();
        let cost = QuadraticCost::diagonal(quad.clone(), xr, uh, q, SVector::repeat(1e-3), q * 10.0)
            .unwrap()
            .with_tangent_jacobian(TangentJacobian::FiniteDifference { step: 1e-6 })
            .unwrap();
        let u = uh + u;
        check_stage(
            |x, dx| quad.integrate(x, dx),
            |x, u| cost.stage_cost(0, x, u),
            |x, u, e| cost.stage_expansion(0, x, u, e),
            &x, &u, 1e-5, false,
        )?;
        // Near the reference the Gauss–Newton Hessian is the exact one.
        let mut dx = SVector::<f64, 12>::zeros();
        for (i, c) in dx.iter_mut().enumerate() {
            *c = 1e-4 * ((i as f64) - 5.5);
        }
        let xn = quad.integrate(&xr, &dx);
        let mut e = StageExpansion::zeros();
        cost.stage_expansion(0, &xn, &u, &mut e);
        let hess = fd_jacobian(
            |d| {
                let mut ee = StageExpansion::zeros();
                cost.stage_expansion(0, &quad.integrate(&xn, d), &u, &mut ee);
                ee.lx
            },
            1e-5,
        );
        prop_assert!(close(&e.lxx, &hess, 1e-3), "lxx {} vs {}", e.lxx, hess);
    }

    /// With an isotropic weight on the rotation error, the identity tangent
    /// Jacobian still gives the exact gradient (documented property).
    #[test]
    fn identity_jacobian_gradient_exact_for_isotropic_rotation_weight(
        axis in vector::<3>(1.0), angle in -3.0f64..3.0,
        p in vector::<3>(2.0), v in vector::<3>(2.0), w in vector::<3>(3.0),
        axis_ref in vector::<3>(1.0), angle_ref in -1.5f64..1.5,
        wp in 0.0f64..10.0, wr in 0.0f64..10.0, wv in 0.0f64..10.0, ww in 0.0f64..10.0,
    ) {
        let quad = Quadrotor::hummingbird();
        let x = random_quad_state(axis, angle, p, v, w);
        let xr = random_quad_state(axis_ref, angle_ref, Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        // Stay away from the cut locus of the short-arc logarithm (|θ| = π).
        let rot = quad.difference(&xr, &x).fixed_rows::<3>(3).norm();
        prop_assume!(rot < 3.0);
        let mut q = SVector::<f64, 12>::zeros();
        q.fixed_rows_mut::<3>(0).fill(wp);
        q.fixed_rows_mut::<3>(3).fill(wr);
        q.fixed_rows_mut::<3>(6).fill(wv);
        q.fixed_rows_mut::<3>(9).fill(ww);
        let uh = quad.hover_control();
        let cost = QuadraticCost::diagonal(quad.clone(), xr, uh, q, SVector::repeat(1e-3), q).unwrap();
        check_stage(
            |x, dx| quad.integrate(x, dx),
            |x, u| cost.stage_cost(0, x, u),
            |x, u, e| cost.stage_expansion(0, x, u, e),
            &x, &uh, 1e-5, false,
        )?;
    }
}
