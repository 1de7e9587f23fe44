//! Sensors and the streamed window: a reading is complete, or it is an
//! error naming the range field and the range allowed from that pose. It is
//! never a reading with the obstacles beyond the window silently missing.

use std::f64::consts::{PI, TAU};

use nalgebra::{UnitQuaternion, Vector2, Vector3};
use plato_world::prelude::*;
use plato_world::{
    Camera, CameraConfig, CanyonConfig, Coverage, ForestConfig, Kinematics, Laser, LaserConfig,
    ObservationBuilder, ObstacleIndex, Proprioception, Ray, RayHit, SignedDistance,
    StreamingConfig, SwitchingConfig, World, WorldError,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A noise-free 360° laser of `range` m (721 beams 0.5° apart; the first
/// and the last both look straight back).
fn laser_360(range: f64) -> Laser {
    Laser::new(LaserConfig {
        beams: 721,
        field_of_view: TAU,
        range,
        noise_sigma: 0.0,
    })
    .unwrap()
}

fn worlds(seed: u64, streaming: StreamingConfig) -> Vec<(&'static str, Box<dyn Scene>)> {
    vec![
        (
            "forest",
            Box::new(
                World::new(ForestConfig {
                    seed,
                    streaming,
                    ..Default::default()
                })
                .unwrap(),
            ),
        ),
        (
            "canyon",
            Box::new(
                World::new(CanyonConfig {
                    seed,
                    streaming,
                    ..Default::default()
                })
                .unwrap(),
            ),
        ),
        (
            "switching",
            Box::new(
                World::new(SwitchingConfig {
                    seed,
                    streaming,
                    ..Default::default()
                })
                .unwrap(),
            ),
        ),
    ]
}

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(17)
}

/// Every obstacle within `reach` m (in x) of `p`, regenerated from the seed
/// into a static index (which covers all of space).
fn everything_near(scene: &dyn Scene, p: &Vector3<f64>, reach: f64) -> ObstacleIndex {
    ObstacleIndex::new(
        scene.obstacles_in(p.x - reach, p.x + reach),
        Vector2::new(p.x, p.y),
    )
}

/// The documented guarantee: with `behind` and `ahead` at least the range
/// (`StreamingConfig::check_sensor_range`) and the world advanced to the
/// sensor, a 360° laser reads exactly what it reads in the complete world,
/// in every orientation, in all three worlds (chunk edges and switching
/// transitions included).
#[test]
fn a_360_laser_within_the_window_sees_every_obstacle() {
    let streaming = StreamingConfig::default();
    // The longest range the default window guarantees: `behind`, 10 m.
    let laser = laser_360(streaming.behind);
    streaming.check_sensor_range(laser.max_range()).unwrap();
    let mut rng = rng();
    for (name, mut scene) in worlds(5, streaming) {
        let mut far_behind = 0;
        for k in 0..70 {
            let x = 3.0 + 4.3 * k as f64;
            let y = scene.track_point(x).y + rng.random_range(-1.0..1.0);
            let p = Vector3::new(x, y, rng.random_range(0.5..3.0));
            scene.advance(&p);
            let q = UnitQuaternion::from_euler_angles(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-PI..PI),
            );
            let mut streamed = vec![0.0; laser.dim()];
            laser
                .sense(scene.as_ref(), &p, &q, &mut rng, &mut streamed)
                .unwrap_or_else(|e| panic!("{name} at {p:?}: {e}"));
            let all = everything_near(scene.as_ref(), &p, 11.0);
            let mut complete = vec![0.0; laser.dim()];
            laser.sense(&all, &p, &q, &mut rng, &mut complete).unwrap();
            assert_eq!(streamed, complete, "{name} at {p:?}");
            // Hits more than 6 m behind the vehicle: the back of the window
            // is really exercised.
            far_behind += streamed
                .iter()
                .zip(laser.directions())
                .filter(|&(&r, d)| r < laser.max_range() && (q * d).x * r < -6.0)
                .count();
        }
        assert!(far_behind > 0, "{name}: no hit far behind");
    }
}

