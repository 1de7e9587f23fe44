//! The closed-form Gaussian KL divergence.

use nalgebra::{Cholesky, SMatrix, SVector};
use plato_ilqg::gaussian_kl;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::strategies::{spd, vector};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn kl_of_a_gaussian_to_itself_is_zero(mu in vector::<4>(5.0), s in spd::<4>(1.0, 0.05)) {
        prop_assert!(gaussian_kl(&mu, &s, &mu, &s).abs() < 1e-10);
    }

    #[test]
    fn kl_is_nonnegative_and_zero_only_at_equality(
        mu0 in vector::<3>(3.0), s0 in spd::<3>(1.0, 0.05),
        mu1 in vector::<3>(3.0), s1 in spd::<3>(1.0, 0.05),
    ) {
        let kl = gaussian_kl(&mu0, &s0, &mu1, &s1);
        prop_assert!(kl >= 0.0 && kl.is_finite());
        // The mean term alone is a lower bound: ½ dᵀ Σ₁⁻¹ d.
        let d = mu1 - mu0;
        let bound = 0.5 * d.dot(&(s1.try_inverse().unwrap() * d));
        prop_assert!(kl >= bound - 1e-9 * (1.0 + bound));
    }

    #[test]
    fn kl_matches_the_one_dimensional_formula(
        m0 in -5.0f64..5.0, m1 in -5.0f64..5.0, v0 in 0.01f64..10.0, v1 in 0.01f64..10.0,
    ) {
        let kl = gaussian_kl(
            &SVector::<f64, 1>::new(m0), &SMatrix::<f64, 1, 1>::new(v0),
            &SVector::<f64, 1>::new(m1), &SMatrix::<f64, 1, 1>::new(v1),
        );
        let expected = 0.5 * (v0 / v1 + (m1 - m0).powi(2) / v1 - 1.0 + (v1 / v0).ln());
        prop_assert!((kl - expected).abs() < 1e-12 * (1.0 + expected));
    }
}

/// Monte-Carlo estimate `E_p0[ln p0(x) − ln p1(x)]` with a seeded generator.
#[test]
fn kl_matches_monte_carlo() {
    let mu0 = SVector::<f64, 3>::new(0.2, -0.5, 1.0);
    let mu1 = SVector::<f64, 3>::new(-0.3, 0.4, 0.8);
    let s0 = SMatrix::<f64, 3, 3>::new(1.0, 0.3, 0.1, 0.3, 0.8, -0.2, 0.1, -0.2, 0.5);
    let s1 = SMatrix::<f64, 3, 3>::new(1.5, -0.2, 0.0, -0.2, 0.6, 0.1, 0.0, 0.1, 0.9);
    let l0 = Cholesky::new(s0).unwrap().l();
    let log_density = |x: &SVector<f64, 3>, mu: &SVector<f64, 3>, s: &SMatrix<f64, 3, 3>| {
        let c = Cholesky::new(*s).unwrap();
        let d = x - mu;
        let z = c.l().solve_lower_triangular(&d).unwrap();
        let log_det = 2.0 * (0..3).map(|i| c.l()[(i, i)].ln()).sum::<f64>();
        -0.5 * (z.norm_squared() + log_det + 3.0 * (2.0 * std::f64::consts::PI).ln())
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 200_000;
    let mut sum = 0.0;
    let mut sum_sq = 0.0;
    for _ in 0..n {
        let z = SVector::<f64, 3>::from_fn(|_, _| StandardNormal.sample(&mut rng));
        let x = mu0 + l0 * z;
        let v = log_density(&x, &mu0, &s0) - log_density(&x, &mu1, &s1);
        sum += v;
        sum_sq += v * v;
    }
    let mean = sum / n as f64;
    let std_err = ((sum_sq / n as f64 - mean * mean) / n as f64).sqrt();
    let kl = gaussian_kl(&mu0, &s0, &mu1, &s1);
    assert!(
        (kl - mean).abs() < 4.0 * std_err,
        "closed form {kl} vs Monte Carlo {mean} ± {std_err}"
    );
}

#[test]
fn kl_of_invalid_inputs_is_infinite_not_nan() {
    let mu = SVector::<f64, 2>::zeros();
    let good = SMatrix::<f64, 2, 2>::identity();
    let singular = SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0);
    let indefinite = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, -1.0);
    assert_eq!(gaussian_kl(&mu, &singular, &mu, &good), f64::INFINITY);
    assert_eq!(gaussian_kl(&mu, &good, &mu, &indefinite), f64::INFINITY);
    let nan = SVector::<f64, 2>::new(f64::NAN, 0.0);
    assert_eq!(gaussian_kl(&nan, &good, &mu, &good), f64::INFINITY);
    // Known case: unit covariances, KL = ½ |μ₁ − μ₀|².
    let mu1 = SVector::<f64, 2>::new(3.0, 4.0);
    assert!((gaussian_kl(&mu, &good, &mu1, &good) - 12.5).abs() < 1e-12);
}
