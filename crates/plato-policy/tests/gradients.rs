//! Backpropagation against central finite differences: the parameter
//! gradient of the loss, and the Jacobian of the mean w.r.t. the observation.

use nalgebra::DMatrix;
use plato_policy::{Dataset, GaussianMlp, MlpConfig, Policy};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::strategies::{architecture, close, dataset, min_abs_preactivation, reference_forward};

/// Relative tolerance of the gradient checks.
const REL: f64 = 1e-5;

/// Adds noise of size 0.3 to every parameter (so biases are non-zero).
fn perturb<const NU: usize>(model: &mut GaussianMlp<NU>, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let p: Vec<f64> = model
        .parameters()
        .iter()
        .map(|v| v + rng.random_range(-0.3..0.3))
        .collect();
    model.set_parameters(&p).unwrap();
}

/// Checks `loss_and_gradient` against central differences on every
/// parameter (or the first `max_params`), returning a description of the
/// first mismatch.
fn check_parameter_gradient<const NU: usize>(
    model: &GaussianMlp<NU>,
    data: &Dataset<NU>,
    indices: &[usize],
    stride: usize,
) -> Result<(), String> {
    let n = model.parameter_count();
    let mut grad = vec![0.0; n];
    let loss = model.loss_and_gradient(data, indices, &mut grad).unwrap();
    let mut scratch = vec![0.0; n];
    let mut m = model.clone();
    let theta = model.parameters().to_vec();
    for i in (0..n).step_by(stride.max(1)) {
        let h = 1e-6 * theta[i].abs().max(1.0);
        let mut t = theta.clone();
        t[i] = theta[i] + h;
        m.set_parameters(&t).unwrap();
        let lp = m.loss_and_gradient(data, indices, &mut scratch).unwrap();
        t[i] = theta[i] - h;
        m.set_parameters(&t).unwrap();
        let lm = m.loss_and_gradient(data, indices, &mut scratch).unwrap();
        let fd = (lp - lm) / (2.0 * h);
        if !close(grad[i], fd, REL, 1e-7 * (1.0 + loss)) {
            return Err(format!(
                "parameter {i}: backprop {} vs finite difference {fd} (loss {loss})",
                grad[i]
            ));
        }
    }
    Ok(())
}

fn check_jacobian<const NU: usize>(model: &GaussianMlp<NU>, o: &[f64]) -> Result<(), String> {
    let d = o.len();
    let mut jac = DMatrix::<f64>::zeros(NU, d);
    let action = model.mean_jacobian(o, &mut jac).unwrap();
    let plain = model.act(o).unwrap();
    if action != plain {
        return Err("mean_jacobian's action differs from act".into());
    }
    for j in 0..d {
        let h = 1e-5 * o[j].abs().max(1.0);
        let mut op = o.to_vec();
        op[j] += h;
        let mut om = o.to_vec();
        om[j] -= h;
        let fd = (model.act(&op).unwrap().mean - model.act(&om).unwrap().mean) / (2.0 * h);
        for k in 0..NU {
            if !close(jac[(k, j)], fd[k], REL, 1e-6) {
                return Err(format!(
                    "d mean[{k}] / d o[{j}]: backprop {} vs finite difference {}",
                    jac[(k, j)],
                    fd[k]
                ));
            }
        }
    }
    Ok(())
}

