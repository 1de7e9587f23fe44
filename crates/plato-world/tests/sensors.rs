//! Sensors and observations.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use plato_world::prelude::*;
use plato_world::{
    AnySensor, Camera, CameraConfig, ForestConfig, Kinematics, Laser, LaserConfig,
    ObservationBuilder, ProprioceptiveNoise, Ray, SensorConfig, StreamingConfig, World, WorldError,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn forest() -> World {
    let mut f = World::new(ForestConfig {
        seed: 31,
        ..Default::default()
    })
    .unwrap();
    f.advance(&Vector3::new(20.0, 0.0, 1.5));
    f
}

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(99)
}

fn pose() -> (Vector3<f64>, UnitQuaternion<f64>) {
    let f = forest();
    let p = f.free_position(20.0, 1.5, 0.5).unwrap();
    (p, UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3))
}

#[test]
fn dimensions() {
    let laser = Laser::new(LaserConfig::default()).unwrap();
    let camera = Camera::new(CameraConfig::default()).unwrap();
    assert_eq!(laser.dim(), 30);
    assert_eq!(camera.dim(), 100);
    assert_eq!(ObservationBuilder::new(laser.clone()).dim(), 40);
    assert_eq!(ObservationBuilder::new(camera.clone()).dim(), 110);
    assert_eq!(ObservationBuilder::new(laser).with_command(3).dim(), 43);
    assert_eq!(ObservationBuilder::new(camera).with_command(3).dim(), 113);
    let any = SensorConfig::Laser(LaserConfig::default()).build().unwrap();
    assert!(matches!(any, AnySensor::Laser(_)));
    let boxed: Box<dyn Sensor> = Box::new(any);
    assert_eq!(ObservationBuilder::new(boxed).dim(), 40);
}

#[test]
fn laser_reads_ray_casts_along_the_documented_fan() {
    let f = forest();
    let (p, q) = pose();
    let laser = Laser::new(LaserConfig::default()).unwrap();
    let mut out = vec![0.0; 30];
    laser.sense(&f, &p, &q, &mut rng(), &mut out).unwrap();
    let mut hits = 0;
    for (i, &r) in out.iter().enumerate() {
        // Beam 0 looks right (-90°), beam 29 left (+90°).
        let az = -std::f64::consts::FRAC_PI_2 + i as f64 * std::f64::consts::PI / 29.0;
        let d = q * Vector3::new(az.cos(), az.sin(), 0.0);
        let expected = f.cast_ray(&Ray::new(p, d, 5.0)).map_or(5.0, |h| h.distance);
        assert_eq!(r, expected, "beam {i}");
        hits += (r < 5.0) as usize;
    }
    assert!(hits > 0, "no beam hit anything");
}

#[test]
fn laser_without_hits_reads_max_range_and_noise_is_clamped() {
    let f = forest();
    // Above the 10 m trunks: horizontal beams hit nothing.
    let p = Vector3::new(30.0, 0.0, 10.5);
    let laser = Laser::new(LaserConfig::default()).unwrap();
    let mut out = vec![0.0; 30];
    laser
        .sense(&f, &p, &UnitQuaternion::identity(), &mut rng(), &mut out)
        .unwrap();
    assert!(out.iter().all(|&r| r == 5.0));
    let noisy = Laser::new(LaserConfig {
        noise_sigma: 1.0,
        ..Default::default()
    })
    .unwrap();
    let (p, q) = pose();
    let mut a = vec![0.0; 30];
    let mut b = vec![0.0; 30];
    noisy.sense(&f, &p, &q, &mut rng(), &mut a).unwrap();
    noisy.sense(&f, &p, &q, &mut rng(), &mut b).unwrap();
    assert_eq!(a, b, "same rng seed, same noise");
    assert!(a.iter().all(|&r| (0.0..=5.0).contains(&r)));
    laser.sense(&f, &p, &q, &mut rng(), &mut b).unwrap();
    assert!(a.iter().zip(&b).any(|(x, y)| x != y), "noise had no effect");
}

#[test]
fn camera_pixels_follow_the_documented_layout_and_shading() {
    let f = forest();
    let (p, q) = pose();
    let cfg = CameraConfig {
        noise_sigma: 0.0,
        ..Default::default()
    };
    let cam = Camera::new(cfg).unwrap();
    let mut out = vec![0.0; 100];
    cam.sense(&f, &p, &q, &mut rng(), &mut out).unwrap();
    let light = Vector3::from(cfg.light_direction).normalize();
    let fog_norm = 1.0 - (-cfg.range / cfg.fog_distance).exp();
    for r in 0..5 {
        for c in 0..20 {
            let el = cfg.vertical_fov / 2.0 - (r as f64 + 0.5) * cfg.vertical_fov / 5.0;
            let az = cfg.horizontal_fov / 2.0 - (c as f64 + 0.5) * cfg.horizontal_fov / 20.0;
            let d = q * Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let expected = match f.cast_ray(&Ray::new(p, d, cfg.range)) {
                None => cfg.sky,
                Some(h) => {
                    let hit_point = p + d * h.distance;
                    let albedo = if hit_point.z.abs() < 1e-9 {
                        cfg.ground_albedo
                    } else {
                        cfg.obstacle_albedo
                    };
                    let lambert = cfg.ambient + (1.0 - cfg.ambient) * h.normal.dot(&light).max(0.0);
                    let fog = (1.0 - (-h.distance / cfg.fog_distance).exp()) / fog_norm;
                    albedo * lambert * (1.0 - fog) + cfg.sky * fog
                }
            };
            let v = out[r * 20 + c];
            assert!(
                (v - expected).abs() < 1e-12,
                "pixel ({r}, {c}): {v} vs {expected}"
            );
            assert!((0.0..=1.0).contains(&v));
        }
    }
}