/// A 360° laser longer than the window behind the vehicle: the static check
/// names `StreamingConfig::behind` and the allowed range, and a reading is
/// an error naming `LaserConfig::range` and the range allowed from the pose.
/// The blind spot the error prevents is real: read without the check, the
/// scan misses obstacles that the complete world has.
#[test]
fn a_360_laser_beyond_the_window_is_an_error_not_a_blind_spot() {
    let d = StreamingConfig::default();
    let laser = laser_360(15.0);
    match d.check_sensor_range(laser.max_range()) {
        Err(WorldError::InvalidParameter {
            field,
            value,
            allowed,
        }) => {
            assert_eq!(field, "StreamingConfig::behind");
            assert_eq!(value, 10.0);
            assert!(allowed.starts_with("[15, 1e6] m"), "{allowed}");
        }
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
    let short_ahead = StreamingConfig {
        behind: 20.0,
        ahead: 12.0,
        ..d
    };
    let e = short_ahead.check_sensor_range(15.0).unwrap_err();
    assert!(matches!(
        e,
        WorldError::InvalidParameter {
            field: "StreamingConfig::ahead",
            ..
        }
    ));
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        let e = d.check_sensor_range(bad).unwrap_err();
        assert!(matches!(
            e,
            WorldError::InvalidParameter {
                field: "sensor range",
                ..
            }
        ));
    }

    let mut forest = World::new(ForestConfig {
        seed: 5,
        ..Default::default()
    })
    .unwrap();
    let p = forest.free_position(52.0, 1.5, 0.3).unwrap();
    forest.advance(&p);
    let xa = forest.window().x_min;
    assert!(p.x - xa < 15.0);
    let q = UnitQuaternion::identity();
    let mut out = vec![0.0; laser.dim()];
    let e = laser
        .sense(&forest, &p, &q, &mut rng(), &mut out)
        .unwrap_err();
    match e {
        WorldError::BeyondCoverage {
            field,
            value,
            allowed,
        } => {
            assert_eq!(field, "LaserConfig::range");
            assert_eq!(value, 15.0);
            // Beam 0 looks straight back (-x): the window's back edge.
            assert!((allowed - (p.x - xa)).abs() < 1e-9, "{allowed}");
        }
        other => panic!("expected BeyondCoverage, got {other:?}"),
    }
    let message = e.to_string();
    assert!(
        message.contains("`LaserConfig::range` = 15 m") && message.contains("allowed range here"),
        "{message}"
    );

    // Through the observation builder: an error too.
    let state = Kinematics {
        position: p,
        orientation: q,
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    };
    let checked = ObservationBuilder::new(laser.clone());
    let mut o = vec![0.0; checked.dim()];
    let e = checked.build(&forest, &state, &[], &mut rng(), &mut o);
    assert!(matches!(e, Err(WorldError::BeyondCoverage { .. })), "{e:?}");
    // The blind spot is real: cast without the check, the beams miss
    // obstacles behind the window that the complete world has.
    let all = everything_near(&forest, &p, 16.0);
    let ranges = |g: &dyn Geometry| -> Vec<f64> {
        laser
            .directions()
            .iter()
            .map(|d| {
                g.cast_ray(&Ray::new(p, q * d, 15.0))
                    .map_or(15.0, |h| h.distance)
            })
            .collect()
    };
    let (blind, seen) = (ranges(&forest), ranges(&all));
    let missed = blind.iter().zip(&seen).filter(|(b, t)| b > t).count();
    assert!(
        missed > 0,
        "the unchecked scan misses obstacles behind the window"
    );
    assert!(blind.iter().zip(&seen).all(|(b, t)| b >= t));
    let mut truth = vec![0.0; checked.dim()];
    checked
        .build(&all, &state, &[], &mut rng(), &mut truth)
        .unwrap();
    let sensed = &truth[Proprioception::DIM..];
    assert!(sensed.iter().zip(&seen).all(|(a, b)| (a - b).abs() < 1e-9));

    // A window long enough behind makes the same reading complete.
    let mut covered = World::new(ForestConfig {
        seed: 5,
        streaming: StreamingConfig { behind: 15.0, ..d },
        ..Default::default()
    })
    .unwrap();
    covered
        .config()
        .streaming()
        .check_sensor_range(15.0)
        .unwrap();
    covered.advance(&p);
    let mut complete = vec![0.0; checked.dim()];
    checked
        .build(&covered, &state, &[], &mut rng(), &mut complete)
        .unwrap();
    assert_eq!(complete, truth);
}

