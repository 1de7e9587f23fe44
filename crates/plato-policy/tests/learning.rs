//! Training behaviour: fitting a known map, loss decrease, zero-precision
//! controls, closed-form covariance, warm start, determinism.

use nalgebra::{SMatrix, SVector};
use plato_policy::{
    AdamFitter, Arithmetic, Dataset, GaussianMlp, MlpConfig, Policy, PolicyError, TrainConfig,
    covariance_from_precisions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const D: usize = 10;

/// The target map: 4 motor speeds (rad/s) around hover, smooth and nonlinear
/// in a 10-d observation: μ_k(o) = 441.7 + 25 sin(a_kᵀ o + k).
struct Target {
    a: [[f64; D]; 4],
}

impl Target {
    fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut a = [[0.0; D]; 4];
        for row in &mut a {
            for v in row.iter_mut() {
                *v = rng.random_range(-0.6..0.6);
            }
        }
        Self { a }
    }

    fn eval(&self, o: &[f64]) -> SVector<f64, 4> {
        SVector::<f64, 4>::from_fn(|k, _| {
            let z: f64 = self.a[k].iter().zip(o).map(|(a, x)| a * x).sum();
            441.7 + 25.0 * (z + k as f64).sin()
        })
    }
}

/// `n` samples with uniform observations in [-1, 1]¹⁰ and random SPD
/// precisions of order 1/(rad/s)².
fn sample_dataset(target: &Target, n: usize, seed: u64) -> Dataset<4> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Dataset::<4>::with_capacity(D, n).unwrap();
    for _ in 0..n {
        let o: Vec<f64> = (0..D).map(|_| rng.random_range(-1.0..1.0)).collect();
        let a = SMatrix::<f64, 4, 4>::from_fn(|_, _| rng.random_range(-0.5..0.5));
        let p = a * a.transpose() + SMatrix::<f64, 4, 4>::identity() * 0.2;
        data.push(&o, target.eval(&o), p).unwrap();
    }
    data
}

fn rms_error(policy: &GaussianMlp<4>, target: &Target, data: &Dataset<4>) -> f64 {
    let mut sq = 0.0;
    for s in data.iter() {
        let e = policy.act(s.observation).unwrap().mean - target.eval(s.observation);
        sq += e.norm_squared();
    }
    (sq / (4 * data.len()) as f64).sqrt()
}

fn train_config(epochs: usize) -> TrainConfig {
    TrainConfig {
        epochs,
        learning_rate: 3e-3,
        seed: 3,
        ..TrainConfig::default()
    }
}

/// The 40-40 ReLU network learns the 10-d → 4-d sine map: held-out RMS
/// error below 1 rad/s, against a target standard deviation of ~15 rad/s
/// and an untrained error of ~20 rad/s.
#[test]
fn fits_smooth_nonlinear_map_on_held_out_data() {
    let target = Target::new(1);
    let train = sample_dataset(&target, 4000, 2);
    let test = sample_dataset(&target, 1000, 3);
    let mut policy = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let report = policy.fit(&train, &train_config(60)).unwrap();
    let err = rms_error(&policy, &target, &test);
    assert!(err < 1.0, "held-out RMS error {err} rad/s");
    assert!(report.final_loss < 0.01 * report.initial_loss, "{report:?}");
    // The loss decreases over training.
    assert_eq!(report.loss_per_epoch.len(), 60);
    assert!(report.loss_per_epoch[59] < 0.1 * report.loss_per_epoch[0]);
    let increases = report
        .loss_per_epoch
        .windows(2)
        .filter(|w| w[1] > w[0])
        .count();
    assert!(increases < 20, "{:?}", report.loss_per_epoch);
}

/// All-f64 training learns the same map (the default is f32 passes).
#[test]
fn f64_arithmetic_also_learns() {
    let target = Target::new(1);
    let train = sample_dataset(&target, 4000, 2);
    let test = sample_dataset(&target, 1000, 3);
    let mut policy = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let config = TrainConfig {
        arithmetic: Arithmetic::F64,
        ..train_config(60)
    };
    policy.fit(&train, &config).unwrap();
    let err = rms_error(&policy, &target, &test);
    assert!(err < 1.0, "held-out RMS error {err} rad/s");
}