/// A normalised random model and its data, rejecting cases within 1e-3 of
/// a ReLU kink (finite differences are meaningless there).
fn setup<const NU: usize>(
    d: usize,
    config: MlpConfig,
    data: &Dataset<NU>,
    noise_seed: u64,
) -> Option<GaussianMlp<NU>> {
    let mut model = GaussianMlp::<NU>::new(d, config).unwrap();
    model.fit_normalisation(data).unwrap();
    perturb(&mut model, noise_seed);
    (min_abs_preactivation(&model, data) > 1e-3).then_some(model)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// NU = 3: an output layer narrower than faer's SIMD register blocks.
    #[test]
    fn parameter_gradient_matches_finite_differences_nu3(
        (d, config) in architecture(),
        noise_seed in any::<u64>(),
        data_seed in any::<u64>(),
        n in 1usize..9,
    ) {
        let data = build_dataset::<3>(d, n, data_seed);
        let model = setup::<3>(d, config, &data, noise_seed);
        prop_assume!(model.is_some());
        let model = model.unwrap();
        // All samples, then a subset with a repeated index.
        let all: Vec<usize> = (0..data.len()).collect();
        prop_assert_eq!(check_parameter_gradient(&model, &data, &all, 1), Ok(()));
        let some = vec![0, data.len() - 1, 0];
        prop_assert_eq!(check_parameter_gradient(&model, &data, &some, 1), Ok(()));
    }

    /// NU = 7: an output layer wider than an f64 AVX2 register (4 lanes).
    #[test]
    fn parameter_gradient_matches_finite_differences_nu7(
        (d, config, data) in architecture()
            .prop_flat_map(|(d, config)| (Just(d), Just(config), dataset::<7>(d, 8))),
        noise_seed in any::<u64>(),
    ) {
        let model = setup::<7>(d, config, &data, noise_seed);
        prop_assume!(model.is_some());
        let model = model.unwrap();
        let all: Vec<usize> = (0..data.len()).collect();
        prop_assert_eq!(check_parameter_gradient(&model, &data, &all, 1), Ok(()));
    }

    /// The Jacobian of the mean w.r.t. the (raw, unwhitened) observation.
    #[test]
    fn mean_jacobian_matches_finite_differences(
        (d, config) in architecture(),
        noise_seed in any::<u64>(),
        data_seed in any::<u64>(),
    ) {
        let data = build_dataset::<4>(d, 6, data_seed);
        let model = setup::<4>(d, config, &data, noise_seed);
        prop_assume!(model.is_some());
        let model = model.unwrap();
        for s in data.iter() {
            prop_assert_eq!(check_jacobian(&model, s.observation), Ok(()));
        }
    }

    /// `act` agrees with an independent reference forward pass.
    #[test]
    fn act_matches_reference_forward(
        (d, config) in architecture(),
        noise_seed in any::<u64>(),
        data_seed in any::<u64>(),
    ) {
        let data = build_dataset::<4>(d, 6, data_seed);
        let mut model = GaussianMlp::<4>::new(d, config).unwrap();
        model.fit_normalisation(&data).unwrap();
        perturb(&mut model, noise_seed);
        for s in data.iter() {
            let a = model.act(s.observation).unwrap().mean;
            let (r, _) = reference_forward(&model, s.observation);
            for k in 0..4 {
                prop_assert!(close(a[k], r[k], 1e-12, 1e-12), "{} vs {}", a[k], r[k]);
            }
        }
    }
}

/// A seeded dataset (observations in [-2, 2], means ~440 rad/s, SPD precisions).
fn build_dataset<const NU: usize>(d: usize, n: usize, seed: u64) -> Dataset<NU> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Dataset::<NU>::new(d).unwrap();
    for _ in 0..n {
        let o: Vec<f64> = (0..d).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mu =
            nalgebra::SVector::<f64, NU>::from_fn(|_, _| 440.0 + rng.random_range(-20.0..20.0));
        let a = nalgebra::SMatrix::<f64, NU, NU>::from_fn(|_, _| rng.random_range(-0.1..0.1));
        let p = a * a.transpose() + nalgebra::SMatrix::<f64, NU, NU>::identity() * 1e-3;
        data.push(&o, mu, p).unwrap();
    }
    data
}

/// The paper's laser network (40 → 40 → 40 → 4, ReLU) with batches larger
/// than the evaluation chunk, checked on every 7th parameter. (Its products
/// are above faer's 16³ small-product threshold, so they take the packed
/// SIMD kernels; the random architectures above stay below it.)
#[test]
fn laser_network_gradient_matches_finite_differences() {
    let data = build_dataset::<4>(40, 300, 11);
    let mut model = GaussianMlp::<4>::new(40, MlpConfig::default()).unwrap();
    model.fit_normalisation(&data).unwrap();
    // The first noise seed that keeps every pre-activation 1e-5 clear of the
    // ReLU kink (most are).
    let base = model.clone();
    let clear = (0..50u64).find(|&seed| {
        model = base.clone();
        perturb(&mut model, seed);
        min_abs_preactivation(&model, &data) > 1e-5
    });
    assert!(clear.is_some());
    let all: Vec<usize> = (0..data.len()).collect();
    assert_eq!(check_parameter_gradient(&model, &data, &all, 7), Ok(()));
    for s in data.iter().take(3) {
        assert_eq!(check_jacobian(&model, s.observation), Ok(()));
    }
}