/// The per-reading check follows the direction looked at: the default
/// camera (20 m, longer than the 10 m behind) may look forward, not back.
#[test]
fn the_camera_check_follows_the_direction_looked_at() {
    let camera = Camera::new(CameraConfig::default()).unwrap();
    assert!(
        StreamingConfig::default()
            .check_sensor_range(camera.max_range())
            .is_err()
    );
    let mut forest = World::new(ForestConfig::default()).unwrap();
    let p = forest.free_position(52.0, 1.5, 0.3).unwrap();
    forest.advance(&p);
    let mut out = vec![0.0; camera.dim()];
    let forward = UnitQuaternion::identity();
    camera
        .sense(&forest, &p, &forward, &mut rng(), &mut out)
        .unwrap();
    let back = UnitQuaternion::from_euler_angles(0.0, 0.0, PI);
    match camera.sense(&forest, &p, &back, &mut rng(), &mut out) {
        Err(WorldError::BeyondCoverage {
            field,
            value,
            allowed,
        }) => {
            assert_eq!(field, "CameraConfig::range");
            assert_eq!(value, 20.0);
            assert!(allowed > 0.0 && allowed < 20.0, "{allowed}");
        }
        other => panic!("expected BeyondCoverage, got {other:?}"),
    }
    // Sensing where the world was not advanced to is refused too.
    let far = Vector3::new(p.x + 200.0, p.y, p.z);
    match camera.sense(&forest, &far, &forward, &mut rng(), &mut out) {
        Err(WorldError::BeyondCoverage { allowed, .. }) => assert_eq!(allowed, 0.0),
        other => panic!("expected BeyondCoverage, got {other:?}"),
    }
    // Non-finite poses keep their documented fallback (no hit: sky).
    let nan = Vector3::new(f64::NAN, 0.0, 1.5);
    camera
        .sense(&forest, &nan, &forward, &mut rng(), &mut out)
        .unwrap();
}

/// A user geometry that is only known inside a box: the same check applies.
struct Room;

impl Geometry for Room {
    fn signed_distance(&self, _: &Vector3<f64>, _: f64) -> SignedDistance {
        SignedDistance {
            distance: f64::INFINITY,
            gradient: Vector3::z(),
        }
    }
    fn cast_ray(&self, _: &Ray) -> Option<RayHit> {
        None
    }
    fn coverage(&self) -> Coverage {
        Coverage::new(Vector3::new(-5.0, -5.0, 0.0), Vector3::new(5.0, 5.0, 3.0))
    }
}

#[test]
fn user_geometries_can_bound_their_coverage() {
    let laser = Laser::new(LaserConfig {
        beams: 1,
        ..Default::default()
    })
    .unwrap();
    let q = UnitQuaternion::identity();
    let mut out = [0.0];
    laser
        .sense(
            &Room,
            &Vector3::new(0.0, 0.0, 1.0),
            &q,
            &mut rng(),
            &mut out,
        )
        .unwrap();
    assert_eq!(out, [5.0]);
    let e = laser
        .sense(
            &Room,
            &Vector3::new(1.0, 0.0, 1.0),
            &q,
            &mut rng(),
            &mut out,
        )
        .unwrap_err();
    assert_eq!(
        e,
        WorldError::BeyondCoverage {
            field: "LaserConfig::range",
            value: 5.0,
            allowed: 4.0
        }
    );
}