/// A tanh network also trains (loss falls by 20×).
#[test]
fn tanh_network_trains() {
    let target = Target::new(4);
    let train = sample_dataset(&target, 1000, 5);
    let config = MlpConfig {
        activation: plato_policy::Activation::Tanh,
        ..MlpConfig::default()
    };
    let mut policy = GaussianMlp::<4>::new(D, config).unwrap();
    let report = policy.fit(&train, &train_config(40)).unwrap();
    assert!(report.final_loss < 0.05 * report.initial_loss, "{report:?}");
}

/// With control 2's precision row and column zero, changing control 2's
/// target leaves every trained weight identical.
#[test]
fn zero_precision_control_has_no_influence() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let target = Target::new(6);
    let mut a = Dataset::<4>::new(D).unwrap();
    let mut b = Dataset::<4>::new(D).unwrap();
    for _ in 0..500 {
        let o: Vec<f64> = (0..D).map(|_| rng.random_range(-1.0..1.0)).collect();
        let m = SMatrix::<f64, 4, 4>::from_fn(|i, j| {
            if i == 2 || j == 2 {
                0.0
            } else {
                rng.random_range(-0.5..0.5)
            }
        });
        let p = m * m.transpose()
            + SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([0.1, 0.1, 0.0, 0.1]));
        let mu = target.eval(&o);
        let mut mu_b = mu;
        mu_b[2] = rng.random_range(0.0..838.0);
        a.push(&o, mu, p).unwrap();
        b.push(&o, mu_b, p).unwrap();
    }
    for arithmetic in [Arithmetic::F64, Arithmetic::F32] {
        let config = TrainConfig {
            arithmetic,
            weight_decay: 1e-4,
            ..train_config(5)
        };
        let mut pa = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
        let mut pb = pa.clone();
        pa.fit(&a, &config).unwrap();
        pb.fit(&b, &config).unwrap();
        assert_eq!(pa.parameters(), pb.parameters());
        // Sanity: the supervised controls did move.
        assert_ne!(
            pa.parameters(),
            GaussianMlp::<4>::new(D, MlpConfig::default())
                .unwrap()
                .parameters()
        );
    }
}

/// The covariance after fitting is the inverse of the average precision.
#[test]
fn covariance_is_inverse_average_precision() {
    let target = Target::new(7);
    let data = sample_dataset(&target, 300, 8);
    let mut policy = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    policy.fit(&data, &train_config(1)).unwrap();
    let mut mean = SMatrix::<f64, 4, 4>::zeros();
    for s in data.iter() {
        mean += s.precision;
    }
    mean /= data.len() as f64;
    let expected = mean.try_inverse().unwrap();
    let got = policy.act(data.observation(0).unwrap()).unwrap().covariance;
    assert!(
        (got - expected).norm() < 1e-10 * expected.norm(),
        "{got} vs {expected}"
    );
    assert_eq!(got, got.transpose());
    // And the precision helper gives back the average precision.
    let prec = policy
        .act(data.observation(0).unwrap())
        .unwrap()
        .precision()
        .unwrap();
    assert!((prec - mean).norm() < 1e-10 * mean.norm());
}

/// A singular average precision (control 1 never supervised) gives a large,
/// finite variance on that control, via the documented eigenvalue floor.
#[test]
fn singular_average_precision_is_floored() {
    let mut data = Dataset::<2>::new(1).unwrap();
    for i in 0..10 {
        let p = SMatrix::<f64, 2, 2>::new(2.0, 0.0, 0.0, 0.0);
        data.push(&[i as f64], SVector::<f64, 2>::new(400.0, 400.0), p)
            .unwrap();
    }
    let cov = covariance_from_precisions(&data).unwrap();
    assert!((cov[(0, 0)] - 0.5).abs() < 1e-12);
    assert!(cov[(1, 1)].is_finite());
    assert!(
        (cov[(1, 1)] - 1.0 / (2.0 * plato_policy::COVARIANCE_EIGEN_FLOOR)).abs()
            < 1e-3 * cov[(1, 1)]
    );
    let zero = {
        let mut d = Dataset::<2>::new(1).unwrap();
        d.push(
            &[0.0],
            SVector::<f64, 2>::zeros(),
            SMatrix::<f64, 2, 2>::zeros(),
        )
        .unwrap();
        d
    };
    assert_matches!(
        covariance_from_precisions(&zero),
        Err(PolicyError::DegeneratePrecision)
    );
}

