//! Dataset storage and validation.

use nalgebra::{SMatrix, SVector};
use plato_policy::{Dataset, PolicyError};
use proptest::prelude::*;

use crate::strategies::spd;

#[test]
fn push_and_read_back() {
    let mut d = Dataset::<2>::new(3).unwrap();
    assert!(d.is_empty());
    let p = SMatrix::<f64, 2, 2>::new(2.0, 0.5, 0.5, 1.0);
    d.push(&[1.0, 2.0, 3.0], SVector::<f64, 2>::new(440.0, 441.0), p)
        .unwrap();
    d.push(
        &[4.0, 5.0, 6.0],
        SVector::<f64, 2>::new(442.0, 443.0),
        p * 2.0,
    )
    .unwrap();
    assert_eq!(d.len(), 2);
    assert_eq!(d.observation_dim(), 3);
    assert_eq!(d.observation(1), Some(&[4.0, 5.0, 6.0][..]));
    assert_eq!(d.target_mean(0), Some(SVector::<f64, 2>::new(440.0, 441.0)));
    assert_eq!(d.precision(1), Some(p * 2.0));
    assert_eq!(d.get(2), None);
    assert_eq!(d.iter().count(), 2);
    assert_eq!(d.mean_precision().unwrap(), p * 1.5);
    assert_eq!(d.observations_flat().len(), 6);
    d.clear();
    assert!(d.is_empty());
    assert_matches!(d.mean_precision(), Err(PolicyError::EmptyDataset));
}

#[test]
fn rejects_bad_samples_and_stays_unchanged() {
    let mut d = Dataset::<2>::new(2).unwrap();
    let good = SMatrix::<f64, 2, 2>::identity();
    let mu = SVector::<f64, 2>::new(440.0, 440.0);
    assert!(matches!(
        d.push(&[1.0], mu, good),
        Err(PolicyError::DimensionMismatch {
            what: "observation",
            expected: 2,
            found: 1
        })
    ));
    assert_matches!(
        d.push(&[1.0, f64::NAN], mu, good),
        Err(PolicyError::NonFinite {
            what: "observation",
            index: 1
        })
    );
    assert_matches!(
        d.push(
            &[1.0, 2.0],
            SVector::<f64, 2>::new(f64::INFINITY, 0.0),
            good
        ),
        Err(PolicyError::NonFinite {
            what: "target mean",
            index: 0
        })
    );
    let mut nan_p = good;
    nan_p[(1, 0)] = f64::NAN;
    assert!(matches!(
        d.push(&[1.0, 2.0], mu, nan_p),
        Err(PolicyError::NonFinite {
            what: "precision",
            ..
        })
    ));
    let asym = SMatrix::<f64, 2, 2>::new(1.0, 0.5, 0.0, 1.0);
    assert_matches!(
        d.push(&[1.0, 2.0], mu, asym),
        Err(PolicyError::InvalidPrecision {
            reason: "not symmetric"
        })
    );
    // Indefinite: eigenvalues 3 and −1.
    let indefinite = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0);
    assert!(matches!(
        d.push(&[1.0, 2.0], mu, indefinite),
        Err(PolicyError::InvalidPrecision { .. })
    ));
    assert!(matches!(
        d.push(&[1.0, 2.0], mu, -good),
        Err(PolicyError::InvalidPrecision { .. })
    ));
    assert!(d.is_empty());
    // PSD (singular) and zero precisions are fine.
    d.push(
        &[1.0, 2.0],
        mu,
        SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0),
    )
    .unwrap();
    d.push(&[1.0, 2.0], mu, SMatrix::<f64, 2, 2>::zeros())
        .unwrap();
    assert_eq!(d.len(), 2);
    assert!(matches!(
        Dataset::<2>::new(0),
        Err(PolicyError::InvalidConfig { .. })
    ));
    assert!(matches!(
        Dataset::<0>::new(3),
        Err(PolicyError::InvalidConfig { .. })
    ));
}

/// Tiny asymmetry from rounding is accepted and symmetrised.
#[test]
fn near_symmetric_precision_is_symmetrised() {
    let mut d = Dataset::<2>::new(1).unwrap();
    let p = SMatrix::<f64, 2, 2>::new(1.0, 0.3, 0.3 + 1e-13, 1.0);
    d.push(&[0.0], SVector::<f64, 2>::zeros(), p).unwrap();
    let stored = d.precision(0).unwrap();
    assert_eq!(stored, stored.transpose());
}

/// A million samples of a 40-dim observation fit in flat storage.
#[test]
fn holds_a_million_samples() {
    let n = 1_000_000;
    let mut d = Dataset::<4>::with_capacity(40, n).unwrap();
    let o = [0.5; 40];
    let p = SMatrix::<f64, 4, 4>::identity();
    for i in 0..n {
        d.push(&o, SVector::<f64, 4>::repeat(i as f64), p).unwrap();
    }
    assert_eq!(d.len(), n);
    assert_eq!(
        d.target_mean(n - 1),
        Some(SVector::<f64, 4>::repeat((n - 1) as f64))
    );
    assert_eq!(d.observations_flat().len(), 40 * n);
}

proptest! {
    /// Every SPD precision is accepted and read back symmetric.
    #[test]
    fn accepts_every_spd_precision(p in spd::<4>(1.0), o in prop::collection::vec(-5.0f64..5.0, 3)) {
        let mut d = Dataset::<4>::new(3).unwrap();
        d.push(&o, SVector::<f64, 4>::repeat(440.0), p).unwrap();
        let stored = d.precision(0).unwrap();
        prop_assert_eq!(stored, stored.transpose());
        prop_assert!((stored - p).norm() <= 1e-12 * p.norm());
        prop_assert_eq!(d.observation(0).unwrap(), &o[..]);
    }

    /// Every negative-definite precision is rejected.
    #[test]
    fn rejects_every_negative_definite_precision(p in spd::<4>(1.0)) {
        let mut d = Dataset::<4>::new(1).unwrap();
        prop_assert!(d.push(&[0.0], SVector::<f64, 4>::zeros(), -p).is_err());
        prop_assert!(d.is_empty());
    }
}
