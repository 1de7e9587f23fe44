//! Bad inputs give errors naming the field, never panics or NaN.

use nalgebra::{DMatrix, SMatrix, SVector};
use plato_policy::{Dataset, GaussianMlp, MlpConfig, Policy, PolicyError, TrainConfig};

fn small_data() -> Dataset<2> {
    let mut d = Dataset::<2>::new(3).unwrap();
    for i in 0..20 {
        let t = i as f64;
        d.push(
            &[t, t.sin(), 1.0],
            SVector::<f64, 2>::new(440.0 + t, 430.0),
            SMatrix::<f64, 2, 2>::identity(),
        )
        .unwrap();
    }
    d
}

fn field_of(e: PolicyError) -> String {
    match e {
        PolicyError::InvalidConfig { field, .. } => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn train_config_errors_name_field_and_range() {
    assert_matches!(TrainConfig::default().validate(), Ok(()));
    let cases: Vec<(TrainConfig, &str)> = vec![
        (
            TrainConfig {
                learning_rate: 0.0,
                ..TrainConfig::default()
            },
            "TrainConfig::learning_rate",
        ),
        (
            TrainConfig {
                learning_rate: f64::NAN,
                ..TrainConfig::default()
            },
            "TrainConfig::learning_rate",
        ),
        (
            TrainConfig {
                beta1: 1.0,
                ..TrainConfig::default()
            },
            "TrainConfig::beta1",
        ),
        (
            TrainConfig {
                beta2: -0.1,
                ..TrainConfig::default()
            },
            "TrainConfig::beta2",
        ),
        (
            TrainConfig {
                epsilon: 0.0,
                ..TrainConfig::default()
            },
            "TrainConfig::epsilon",
        ),
        (
            TrainConfig {
                weight_decay: -1.0,
                ..TrainConfig::default()
            },
            "TrainConfig::weight_decay",
        ),
        (
            TrainConfig {
                batch_size: 0,
                ..TrainConfig::default()
            },
            "TrainConfig::batch_size",
        ),
        (
            TrainConfig {
                epochs: 0,
                ..TrainConfig::default()
            },
            "TrainConfig::epochs",
        ),
        (
            TrainConfig {
                step_budget: 2_000_000_000,
                ..TrainConfig::default()
            },
            "TrainConfig::step_budget",
        ),
    ];
    for (config, field) in cases {
        let err = config.validate().unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("expected"), "{msg}");
        assert_eq!(field_of(err), field);
        // fit refuses it too, leaving the model untouched.
        let mut m = GaussianMlp::<2>::new(3, MlpConfig::default()).unwrap();
        let before = m.clone();
        assert!(m.fit(&small_data(), &config).is_err());
        assert_eq!(m, before);
    }
}

#[test]
fn mlp_config_errors() {
    let bad = MlpConfig {
        hidden: vec![40, 0],
        ..MlpConfig::default()
    };
    assert_eq!(
        field_of(GaussianMlp::<2>::new(3, bad).unwrap_err()),
        "MlpConfig::hidden[1]"
    );
    let deep = MlpConfig {
        hidden: vec![2; 17],
        ..MlpConfig::default()
    };
    assert_eq!(
        field_of(GaussianMlp::<2>::new(3, deep).unwrap_err()),
        "MlpConfig::hidden.len()"
    );
    assert_eq!(
        field_of(GaussianMlp::<2>::new(0, MlpConfig::default()).unwrap_err()),
        "observation_dim"
    );
    assert_eq!(
        field_of(GaussianMlp::<0>::new(3, MlpConfig::default()).unwrap_err()),
        "NU"
    );
}

#[test]
fn act_rejects_wrong_length_and_non_finite() {
    let m = GaussianMlp::<2>::new(3, MlpConfig::default()).unwrap();
    assert_matches!(
        m.act(&[1.0, 2.0]),
        Err(PolicyError::DimensionMismatch {
            what: "observation",
            expected: 3,
            found: 2
        })
    );
    assert_matches!(
        m.act(&[1.0, f64::NAN, 0.0]),
        Err(PolicyError::NonFinite {
            what: "observation",
            index: 1
        })
    );
    assert_matches!(
        m.act(&[f64::NEG_INFINITY, 0.0, 0.0]),
        Err(PolicyError::NonFinite {
            what: "observation",
            index: 0
        })
    );
    // Overflowing outputs are caught, not returned.
    assert!(m.act(&[1e308, 1e308, 1e308]).is_err());
    let mut jac = DMatrix::<f64>::zeros(2, 2);
    assert!(matches!(
        m.mean_jacobian(&[0.0; 3], &mut jac),
        Err(PolicyError::DimensionMismatch { .. })
    ));
    let mut flat = vec![0.0; 5];
    assert!(matches!(
        m.mean_jacobian_to_slice(&[0.0; 3], &mut flat),
        Err(PolicyError::DimensionMismatch { .. })
    ));
    assert!(
        m.mean_jacobian_to_slice(&[f64::NAN; 3], &mut [0.0; 6])
            .is_err()
    );
}

#[test]
fn training_and_loss_reject_bad_data() {
    let mut m = GaussianMlp::<2>::new(3, MlpConfig::default()).unwrap();
    let empty = Dataset::<2>::new(3).unwrap();
    assert_matches!(
        m.fit(&empty, &TrainConfig::default()),
        Err(PolicyError::EmptyDataset)
    );
    assert_matches!(m.loss(&empty), Err(PolicyError::EmptyDataset));
    let other = Dataset::<2>::new(4).unwrap();
    assert!(matches!(
        m.fit(&other, &TrainConfig::default()),
        Err(PolicyError::DimensionMismatch { .. })
    ));
    // All-zero precisions: nothing to learn.
    let mut zero = Dataset::<2>::new(3).unwrap();
    zero.push(
        &[0.0; 3],
        SVector::<f64, 2>::zeros(),
        SMatrix::<f64, 2, 2>::zeros(),
    )
    .unwrap();
    assert_matches!(
        m.fit(&zero, &TrainConfig::default()),
        Err(PolicyError::DegeneratePrecision)
    );
    assert!(!m.is_normalised());

    let data = small_data();
    let mut g = vec![0.0; m.parameter_count()];
    assert_matches!(
        m.loss_and_gradient(&data, &[], &mut g),
        Err(PolicyError::EmptyDataset)
    );
    assert!(matches!(
        m.loss_and_gradient(&data, &[20], &mut g),
        Err(PolicyError::InvalidConfig { .. })
    ));
    assert!(matches!(
        m.loss_and_gradient(&data, &[0], &mut g[1..]),
        Err(PolicyError::DimensionMismatch { .. })
    ));

    let n = m.parameter_count();
    assert!(matches!(
        m.set_parameters(&vec![0.0; n + 1]),
        Err(PolicyError::DimensionMismatch { .. })
    ));
    let mut bad = m.parameters().to_vec();
    bad[3] = f64::NAN;
    assert_matches!(
        m.set_parameters(&bad),
        Err(PolicyError::NonFinite {
            what: "parameters",
            index: 3
        })
    );
    assert!(m.parameters().iter().all(|v| v.is_finite()));
}

#[test]
fn covariance_and_precision_validation() {
    let mut m = GaussianMlp::<2>::new(3, MlpConfig::default()).unwrap();
    assert_eq!(m.covariance(), SMatrix::<f64, 2, 2>::identity());
    assert!(
        m.set_covariance(SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0))
            .is_err()
    );
    assert!(
        m.set_covariance(SMatrix::<f64, 2, 2>::new(1.0, 0.1, 0.0, 1.0))
            .is_err()
    );
    m.set_covariance(SMatrix::<f64, 2, 2>::new(4.0, 1.0, 1.0, 2.0))
        .unwrap();
    let a = m.act(&[0.0; 3]).unwrap();
    let p = a.precision().unwrap();
    assert!((p * a.covariance - SMatrix::<f64, 2, 2>::identity()).norm() < 1e-12);
    let singular = plato_policy::GaussianAction::<2> {
        mean: SVector::zeros(),
        covariance: SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0),
    };
    assert!(matches!(
        singular.precision(),
        Err(PolicyError::NotPositiveDefinite { .. })
    ));
}