/// A second fit continues from the first: its initial loss is the first
/// fit's final loss, and the normalisation from the first fit is kept even
/// when the data grow.
#[test]
fn warm_start_continues_from_previous_weights() {
    let target = Target::new(10);
    let data = sample_dataset(&target, 1000, 11);
    let mut policy = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let first = policy.fit(&data, &train_config(5)).unwrap();
    let second = policy.fit(&data, &train_config(5)).unwrap();
    assert_eq!(second.initial_loss, first.final_loss);
    assert!(second.final_loss < second.initial_loss);

    let mean_before = policy.input_mean().to_vec();
    let out_before = policy.output_mean();
    let mut grown = data.clone();
    let extra = sample_dataset(&Target::new(12), 500, 13);
    for s in extra.iter() {
        grown
            .push(s.observation, s.mean + SVector::repeat(50.0), s.precision)
            .unwrap();
    }
    let before = policy.loss(&grown).unwrap();
    let third = policy.fit(&grown, &train_config(2)).unwrap();
    assert_eq!(third.initial_loss, before);
    assert_eq!(policy.input_mean(), &mean_before[..]);
    assert_eq!(policy.output_mean(), out_before);
}

/// A step budget caps the epochs so that the Adam steps of a fit stay near
/// the budget as the dataset grows, and is bitwise the same as asking for
/// that many epochs.
#[test]
fn step_budget_limits_epochs_as_data_grows() {
    let target = Target::new(10);
    let budget = TrainConfig {
        step_budget: 100,
        batch_size: 50,
        ..train_config(30)
    };
    // 1000 samples = 20 minibatches: 5 epochs; 100 samples: the cap of 30.
    assert_eq!(budget.epochs_for(1000), 5);
    assert_eq!(budget.epochs_for(100), 30);
    assert_eq!(budget.epochs_for(1001), 5);
    assert_eq!(budget.epochs_for(100_000), 1);
    assert_eq!(TrainConfig::default().epochs_for(100_000), 20);
    let data = sample_dataset(&target, 1000, 11);
    let mut a = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let mut b = a.clone();
    let ra = a.fit(&data, &budget).unwrap();
    let rb = b
        .fit(
            &data,
            &TrainConfig {
                step_budget: 0,
                epochs: 5,
                ..budget.clone()
            },
        )
        .unwrap();
    assert_eq!(ra.epochs, 5);
    assert_eq!(ra.loss_per_epoch.len(), 5);
    assert_eq!(ra, rb);
    assert_eq!(a, b);
}

/// Same seeds, same data → bitwise the same model; another shuffle seed
/// gives another model.
#[test]
fn training_is_deterministic_given_seeds() {
    let target = Target::new(14);
    let data = sample_dataset(&target, 700, 15);
    let fit = |seed: u64| {
        let mut p = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
        let r = p
            .fit(
                &data,
                &TrainConfig {
                    seed,
                    ..train_config(3)
                },
            )
            .unwrap();
        (p, r)
    };
    let (a, ra) = fit(1);
    let (b, rb) = fit(1);
    let (c, _) = fit(2);
    assert_eq!(a, b);
    assert_eq!(ra, rb);
    assert_ne!(a.parameters(), c.parameters());
    // Another initialisation seed gives other initial weights.
    let i1 = GaussianMlp::<4>::new(
        D,
        MlpConfig {
            seed: 1,
            ..MlpConfig::default()
        },
    )
    .unwrap();
    let i2 = GaussianMlp::<4>::new(
        D,
        MlpConfig {
            seed: 2,
            ..MlpConfig::default()
        },
    )
    .unwrap();
    assert_ne!(i1.parameters(), i2.parameters());
}

/// The Adam fitter runs epochs one by one, matching `fit`, and copes with a
/// dataset that grows between epochs.
#[test]
fn fitter_epochs_match_fit_and_follow_growing_data() {
    let target = Target::new(16);
    let data = sample_dataset(&target, 600, 17);
    let config = train_config(3);
    let mut by_fit = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let report = by_fit.fit(&data, &config).unwrap();
    let mut by_epoch = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let mut fitter = AdamFitter::new(&mut by_epoch, &data, &config).unwrap();
    let losses: Vec<f64> = (0..3)
        .map(|_| fitter.epoch(&mut by_epoch, &data).unwrap())
        .collect();
    assert_eq!(losses, report.loss_per_epoch);
    assert_eq!(by_epoch.parameters(), by_fit.parameters());
    assert_eq!(fitter.epochs_run(), 3);

    let mut grown = data.clone();
    for s in sample_dataset(&target, 100, 18).iter() {
        grown.push(s.observation, s.mean, s.precision).unwrap();
    }
    let l = fitter.epoch(&mut by_epoch, &grown).unwrap();
    assert!(l.is_finite());
    // A fitter refuses a model of another shape.
    let mut other = GaussianMlp::<4>::new(
        D,
        MlpConfig {
            hidden: vec![8],
            ..MlpConfig::default()
        },
    )
    .unwrap();
    assert!(matches!(
        fitter.epoch(&mut other, &data),
        Err(PolicyError::DimensionMismatch { .. })
    ));
}