#[test]
fn camera_sees_sky_above_and_ground_below() {
    // In the start corridor looking back (-x), where nothing stands; the
    // 20 m camera looking back needs a window reaching 20 m behind.
    let mut f = World::new(ForestConfig {
        seed: 31,
        streaming: StreamingConfig {
            behind: 20.0,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    let p = Vector3::new(1.0, 0.0, 1.5);
    f.advance(&p);
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::PI);
    let cam = Camera::new(CameraConfig {
        noise_sigma: 0.0,
        ..Default::default()
    })
    .unwrap();
    let mut out = vec![0.0; 100];
    cam.sense(&f, &p, &q, &mut rng(), &mut out).unwrap();
    // Row 0 (top, +10° elevation) is sky; row 4 (bottom, -10°) ground, darker.
    assert!(out[..20].iter().all(|&v| v == 0.9));
    assert!(out[80..].iter().all(|&v| v < 0.9 && v > 0.0));
    let noisy = Camera::new(CameraConfig::default()).unwrap();
    let mut n = vec![0.0; 100];
    noisy.sense(&f, &p, &q, &mut rng(), &mut n).unwrap();
    let spread = n
        .iter()
        .zip(&out)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / 100.0;
    assert!(
        spread.sqrt() > 0.003 && spread.sqrt() < 0.03,
        "noise rms {}",
        spread.sqrt()
    );
}

#[test]
fn observation_layout_and_frames() {
    let f = forest();
    let (p, _) = pose();
    let laser = Laser::new(LaserConfig::default()).unwrap();
    let obs = ObservationBuilder::new(laser.clone()).with_command(3);
    // Yaw +90°: world +y is body +x. Given with w < 0 to test the sign.
    let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let neg = UnitQuaternion::new_unchecked(-yaw.into_inner());
    assert!(neg.w < 0.0);
    let state = Kinematics {
        position: p,
        orientation: neg,
        linear_velocity: Vector3::new(0.0, 2.0, 0.5),
        angular_velocity: Vector3::new(0.1, 0.2, 0.3),
    };
    let mut out = vec![0.0; obs.dim()];
    obs.build(&f, &state, &[2.0, 0.0, 0.0], &mut rng(), &mut out)
        .unwrap();
    let qi = yaw.quaternion();
    let expected_q = [qi.w, qi.i, qi.j, qi.k];
    for i in 0..4 {
        assert!((out[i] - expected_q[i]).abs() < 1e-12, "q[{i}]");
    }
    assert!(out[0] >= 0.0);
    let vb = [out[4], out[5], out[6]];
    assert!((vb[0] - 2.0).abs() < 1e-12 && vb[1].abs() < 1e-12 && (vb[2] - 0.5).abs() < 1e-12);
    assert_eq!(&out[7..10], &[0.1, 0.2, 0.3]);
    let mut ranges = vec![0.0; 30];
    laser.sense(&f, &p, &neg, &mut rng(), &mut ranges).unwrap();
    assert_eq!(&out[10..40], ranges.as_slice());
    assert_eq!(&out[40..], &[2.0, 0.0, 0.0]);
    // Wrong lengths are errors, not panics.
    let mut short = vec![0.0; 10];
    assert!(matches!(
        obs.build(&f, &state, &[2.0, 0.0, 0.0], &mut rng(), &mut short),
        Err(WorldError::LengthMismatch {
            what: "observation",
            got: 10,
            expected: 43
        })
    ));
    assert!(matches!(
        obs.build(&f, &state, &[], &mut rng(), &mut out),
        Err(WorldError::LengthMismatch {
            what: "command",
            ..
        })
    ));
    // Noise configuration is validated.
    let bad = ProprioceptiveNoise {
        linear_velocity: -1.0,
        ..Default::default()
    };
    assert!(
        ObservationBuilder::new(laser.clone())
            .with_noise(bad)
            .is_err()
    );
    let noisy = ObservationBuilder::new(laser)
        .with_noise(ProprioceptiveNoise {
            orientation: 0.01,
            linear_velocity: 0.1,
            angular_velocity: 0.1,
        })
        .unwrap();
    let mut a = vec![0.0; 40];
    noisy.build(&f, &state, &[], &mut rng(), &mut a).unwrap();
    assert!((a[4] - 2.0).abs() > 0.0 && (a[4] - 2.0).abs() < 1.0);
    let _ = Quaternion::<f64>::identity();
}

#[test]
fn scene_is_object_safe() {
    let f = forest();
    let scene: &dyn Scene = &f;
    let laser = Laser::new(LaserConfig::default()).unwrap();
    let sensor: &dyn Sensor = &laser;
    let mut out = vec![0.0; sensor.dim()];
    sensor
        .sense(
            scene,
            &pose().0,
            &UnitQuaternion::identity(),
            &mut rng(),
            &mut out,
        )
        .unwrap();
    assert!(out.iter().all(|&r| r > 0.0 && r <= 5.0));
}
