//! Nothing non-finite is ever hidden: every intermediate value of the forward
//! pass is checked, and a model file whose normalisation would make the
//! whitened input non-finite is refused at load.

use nalgebra::{SMatrix, SVector};
use plato_policy::{Dataset, GaussianMlp, MlpConfig, Policy, PolicyError};

/// `[1, hidden = [2, 1], 1]` ReLU network with hand-set weights.
fn tiny(params: &[f64]) -> GaussianMlp<1> {
    let mut m = GaussianMlp::<1>::new(
        1,
        MlpConfig {
            hidden: vec![2, 1],
            ..MlpConfig::default()
        },
    )
    .unwrap();
    // Layout: W1 (2x1), b1 (2), W2 (1x2), b2 (1), W3 (1x1), b3 (1).
    m.set_parameters(params).unwrap();
    m
}

fn is_non_finite_error(r: &Result<plato_policy::GaussianAction<1>, PolicyError>) -> bool {
    matches!(r, Err(PolicyError::NonFinite { .. }))
}

/// A hidden pre-activation of `inf - inf = NaN` is turned into 0 by ReLU,
/// so the mean looks finite; `act` must still report it.
#[test]
fn nan_hidden_pre_activation_is_an_error() {
    // a1 = relu([2o, 2o]) = [inf, inf] for o = 1e308; z2 = inf - inf = NaN;
    // a2 = relu(NaN) = 0; mean = b3 = 0.5.
    let m = tiny(&[2.0, 2.0, 0.0, 0.0, 1.0, -1.0, 0.0, 1.0, 0.5]);
    assert_eq!(m.act(&[1.0]).unwrap().mean[0], 0.5);
    let r = m.act(&[1e308]);
    assert!(is_non_finite_error(&r), "{r:?}");
    match r {
        Err(PolicyError::NonFinite { what, .. }) => {
            assert!(what.contains("pre-activation"), "{what}")
        }
        other => panic!("{other:?}"),
    }
    let mut jac = [0.0; 1];
    let r = m.mean_jacobian_to_slice(&[1e308], &mut jac);
    assert!(is_non_finite_error(&r), "{r:?}");
    let mut jac = nalgebra::DMatrix::<f64>::zeros(1, 1);
    assert!(is_non_finite_error(&m.mean_jacobian(&[1e308], &mut jac)));
    // An infinite pre-activation that ReLU would zero is reported too.
    assert_matches!(
        m.act(&[-1e308]).map(|a| a.mean[0]),
        Err(PolicyError::NonFinite {
            what: "pre-activation",
            index: 0
        })
    );
    // Large but representable values pass: a1 = [2e307, 2e307], z2 = 0.
    assert_matches!(m.act(&[1e307]).map(|a| a.mean[0]), Ok(v) if v == 0.5);
}

/// An observation far outside the data overflows the whitening.
#[test]
fn overflowing_whitened_input_is_an_error() {
    let mut data = Dataset::<1>::new(1).unwrap();
    for i in 0..10 {
        let o = if i % 2 == 0 { 0.0 } else { 4e-8 };
        data.push(
            &[o],
            SVector::<f64, 1>::new(1.0 + o),
            SMatrix::<f64, 1, 1>::identity(),
        )
        .unwrap();
    }
    let mut m = tiny(&[1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.5]);
    m.fit_normalisation(&data).unwrap();
    assert!((m.input_std()[0] - 2e-8).abs() < 1e-20);
    assert!(m.act(&[3e-8]).is_ok());
    // Whitened: 1e308 / 2e-8 = inf. Before the check, a1 = [inf, 0],
    // z2 = inf * 0 = NaN, a2 = 0 and the mean was a finite 1.0.
    for o in [1e308, -1e308] {
        match m.act(&[o]) {
            Err(PolicyError::NonFinite { what, index }) => {
                assert_eq!((what, index), ("whitened observation", 0));
            }
            other => panic!("{o}: {other:?}"),
        }
        let mut jac = [0.0; 1];
        assert!(is_non_finite_error(
            &m.mean_jacobian_to_slice(&[o], &mut jac)
        ));
    }
}
