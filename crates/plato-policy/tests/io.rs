//! Save/load round trips and corrupt files.

use nalgebra::{SMatrix, SVector};
use plato_policy::{
    Dataset, FORMAT_VERSION, GaussianMlp, MlpConfig, Policy, PolicyError, TrainConfig,
};

fn trained() -> (GaussianMlp<4>, Dataset<4>) {
    let mut data = Dataset::<4>::new(6).unwrap();
    for i in 0..300 {
        let t = i as f64 / 300.0;
        let o: Vec<f64> = (0..6).map(|j| (t * (j + 1) as f64 * 3.0).sin()).collect();
        let mu = SVector::<f64, 4>::from_fn(|k, _| 441.7 + 10.0 * o[k] * o[k + 1]);
        data.push(&o, mu, SMatrix::<f64, 4, 4>::identity() * (1.0 + t))
            .unwrap();
    }
    let mut m = GaussianMlp::<4>::new(
        6,
        MlpConfig {
            seed: 4,
            ..MlpConfig::default()
        },
    )
    .unwrap();
    m.fit(
        &data,
        &TrainConfig {
            epochs: 3,
            ..TrainConfig::default()
        },
    )
    .unwrap();
    (m, data)
}

fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!(
        "plato-policy-test-{}-{name}.json",
        std::process::id()
    ))
}