/// The model can be shared by reference across threads (`Sync`), and each
/// thread's scratch gives the same answers.
#[test]
fn act_is_thread_safe() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<GaussianMlp<4>>();
    let target = Target::new(19);
    let data = sample_dataset(&target, 200, 20);
    let mut policy = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    policy.fit(&data, &train_config(2)).unwrap();
    let serial: Vec<_> = data
        .iter()
        .map(|s| policy.act(s.observation).unwrap())
        .collect();
    let policy = &policy;
    let data = &data;
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..2)
            .map(|_| {
                scope.spawn(move || {
                    data.iter()
                        .map(|s| policy.act(s.observation).unwrap())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            assert_eq!(h.join().unwrap(), serial);
        }
    });
}

/// The f32 and f64 passes compute the same minibatch gradient up to
/// rounding: Adam's first step is `−α·g/(|g| + ε)`, so one full-batch step
/// from the same weights moves (almost) every parameter identically.
#[test]
fn f32_and_f64_first_steps_agree() {
    let target = Target::new(21);
    let data = sample_dataset(&target, 256, 22);
    let start = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let step = |arithmetic| {
        let mut m = start.clone();
        let config = TrainConfig {
            arithmetic,
            batch_size: 256,
            epochs: 1,
            ..TrainConfig::default()
        };
        m.fit(&data, &config).unwrap();
        m.parameters()
            .iter()
            .zip(start.parameters())
            .map(|(a, b)| a - b)
            .collect::<Vec<f64>>()
    };
    let (d32, d64) = (step(Arithmetic::F32), step(Arithmetic::F64));
    let lr = TrainConfig::default().learning_rate;
    let moved = d64.iter().filter(|d| d.abs() > 0.5 * lr).count();
    assert!(moved > d64.len() / 2, "{moved} of {} moved", d64.len());
    let differ = d32
        .iter()
        .zip(&d64)
        .filter(|(a, b)| (*a - *b).abs() > 1e-3 * lr)
        .count();
    assert!(
        differ * 100 <= d64.len(),
        "{differ} of {} differ",
        d64.len()
    );
}

/// An observation dimension that is constant in the data gets scale 1 (it
/// is centred, not divided by ~0), and a control whose target never changes
/// gets output scale 1; training and off-data queries stay finite.
#[test]
fn constant_input_and_output_dimensions_are_handled() {
    let target = Target::new(23);
    let mut data = Dataset::<4>::new(D + 1).unwrap();
    for s in sample_dataset(&target, 500, 24).iter() {
        let mut o = s.observation.to_vec();
        o.push(0.25); // constant input
        let mut mu = s.mean;
        mu[3] = 441.7; // constant control
        data.push(&o, mu, s.precision).unwrap();
    }
    let mut policy = GaussianMlp::<4>::new(D + 1, MlpConfig::default()).unwrap();
    let report = policy.fit(&data, &train_config(10)).unwrap();
    assert!(report.final_loss < report.initial_loss);
    assert_eq!(policy.input_std()[D], 1.0);
    assert_eq!(policy.input_mean()[D], 0.25);
    assert_eq!(policy.output_std()[3], 1.0);
    let mut o = data.observation(0).unwrap().to_vec();
    o[D] = 5.0;
    let a = policy.act(&o).unwrap();
    assert!(a.mean.iter().all(|v| v.is_finite()));
}

/// `&P` and `Box<dyn Policy>` are policies too.
#[test]
fn references_and_boxes_are_policies() {
    let policy = GaussianMlp::<4>::new(D, MlpConfig::default()).unwrap();
    let o = [0.1; D];
    let direct = policy.act(&o).unwrap();
    let boxed: Box<dyn Policy<4>> = Box::new(policy.clone());
    assert_eq!(boxed.observation_dim(), D);
    assert_eq!(boxed.act(&o).unwrap(), direct);
    fn via<P: Policy<4>>(p: P, o: &[f64]) -> plato_policy::GaussianAction<4> {
        p.act(o).unwrap()
    }
    assert_eq!(via(&policy, &o), direct);
}
