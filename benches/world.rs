//! Criterion benches of plato-world: sensor readings and geometric queries
//! in a streamed forest and canyon, with the vehicle advanced to x ≈ 1000 m
//! (floating origin in use, ~1 km of generation behind it).
//!
//! Query poses are drawn once from a seeded ChaCha8 generator (collision-free
//! positions at 1–2 m height, x in [1000, 1015] m, within 8 m (forest) or
//! 1.5 m (canyon) of the centre line, yaw ±0.6 rad, roll and
//! pitch ±0.2 rad) and cycled through. Run with
//! `cargo bench -p plato --bench world`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{UnitQuaternion, Vector3};
use plato::world::prelude::*;
use plato::world::{
    Camera, CameraConfig, CanyonConfig, ForestConfig, Kinematics, Laser, LaserConfig,
    ObservationBuilder, Ray, Scene, Sensor, World,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SAMPLES: usize = 256;
const X: f64 = 1000.0;

/// Flies the scene from 0 to x = 1000 m in 0.5 m steps (streaming as in a
/// training flight).
fn fly_to_1km(scene: &mut dyn Scene) {
    let mut x = 0.0;
    while x <= X {
        scene.advance(&Vector3::new(x, 0.0, 1.5));
        x += 0.5;
    }
}

fn poses(scene: &dyn Scene, seed: u64, lateral: f64) -> Vec<(Vector3<f64>, UnitQuaternion<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(SAMPLES);
    while out.len() < SAMPLES {
        let x = X + rng.random_range(0.0..15.0);
        let y = scene.track_point(x).y + rng.random_range(-lateral..lateral);
        let p = Vector3::new(x, y, rng.random_range(1.0..2.0));
        if scene.signed_distance(&p, 0.23).distance > 0.05 {
            let q = UnitQuaternion::from_euler_angles(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                scene.track_point(x).heading + rng.random_range(-0.6..0.6),
            );
            out.push((p, q));
        }
    }
    out
}

fn bench_scene(c: &mut Criterion, name: &str, scene: &dyn Scene, seed: u64, lateral: f64) {
    let poses = poses(scene, seed, lateral);
    let laser = Laser::new(LaserConfig::default()).unwrap();
    let camera = Camera::new(CameraConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5e);
    let mut out = vec![0.0; 100];
    let mut i = 0;
    c.bench_function(&format!("{name}/laser_scan_30_beams"), |b| {
        b.iter(|| {
            let (p, q) = &poses[i % SAMPLES];
            i += 1;
            laser.sense(scene, p, q, &mut rng, &mut out[..30]).unwrap();
            black_box(out[15])
        })
    });
    c.bench_function(&format!("{name}/camera_frame_5x20"), |b| {
        b.iter(|| {
            let (p, q) = &poses[i % SAMPLES];
            i += 1;
            camera.sense(scene, p, q, &mut rng, &mut out).unwrap();
            black_box(out[57])
        })
    });
    c.bench_function(&format!("{name}/signed_distance"), |b| {
        b.iter(|| {
            let (p, _) = &poses[i % SAMPLES];
            i += 1;
            black_box(scene.signed_distance(black_box(p), 0.23))
        })
    });
    c.bench_function(&format!("{name}/collides"), |b| {
        b.iter(|| {
            let (p, _) = &poses[i % SAMPLES];
            i += 1;
            black_box(scene.collides(black_box(p), 0.23))
        })
    });
    c.bench_function(&format!("{name}/cast_ray_5m"), |b| {
        b.iter(|| {
            let (p, q) = &poses[i % SAMPLES];
            i += 1;
            black_box(scene.cast_ray(&Ray::new(*p, q * Vector3::x(), 5.0)))
        })
    });
    let obs = ObservationBuilder::new(laser.clone());
    let mut o = vec![0.0; obs.dim()];
    c.bench_function(&format!("{name}/observation_laser_40"), |b| {
        b.iter(|| {
            let (p, q) = &poses[i % SAMPLES];
            i += 1;
            let state = Kinematics {
                position: *p,
                orientation: *q,
                linear_velocity: Vector3::new(2.0, 0.1, 0.0),
                angular_velocity: Vector3::new(0.0, 0.1, 0.2),
            };
            obs.build(scene, &state, &[], &mut rng, &mut o).unwrap();
            black_box(o[20])
        })
    });
}

fn forest(c: &mut Criterion) {
    let mut f = World::new(ForestConfig {
        seed: 42,
        ..Default::default()
    })
    .unwrap();
    fly_to_1km(&mut f);
    println!(
        "forest window {:?}: {} trees",
        f.window(),
        f.obstacles().len()
    );
    bench_scene(c, "forest_1km", &f, 1, 8.0);
    // Window rebuild: alternate between two chunks.
    let mut flip = false;
    c.bench_function("forest_1km/advance_rebuild_window", |b| {
        b.iter(|| {
            flip = !flip;
            let x = if flip { X } else { X + 10.0 };
            f.advance(&Vector3::new(x, 0.0, 1.5));
            black_box(f.obstacles().len())
        })
    });
}

fn canyon(c: &mut Criterion) {
    let mut k = World::new(CanyonConfig {
        seed: 42,
        ..Default::default()
    })
    .unwrap();
    fly_to_1km(&mut k);
    println!(
        "canyon window {:?}: {} wall boxes",
        k.window(),
        k.obstacles().len()
    );
    bench_scene(c, "canyon_1km", &k, 2, 1.5);
    let mut flip = false;
    c.bench_function("canyon_1km/advance_rebuild_window", |b| {
        b.iter(|| {
            flip = !flip;
            let x = if flip { X } else { X + 10.0 };
            k.advance(&Vector3::new(x, 0.0, 1.5));
            black_box(k.obstacles().len())
        })
    });
}

criterion_group!(benches, forest, canyon);
criterion_main!(benches);
