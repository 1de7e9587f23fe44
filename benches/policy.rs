//! Criterion benches of plato-policy: single-observation inference, the
//! batched inference of 20 observations (an evaluation step), the
//! policy Jacobian, one training epoch on 10,000 samples and a refit of the
//! paper presets (40,000 samples, 4,000 Adam steps), for the
//! laser network (40 → 40 → 40 → 4) and the camera network (110 → 40 → 40 → 4).
//! Training epochs are measured with the default f32 passes and with all-f64
//! arithmetic. A wider laser network (40 → 256 → 256 → 4, `laser_256`) is
//! measured for the training epoch only, where the minibatch matrix products
//! dominate. All data are seeded.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group};
use nalgebra::{DMatrix, SMatrix, SVector};
use plato::policy::{
    AdamFitter, Arithmetic, Dataset, GaussianAction, GaussianMlp, MlpConfig, Policy, PolicyError,
    TrainConfig,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const NU: usize = 4;

/// A synthetic dataset: smooth targets around the hover speed (rad/s) and
/// random SPD precisions.
fn dataset(obs_dim: usize, n: usize, seed: u64) -> Dataset<NU> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Dataset::<NU>::with_capacity(obs_dim, n).expect("valid dims");
    let mut o = vec![0.0_f64; obs_dim];
    for _ in 0..n {
        for v in o.iter_mut() {
            *v = rng.random_range(-1.0..1.0);
        }
        let mu = SVector::<f64, NU>::from_fn(|k, _| 441.7 + 20.0 * (o[k] + 0.5 * o[k + 4]).sin());
        let a = SMatrix::<f64, NU, NU>::from_fn(|_, _| rng.random_range(-0.1..0.1));
        let p = a * a.transpose() + SMatrix::<f64, NU, NU>::identity() * 0.01;
        data.push(&o, mu, p).expect("valid sample");
    }
    data
}

/// A network of shape `mlp` on `obs_dim` inputs, warmed up by one epoch on
/// its seeded dataset of `samples` samples, and that dataset.
fn warmed(
    obs_dim: usize,
    mlp: MlpConfig,
    samples: usize,
    seed: u64,
) -> (GaussianMlp<NU>, Dataset<NU>) {
    let data = dataset(obs_dim, samples, seed);
    let mut model = GaussianMlp::<NU>::new(obs_dim, mlp).expect("valid net");
    let warm = TrainConfig {
        epochs: 1,
        ..TrainConfig::default()
    };
    model.fit(&data, &warm).expect("fit");
    (model, data)
}

fn bench_net(c: &mut Criterion, name: &str, obs_dim: usize) {
    let (model, data) = warmed(obs_dim, MlpConfig::default(), 10_000, 7);
    let obs: Vec<f64> = data.observation(17).expect("sample").to_vec();

    c.bench_function(&format!("{name}/act"), |b| {
        b.iter(|| black_box(model.act(black_box(&obs)).expect("act")))
    });
    // The 20 observations of an evaluation step: one batched call and 20
    // single calls (the same results, bit for bit).
    let batch: Vec<f64> = (0..20)
        .flat_map(|i| data.observation(i).expect("sample").to_vec())
        .collect();
    let mut actions: Vec<Result<GaussianAction<NU>, PolicyError>> =
        (0..20).map(|_| Err(PolicyError::EmptyDataset)).collect();
    c.bench_function(&format!("{name}/act_batch_20"), |b| {
        b.iter(|| {
            model
                .act_batch(black_box(&batch), &mut actions)
                .expect("batch");
            black_box(&actions);
        })
    });
    c.bench_function(&format!("{name}/act_20_single"), |b| {
        b.iter(|| {
            for o in batch.chunks_exact(obs_dim) {
                black_box(model.act(black_box(o)).expect("act"));
            }
        })
    });
    let mut jac = DMatrix::<f64>::zeros(NU, obs_dim);
    c.bench_function(&format!("{name}/mean_jacobian"), |b| {
        b.iter(|| black_box(model.mean_jacobian(black_box(&obs), &mut jac).expect("jac")))
    });

    let mut group = c.benchmark_group(name);
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(6));
    bench_epochs(&mut group, &model, &data);
    let one = TrainConfig {
        epochs: 1,
        ..TrainConfig::default()
    };
    group.bench_function("fit_1_epoch_10k_f32", |b| {
        b.iter(|| {
            let mut m = model.clone();
            black_box(m.fit(&data, &one).expect("fit"))
        })
    });
    group.bench_function("loss_10k", |b| {
        b.iter(|| black_box(model.loss(&data).expect("loss")))
    });
    group.finish();
}

