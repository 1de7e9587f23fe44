//! Criterion benches of plato-dynamics: one control period of each model,
//! with and without its tangent-space Jacobians.
//!
//! Inputs are drawn once from a seeded ChaCha8 generator (the quadrotor's
//! flight envelope: any attitude, |v| ≤ 8 m/s, |ω| ≤ 6 rad/s, motors in
//! [50, 838] rad/s) and cycled through, so branch predictors and caches see
//! varied data. Run with `cargo bench -p plato --bench dynamics`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Quaternion, SMatrix, UnitQuaternion, Vector1, Vector2, Vector3, Vector4};
use plato::dynamics::check::{DEFAULT_EPS, finite_difference_jacobians};
use plato::dynamics::quadrotor::{Control, State, state_from_parts};
use plato::dynamics::{CartPole, CartPoleParams, Dynamics, Pendulum, PendulumParams, Quadrotor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SAMPLES: usize = 256;

fn ball(rng: &mut ChaCha8Rng, r: f64) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm() <= 1.0 {
            return v * r;
        }
    }
}

fn quad_inputs() -> Vec<(State, Control)> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x00d1_7a11);
    (0..SAMPLES)
        .map(|_| {
            let q = UnitQuaternion::from_quaternion(Quaternion::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ));
            let x = state_from_parts(
                &ball(&mut rng, 10.0),
                &q,
                &ball(&mut rng, 8.0),
                &ball(&mut rng, 6.0),
            );
            let u = Control::from_fn(|_, _| rng.random_range(50.0..838.0));
            (x, u)
        })
        .collect()
}

fn pendulum_inputs() -> Vec<(Vector2<f64>, Vector1<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x9e4d);
    (0..SAMPLES)
        .map(|_| {
            (
                Vector2::new(rng.random_range(-6.3..6.3), rng.random_range(-10.0..10.0)),
                Vector1::new(rng.random_range(-3.0..3.0)),
            )
        })
        .collect()
}

fn quadrotor(c: &mut Criterion) {
    let quad = Quadrotor::hummingbird();
    let inputs = quad_inputs();
    let mut g = c.benchmark_group("quadrotor");
    let mut i = 0;
    g.bench_function("step", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            black_box(quad.step(black_box(x), black_box(u)))
        })
    });
    let mut fx = SMatrix::<f64, 12, 12>::zeros();
    let mut fu = SMatrix::<f64, 12, 4>::zeros();
    g.bench_function("step_with_jacobians", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            let y = quad.step_with_jacobians(black_box(x), black_box(u), &mut fx, &mut fu);
            black_box((&y, &fx, &fu));
        })
    });
    g.bench_function("finite_difference_jacobians", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            black_box(finite_difference_jacobians(
                &quad,
                black_box(x),
                black_box(u),
                DEFAULT_EPS,
            ))
        })
    });
    g.finish();
}

fn pendulum(c: &mut Criterion) {
    let pendulum = Pendulum::new(PendulumParams::default()).unwrap_or_else(|e| panic!("{e}"));
    let inputs = pendulum_inputs();
    let mut g = c.benchmark_group("pendulum");
    let mut i = 0;
    g.bench_function("step", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            black_box(pendulum.step(black_box(x), black_box(u)))
        })
    });
    let mut fx = SMatrix::<f64, 2, 2>::zeros();
    let mut fu = SMatrix::<f64, 2, 1>::zeros();
    g.bench_function("step_with_jacobians", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            let y = pendulum.step_with_jacobians(black_box(x), black_box(u), &mut fx, &mut fu);
            black_box((&y, &fx, &fu));
        })
    });
    g.finish();
}

fn cartpole(c: &mut Criterion) {
    let cp = CartPole::new(CartPoleParams::default()).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(0xca27);
    let inputs: Vec<(Vector4<f64>, Vector1<f64>)> = (0..SAMPLES)
        .map(|_| {
            (
                Vector4::from_fn(|_, _| rng.random_range(-3.0..3.0)),
                Vector1::new(rng.random_range(-10.0..10.0)),
            )
        })
        .collect();
    let mut g = c.benchmark_group("cartpole");
    let mut i = 0;
    g.bench_function("step", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            black_box(cp.step(black_box(x), black_box(u)))
        })
    });
    let mut fx = SMatrix::<f64, 4, 4>::zeros();
    let mut fu = SMatrix::<f64, 4, 1>::zeros();
    g.bench_function("step_with_jacobians", |b| {
        b.iter(|| {
            let (x, u) = &inputs[i % SAMPLES];
            i += 1;
            let y = cp.step_with_jacobians(black_box(x), black_box(u), &mut fx, &mut fu);
            black_box((&y, &fx, &fu));
        })
    });
    g.finish();
}

criterion_group!(benches, quadrotor, pendulum, cartpole);
criterion_main!(benches);