#[test]
fn save_load_round_trip_is_bitwise() {
    let (m, data) = trained();
    let path = temp_path("roundtrip");
    m.save(&path).unwrap();
    let back = GaussianMlp::<4>::load(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(back, m);
    for s in data.iter() {
        let (a, b) = (
            m.act(s.observation).unwrap(),
            back.act(s.observation).unwrap(),
        );
        for k in 0..4 {
            assert_eq!(a.mean[k].to_bits(), b.mean[k].to_bits());
        }
        assert_eq!(a.covariance, b.covariance);
    }
    assert_eq!(GaussianMlp::<4>::from_json(&m.to_json()).unwrap(), m);
    // A loaded model keeps training exactly like the original.
    let (mut x, mut y) = (m.clone(), back);
    let cfg = TrainConfig {
        epochs: 1,
        ..TrainConfig::default()
    };
    assert_eq!(x.fit(&data, &cfg).unwrap(), y.fit(&data, &cfg).unwrap());
    assert_eq!(x, y);
    // An untrained model round-trips too.
    let fresh = GaussianMlp::<4>::new(6, MlpConfig::default()).unwrap();
    assert_eq!(
        GaussianMlp::<4>::from_json(&fresh.to_json()).unwrap(),
        fresh
    );
}

#[test]
fn mismatched_dimensions_are_errors() {
    let (m, _) = trained();
    let json = m.to_json();
    assert!(matches!(
        GaussianMlp::<3>::from_json(&json),
        Err(PolicyError::DimensionMismatch {
            expected: 3,
            found: 4,
            ..
        })
    ));
    assert!(matches!(
        GaussianMlp::<4>::from_json_checked(&json, 40),
        Err(PolicyError::DimensionMismatch {
            expected: 40,
            found: 6,
            ..
        })
    ));
    assert!(GaussianMlp::<4>::from_json_checked(&json, 6).is_ok());
    let path = temp_path("dims");
    m.save(&path).unwrap();
    assert!(matches!(
        GaussianMlp::<4>::load_checked(&path, 7),
        Err(PolicyError::DimensionMismatch { .. })
    ));
    assert!(GaussianMlp::<4>::load_checked(&path, 6).is_ok());
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn corrupt_or_foreign_files_are_errors() {
    let (m, _) = trained();
    let json = m.to_json();
    let wrong_version = json.replacen(
        &format!("\"version\":{FORMAT_VERSION}"),
        &format!("\"version\":{}", FORMAT_VERSION + 1),
        1,
    );
    assert_ne!(wrong_version, json);
    assert_matches!(
        GaussianMlp::<4>::from_json(&wrong_version),
        Err(PolicyError::UnsupportedVersion { found, supported })
            if found == FORMAT_VERSION + 1 && supported == FORMAT_VERSION
    );
    let cases = [
        json[..json.len() / 2].to_string(),
        String::from("not json"),
        String::from("{}"),
        json.replacen("plato-policy/gaussian-mlp", "something-else", 1),
        json.replacen("\"parameters\":[", "\"parameters\":[1.0,", 1),
        json.replacen("\"input_std\":[", "\"input_std\":[-1.0,", 1),
        json.replacen("\"parameters\":[", "\"parameters\":[1e999,", 1),
        json.replacen("\"precision_scale\":", "\"precision_scale\":-", 1),
        json.replacen("\"hidden\":[40,40]", "\"hidden\":[40,0]", 1),
        json.replacen("\"covariance\":[", "\"covariance\":[-", 1),
    ];
    for bad in cases {
        assert_ne!(bad, json);
        let r = GaussianMlp::<4>::from_json(&bad);
        assert!(
            matches!(r, Err(PolicyError::Format { .. })),
            "{r:?} for {}",
            &bad[..bad.len().min(80)]
        );
    }
    let missing = temp_path("does-not-exist");
    assert!(matches!(
        GaussianMlp::<4>::load(&missing),
        Err(PolicyError::Io { .. })
    ));
    let dir = std::env::temp_dir();
    assert!(matches!(m.save(&dir), Err(PolicyError::Io { .. })));
}

/// Configurations are serde types: JSON round trip, and missing fields take
/// their defaults.
#[test]
fn configs_round_trip_through_json() {
    let cfg = TrainConfig {
        learning_rate: 3e-4,
        batch_size: 128,
        arithmetic: plato_policy::Arithmetic::F64,
        ..TrainConfig::default()
    };
    let back: TrainConfig = serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
    assert_eq!(back, cfg);
    let partial: TrainConfig = serde_json::from_str(r#"{"epochs": 7}"#).unwrap();
    assert_eq!(
        partial,
        TrainConfig {
            epochs: 7,
            ..TrainConfig::default()
        }
    );
    let mlp: MlpConfig = serde_json::from_str(r#"{"activation": "tanh"}"#).unwrap();
    assert_eq!(mlp.hidden, vec![40, 40]);
    assert_eq!(mlp.activation, plato_policy::Activation::Tanh);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

    /// Any architecture, normalisation and parameters survive JSON exactly.
    #[test]
    fn json_round_trip_is_exact_for_random_models(
        (d, config) in crate::strategies::architecture(),
        shift in -1e3f64..1e3,
        seed in proptest::prelude::any::<u64>(),
    ) {
        let mut data = Dataset::<3>::new(d).unwrap();
        for i in 0..5 {
            let o: Vec<f64> = (0..d).map(|j| shift + ((i * 7 + j * 3) as f64).sin() / 3.0).collect();
            let mu = SVector::<f64, 3>::from_fn(|k, _| 440.0 + (i + k) as f64 * 1.7);
            data.push(&o, mu, SMatrix::<f64, 3, 3>::identity() * 1e-3).unwrap();
        }
        let mut m = GaussianMlp::<3>::new(d, MlpConfig { seed, ..config }).unwrap();
        m.fit_normalisation(&data).unwrap();
        let p: Vec<f64> = m.parameters().iter().enumerate().map(|(i, v)| v + (i as f64).cos() / 7.0).collect();
        m.set_parameters(&p).unwrap();
        let back = GaussianMlp::<3>::from_json(&m.to_json()).unwrap();
        proptest::prop_assert_eq!(&back, &m);
        for s in data.iter() {
            let (a, b) = (m.act(s.observation).unwrap(), back.act(s.observation).unwrap());
            for k in 0..3 {
                proptest::prop_assert_eq!(a.mean[k].to_bits(), b.mean[k].to_bits());
            }
        }
    }
}

/// A model file edited as a JSON value: `edit` changes one field.
fn edited(m: &GaussianMlp<4>, edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
    edit(&mut v);
    serde_json::to_string(&v).unwrap()
}

/// The full message (`Display`) of a [`PolicyError::Format`].
fn format_message(r: Result<GaussianMlp<4>, PolicyError>) -> String {
    match r {
        Err(e @ PolicyError::Format { .. }) => e.to_string(),
        other => panic!("expected a Format error, got {other:?}"),
    }
}

/// Load errors name the offending field, briefly (no byte offsets into a
/// 70 kB line).
#[test]
fn load_errors_name_the_field() {
    let (m, _) = trained();
    let cases: [(&str, serde_json::Value, &str); 5] = [
        ("version", serde_json::json!(-1), "field `version`"),
        ("version", serde_json::json!("1"), "field `version`"),
        (
            "observation_dim",
            serde_json::json!(2.5),
            "field `observation_dim`",
        ),
        ("input_std", serde_json::json!("wide"), "field `input_std`"),
        (
            "config",
            serde_json::json!({"hidden": -3}),
            "field `config`",
        ),
    ];
    for (field, value, expected) in cases {
        let json = edited(&m, |v| v[field] = value.clone());
        let msg = format_message(GaussianMlp::<4>::from_json(&json));
        assert!(msg.contains(expected), "{field} = {value}: {msg}");
        assert!(!msg.contains("column"), "{msg}");
        assert!(msg.len() < 200, "{msg}");
    }
    let json = edited(&m, |v| {
        v.as_object_mut().unwrap().remove("precision_scale");
    });
    let msg = format_message(GaussianMlp::<4>::from_json(&json));
    assert!(msg.contains("precision_scale"), "{msg}");
    let json = edited(&m, |v| v["colour"] = serde_json::json!(3));
    let msg = format_message(GaussianMlp::<4>::from_json(&json));
    assert!(msg.contains("colour"), "{msg}");
}

/// A zero, subnormal or non-finite input scale would make the whitened
/// observation infinite (`1 / 5e-324 = inf`): refused at load, naming the
/// field and the entry.
#[test]
fn degenerate_input_std_is_refused_at_load() {
    let (m, _) = trained();
    for bad in [5e-324, 1e-310, 0.0, -0.0, -1.0] {
        let json = edited(&m, |v| v["input_std"][2] = serde_json::json!(bad));
        let msg = format_message(GaussianMlp::<4>::from_json(&json));
        assert!(msg.contains("input_std[2]"), "{bad}: {msg}");
    }
    let json = edited(&m, |v| v["output_std"][1] = serde_json::json!(0.0));
    let msg = format_message(GaussianMlp::<4>::from_json(&json));
    assert!(msg.contains("output_std[1]"), "{msg}");
    // The smallest normal scale is accepted.
    let json = edited(&m, |v| {
        v["input_std"][2] = serde_json::json!(f64::MIN_POSITIVE)
    });
    assert!(GaussianMlp::<4>::from_json(&json).is_ok());
}

/// Errors of other layers stay attached as the `source` of the error that
/// wraps them (and their message is repeated in its `Display`).
#[test]
fn wrapped_errors_keep_their_source() {
    use std::error::Error as _;
    let (m, _) = trained();

    let missing = temp_path("missing-for-source");
    let e = GaussianMlp::<4>::load(&missing).unwrap_err();
    let io = e
        .source()
        .and_then(|s| s.downcast_ref::<std::io::Error>())
        .expect("an io::Error source");
    assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    assert!(e.to_string().ends_with(&io.to_string()), "{e}");
    assert_matches!(e, PolicyError::Io { ref path, .. } if *path == missing);

    let e = GaussianMlp::<4>::from_json("{ not json").unwrap_err();
    assert!(
        e.source()
            .and_then(|s| s.downcast_ref::<serde_json::Error>())
            .is_some_and(|j| j.is_syntax()),
        "{e:?}"
    );

    let json = edited(&m, |v| v["version"] = serde_json::json!("1"));
    let e = GaussianMlp::<4>::from_json(&json).unwrap_err();
    let inner = e
        .source()
        .and_then(|s| s.downcast_ref::<serde_json::Error>())
        .expect("a serde_json source");
    assert!(inner.is_data(), "{inner}");

    let json = edited(&m, |v| v["config"]["hidden"] = serde_json::json!([40, 0]));
    let e = GaussianMlp::<4>::from_json(&json).unwrap_err();
    let inner = e
        .source()
        .and_then(|s| s.downcast_ref::<PolicyError>())
        .expect("a PolicyError source");
    assert_matches!(inner, PolicyError::InvalidConfig { field, .. } if field == "MlpConfig::hidden[1]");

    // Errors without an underlying cause have no source.
    let json = edited(&m, |v| v["colour"] = serde_json::json!(3));
    let e = GaussianMlp::<4>::from_json(&json).unwrap_err();
    assert!(e.source().is_none(), "{e:?}");
}
