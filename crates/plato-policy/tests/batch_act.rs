//! `Policy::act_batch` of a `GaussianMlp` returns, observation by
//! observation, exactly what `act` returns: the same bits for every action
//! and the same error (variant, field and index) for every bad observation.

use nalgebra::{SMatrix, SVector};
use plato_policy::{
    Activation, Dataset, GaussianAction, GaussianMlp, MlpConfig, Policy, PolicyError, TrainConfig,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A network of `hidden` widths on `dim` inputs, fitted for two epochs on
/// seeded data (so the normalisation and the weights are not trivial).
fn fitted(dim: usize, hidden: Vec<usize>, activation: Activation) -> GaussianMlp<3> {
    let mut rng = ChaCha8Rng::seed_from_u64(dim as u64);
    let mut data = Dataset::<3>::new(dim).unwrap();
    for _ in 0..300 {
        let o: Vec<f64> = (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mu = SVector::<f64, 3>::from_fn(|k, _| 400.0 + 30.0 * o[k % dim].sin());
        data.push(&o, mu, SMatrix::<f64, 3, 3>::identity()).unwrap();
    }
    let config = MlpConfig {
        hidden,
        activation,
        seed: 5,
    };
    let mut m = GaussianMlp::<3>::new(dim, config).unwrap();
    let train = TrainConfig {
        epochs: 2,
        ..TrainConfig::default()
    };
    m.fit(&data, &train).unwrap();
    m
}

/// The same result, bit for bit (errors compared by their fields).
fn same(
    a: &Result<GaussianAction<3>, PolicyError>,
    b: &Result<GaussianAction<3>, PolicyError>,
) -> bool {
    match (a, b) {
        (Ok(x), Ok(y)) => {
            x.mean
                .iter()
                .zip(y.mean.iter())
                .all(|(p, q)| p.to_bits() == q.to_bits())
                && x.covariance == y.covariance
        }
        (Err(e), Err(f)) => format!("{e:?}") == format!("{f:?}"),
        _ => false,
    }
}

fn check(model: &GaussianMlp<3>, observations: &[f64]) {
    let d = model.observation_dim();
    let n = observations.len() / d;
    let mut batch: Vec<Result<GaussianAction<3>, PolicyError>> =
        (0..n).map(|_| Err(PolicyError::EmptyDataset)).collect();
    model.act_batch(observations, &mut batch).unwrap();
    for (i, got) in batch.iter().enumerate() {
        let want = model.act(&observations[i * d..(i + 1) * d]);
        assert!(same(got, &want), "observation {i}: {got:?} vs {want:?}");
    }
}

#[test]
fn batched_actions_are_the_single_actions_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (dim, hidden, activation) in [
        (40, vec![40, 40], Activation::Relu),
        (110, vec![40, 40], Activation::Relu),
        (7, vec![13, 5], Activation::Tanh),
        (3, vec![], Activation::Relu),
        (9, vec![256], Activation::Relu),
    ] {
        let model = fitted(dim, hidden, activation);
        for n in [0, 1, 2, 5, 20] {
            let mut obs: Vec<f64> = (0..n * dim).map(|_| rng.random_range(-3.0..3.0)).collect();
            // Exact zeros exercise the skipped columns.
            for v in obs.iter_mut().step_by(5) {
                *v = 0.0;
            }
            check(&model, &obs);
        }
    }
}

#[test]
fn each_bad_observation_gets_the_error_of_act_and_the_others_fly_on() {
    let model = fitted(6, vec![8, 8], Activation::Relu);
    let good = [0.5, -0.25, 1.0, 0.0, 2.0, -1.0];
    let mut obs = Vec::new();
    obs.extend_from_slice(&good);
    obs.extend_from_slice(&[0.5, f64::NAN, 1.0, 0.0, 2.0, -1.0]);
    obs.extend_from_slice(&[1e308, -1e308, 1e308, 1e308, -1e308, 1e308]);
    obs.extend_from_slice(&[0.5, -0.25, f64::INFINITY, 0.0, 2.0, -1.0]);
    obs.extend_from_slice(&good);
    check(&model, &obs);
    let mut batch: Vec<Result<GaussianAction<3>, PolicyError>> =
        (0..5).map(|_| Err(PolicyError::EmptyDataset)).collect();
    model.act_batch(&obs, &mut batch).unwrap();
    assert!(batch[0].is_ok() && batch[4].is_ok());
    assert!(matches!(
        batch[1],
        Err(PolicyError::NonFinite {
            what: "observation",
            index: 1
        })
    ));
    assert!(batch[2].is_err() && batch[3].is_err());
}

#[test]
fn a_batch_of_the_wrong_length_is_refused_and_leaves_the_actions() {
    let model = fitted(4, vec![5], Activation::Relu);
    let mut batch: Vec<Result<GaussianAction<3>, PolicyError>> =
        (0..2).map(|_| Err(PolicyError::EmptyDataset)).collect();
    let r = model.act_batch(&[0.0; 7], &mut batch);
    assert!(matches!(
        r,
        Err(PolicyError::DimensionMismatch {
            expected: 8,
            found: 7,
            ..
        })
    ));
    assert!(
        batch
            .iter()
            .all(|a| matches!(a, Err(PolicyError::EmptyDataset)))
    );
    // The trait's default (through a reference to a boxed trait object)
    // agrees with the network's own batch.
    let boxed: Box<dyn Policy<3>> = Box::new(model.clone());
    let obs: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut via_box: Vec<Result<GaussianAction<3>, PolicyError>> =
        (0..3).map(|_| Err(PolicyError::EmptyDataset)).collect();
    through(&boxed, &obs, &mut via_box);
    for (i, a) in via_box.iter().enumerate() {
        assert!(same(a, &model.act(&obs[i * 4..(i + 1) * 4])));
    }
}

/// `act_batch` of a policy taken by value (here a reference).
fn through<P: Policy<3>>(p: P, obs: &[f64], out: &mut [Result<GaussianAction<3>, PolicyError>]) {
    p.act_batch(obs, out).unwrap();
}

/// A policy that only has `act`: the default batch is one `act` per
/// observation.
struct Affine;

impl Policy<3> for Affine {
    fn observation_dim(&self) -> usize {
        2
    }

    fn act(&self, o: &[f64]) -> Result<GaussianAction<3>, PolicyError> {
        if o.len() != 2 {
            return Err(PolicyError::DimensionMismatch {
                what: "observation",
                expected: 2,
                found: o.len(),
            });
        }
        Ok(GaussianAction {
            mean: SVector::<f64, 3>::new(o[0], o[1], o[0] - o[1]),
            covariance: SMatrix::identity(),
        })
    }
}

#[test]
fn the_default_batch_calls_act_per_observation() {
    let mut batch: Vec<Result<GaussianAction<3>, PolicyError>> =
        (0..2).map(|_| Err(PolicyError::EmptyDataset)).collect();
    Affine.act_batch(&[1.0, 2.0, 5.0, 3.0], &mut batch).unwrap();
    let means: Vec<f64> = batch.iter().map(|a| a.as_ref().unwrap().mean[2]).collect();
    assert_eq!(means, vec![-1.0, 2.0]);
    assert!(Affine.act_batch(&[1.0; 3], &mut batch).is_err());
}