/// The wide laser network 40 → 256 → 256 → 4, warmed up by one epoch, and
/// its 10,000-sample dataset.
fn wide_model() -> (GaussianMlp<NU>, Dataset<NU>) {
    let mlp = MlpConfig {
        hidden: vec![256, 256],
        ..MlpConfig::default()
    };
    warmed(40, mlp, 10_000, 7)
}

/// `epoch_10k_batch64_{f32,f64}`: one training epoch of `model` on `data`
/// in each training arithmetic, in `group`.
fn bench_epochs(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    model: &GaussianMlp<NU>,
    data: &Dataset<NU>,
) {
    for (label, arithmetic) in [("f32", Arithmetic::F32), ("f64", Arithmetic::F64)] {
        let config = TrainConfig {
            arithmetic,
            ..TrainConfig::default()
        };
        let mut train_model = model.clone();
        let mut fitter = AdamFitter::new(&mut train_model, data, &config).expect("fitter");
        group.bench_function(format!("epoch_10k_batch64_{label}"), |b| {
            b.iter(|| black_box(fitter.epoch(&mut train_model, data).expect("epoch")))
        });
    }
}

/// One training epoch (10,000 samples, batch 64) of a wide laser network,
/// 40 → 256 → 256 → 4, in both arithmetics.
fn bench_wide_epoch(c: &mut Criterion) {
    let (model, data) = wide_model();
    let mut group = c.benchmark_group("laser_256");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(10));
    bench_epochs(&mut group, &model, &data);
    group.finish();
}

/// A refit as in the paper presets at their last iteration: 40,000 samples,
/// a budget of 4,000 Adam steps (7 whole epochs of 625 minibatches of 64),
/// warm-started from a fitted network, default f32 passes.
fn bench_refit(c: &mut Criterion, name: &str, obs_dim: usize) {
    let (model, data) = warmed(obs_dim, MlpConfig::default(), 40_000, 11);
    let refit = TrainConfig {
        step_budget: 4000,
        ..TrainConfig::default()
    };
    let mut group = c.benchmark_group(name);
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("refit_40k_budget4000_f32", |b| {
        b.iter(|| {
            let mut m = model.clone();
            black_box(m.fit(&data, &refit).expect("fit"))
        })
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_net(c, "laser_40", 40);
    bench_net(c, "camera_110", 110);
    bench_wide_epoch(c);
    bench_refit(c, "laser_40", 40);
    bench_refit(c, "camera_110", 110);
}

/// The minimum over `reps` runs of the mean wall time (s) of `inner` calls of `f`.
fn best(reps: usize, inner: usize, f: &mut dyn FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..inner {
                f();
            }
            t.elapsed().as_secs_f64() / inner as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// Best-of-N wall times (the minimum over repeated runs), printed when the
/// environment variable `POLICY_BEST_OF` is set. On a shared, loaded machine
/// the minimum is a more faithful estimate of the one-core cost than
/// criterion's mean or median, which include preemption by other processes.
fn best_of_report() {
    for (name, obs_dim) in [("laser_40", 40), ("camera_110", 110)] {
        let (model, data) = warmed(obs_dim, MlpConfig::default(), 10_000, 7);
        let obs: Vec<f64> = data.observation(17).expect("sample").to_vec();
        let act = best(2000, 100, &mut || {
            black_box(model.act(black_box(&obs)).expect("act"));
        });
        let mut jac = DMatrix::<f64>::zeros(NU, obs_dim);
        let jacobian = best(1000, 20, &mut || {
            black_box(model.mean_jacobian(black_box(&obs), &mut jac).expect("jac"));
        });
        println!("best-of {name}/act: {:.3} µs", act * 1e6);
        println!("best-of {name}/mean_jacobian: {:.3} µs", jacobian * 1e6);
        best_epochs(name, &model, &data, 150);
    }
    let (model, data) = wide_model();
    best_epochs("laser_256", &model, &data, 20);
}

/// Prints the best-of-`reps` epoch time of `model` on `data` in both
/// training arithmetics.
fn best_epochs(name: &str, model: &GaussianMlp<NU>, data: &Dataset<NU>, reps: usize) {
    for (label, arithmetic) in [("f32", Arithmetic::F32), ("f64", Arithmetic::F64)] {
        let config = TrainConfig {
            arithmetic,
            ..TrainConfig::default()
        };
        let mut m = model.clone();
        let mut fitter = AdamFitter::new(&mut m, data, &config).expect("fitter");
        let epoch = best(reps, 1, &mut || {
            black_box(fitter.epoch(&mut m, data).expect("epoch"));
        });
        println!(
            "best-of {name}/epoch_10k_batch64_{label}: {:.3} ms",
            epoch * 1e3
        );
    }
}

criterion_group!(policy, benches);

fn main() {
    policy();
    Criterion::default().configure_from_args().final_summary();
    if std::env::var_os("POLICY_BEST_OF").is_some() {
        best_of_report();
    }
}
