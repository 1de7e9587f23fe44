//! Signed distance and collision against brute force; gradients against
//! finite differences.

use std::sync::LazyLock;

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{CanyonConfig, ForestConfig, World};
use proptest::prelude::*;

use crate::reference::sd_scene;
use crate::strategies::{point_in, radius};

fn forest_at(x: f64) -> &'static World {
    static NEAR: LazyLock<World> = LazyLock::new(|| make_forest(20.0));
    static FAR: LazyLock<World> = LazyLock::new(|| make_forest(1000.0));
    if x < 500.0 { &NEAR } else { &FAR }
}

fn make_forest(x: f64) -> World {
    let mut f = World::new(ForestConfig {
        seed: 11,
        ..Default::default()
    })
    .unwrap();
    f.advance(&Vector3::new(x, 0.0, 1.5));
    f
}

fn canyon_at(x: f64) -> &'static World {
    static NEAR: LazyLock<World> = LazyLock::new(|| make_canyon(20.0));
    static FAR: LazyLock<World> = LazyLock::new(|| make_canyon(1000.0));
    if x < 500.0 { &NEAR } else { &FAR }
}

fn make_canyon(x: f64) -> World {
    let mut c = World::new(CanyonConfig {
        seed: 12,
        ..Default::default()
    })
    .unwrap();
    c.advance(&Vector3::new(x, 0.0, 1.5));
    c
}

/// Checks value against brute force, and the gradient against central
/// differences where the nearest feature is unique (gap > 1e-3 m) and the
/// point is not on a medial surface (checked by comparing one-sided
/// differences).
fn check_point(scene: &dyn Scene, p: &Vector3<f64>, r: f64) -> Result<bool, TestCaseError> {
    let sd = scene.signed_distance(p, r);
    let (reference, gap) = sd_scene(p, scene.obstacles());
    prop_assert!(
        (sd.distance - (reference - r)).abs() < 1e-9,
        "sd {} vs brute force {} at {p:?}",
        sd.distance,
        reference - r
    );
    prop_assert!((sd.gradient.norm() - 1.0).abs() < 1e-9);
    prop_assert_eq!(scene.collides(p, r), reference - r <= 0.0);
    let mut checked = false;
    if gap > 1e-3 {
        let h = 1e-6;
        let mut fd = Vector3::zeros();
        let mut smooth = true;
        for i in 0..3 {
            let mut e = Vector3::zeros();
            e[i] = h;
            let fp = scene.signed_distance(&(p + e), r).distance;
            let fm = scene.signed_distance(&(p - e), r).distance;
            let forward = (fp - sd.distance) / h;
            let backward = (sd.distance - fm) / h;
            smooth &= (forward - backward).abs() < 1e-3;
            fd[i] = (fp - fm) / (2.0 * h);
        }
        if smooth {
            prop_assert!(
                (fd - sd.gradient).norm() < 1e-4,
                "gradient {:?} vs finite differences {fd:?} at {p:?}",
                sd.gradient
            );
            checked = true;
        }
    }
    Ok(checked)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn forest_signed_distance_matches_brute_force(
        p in point_in(12.0, 48.0, 17.0, -0.3, 11.0),
        r in radius(),
    ) {
        check_point(forest_at(20.0), &p, r)?;
    }

    #[test]
    fn forest_far_from_origin_signed_distance_is_exact(
        p in point_in(992.0, 1030.0, 17.0, -0.3, 11.0),
        r in radius(),
    ) {
        check_point(forest_at(1000.0), &p, r)?;
    }

    #[test]
    fn canyon_signed_distance_matches_brute_force(
        x in 12.0f64..48.0, dy in -3.5f64..3.5, z in -0.3f64..11.0, r in radius(),
    ) {
        let c = canyon_at(20.0);
        let p = Vector3::new(x, c.track_point(x).y + dy, z);
        check_point(c, &p, r)?;
    }

    #[test]
    fn canyon_far_from_origin_signed_distance_is_exact(
        x in 992.0f64..1030.0, dy in -3.5f64..3.5, z in -0.3f64..11.0, r in radius(),
    ) {
        let c = canyon_at(1000.0);
        let p = Vector3::new(x, c.track_point(x).y + dy, z);
        check_point(c, &p, r)?;
    }
}

/// The gradient comparison above is skipped only near ties and medial
/// surfaces: it must run for most points.
#[test]
fn gradient_check_covers_most_points() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let f = forest_at(20.0);
    let c = canyon_at(20.0);
    let mut checked = 0;
    for i in 0..2000 {
        let x = rng.random_range(12.0..48.0);
        let r = rng.random_range(0.0..1.0);
        let ok = if i % 2 == 0 {
            let p = Vector3::new(
                x,
                rng.random_range(-17.0..17.0),
                rng.random_range(-0.3..11.0),
            );
            check_point(f, &p, r).unwrap()
        } else {
            let p = Vector3::new(
                x,
                c.track_point(x).y + rng.random_range(-3.5..3.5),
                rng.random_range(-0.3..11.0),
            );
            check_point(c, &p, r).unwrap()
        };
        checked += ok as usize;
    }
    println!("gradient checked at {checked} of 2000 points");
    assert!(checked > 1600, "{checked}");
}

#[test]
fn penetration_is_negative_and_gradient_points_out() {
    let f = forest_at(20.0);
    for o in f.obstacles() {
        if let plato_world::Obstacle::Cylinder(c) = o {
            // 0.1 m inside the trunk surface, mid-height.
            let p = Vector3::new(c.x + c.radius - 0.1, c.y, 1.0);
            let sd = f.signed_distance(&p, 0.0);
            assert!((sd.distance + 0.1).abs() < 1e-12, "{}", sd.distance);
            assert!((sd.gradient - Vector3::x()).norm() < 1e-12);
            assert!(f.collides(&p, 0.0));
            break;
        }
    }
    // Below the ground.
    let sd = f.signed_distance(&Vector3::new(1.0, 0.0, -0.2), 0.1);
    assert!((sd.distance + 0.3).abs() < 1e-12);
    assert_eq!(sd.gradient, Vector3::z());
}

#[test]
fn non_finite_queries_report_collision() {
    let f = forest_at(20.0);
    let p = Vector3::new(f64::NAN, 0.0, 1.0);
    assert!(f.collides(&p, 0.2));
    assert_eq!(f.signed_distance(&p, 0.2).distance, f64::NEG_INFINITY);
}
