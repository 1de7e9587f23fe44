//! Ray casts against independent analytic references.

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{
    CanyonConfig, ForestConfig, Obstacle, Ray, RayFan, StreamedWindow, SwitchingConfig, World,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::reference::{RefHit, ray_scene};
use crate::strategies::unit_from;

/// Rays whose reference margin is below this are skipped (within 1e-9 m of
/// a tangency or an edge, where hit/miss is decided by rounding).
const SKIP_MARGIN: f64 = 1e-9;
const TOLERANCE: f64 = 1e-4;

#[derive(Default, Debug)]
struct Tally {
    rays: usize,
    hits: usize,
    skipped: usize,
    max_error: f64,
}

fn check_ray(scene: &dyn Scene, o: &Vector3<f64>, d: &Vector3<f64>, max: f64, tally: &mut Tally) {
    let reference: RefHit = ray_scene(o, d, max, scene.obstacles());
    tally.rays += 1;
    if reference.margin < SKIP_MARGIN {
        tally.skipped += 1;
        return;
    }
    let got = scene.cast_ray(&Ray::new(*o, *d, max));
    match (got, reference.distance) {
        (None, None) => {}
        (Some(h), Some(t)) => {
            tally.hits += 1;
            let err = (h.distance - t).abs();
            tally.max_error = tally.max_error.max(err);
            assert!(
                err < TOLERANCE,
                "distance {} vs reference {t} (o {o:?}, d {d:?})",
                h.distance
            );
            assert!(
                (h.normal.norm() - 1.0).abs() < 1e-9,
                "normal not unit: {:?}",
                h.normal
            );
            if h.distance > 0.0 {
                assert!(
                    h.normal.dot(d) <= 1e-9,
                    "normal faces away: {:?} {d:?}",
                    h.normal
                );
            }
        }
        (Some(h), None) => panic!(
            "phantom hit at {} (margin {}) o {o:?} d {d:?}",
            h.distance, reference.margin
        ),
        (None, Some(t)) => panic!(
            "missed hit at {t} (margin {}) o {o:?} d {d:?}",
            reference.margin
        ),
    }
}

/// Random rays from points near the track, all directions.
fn random_rays(scene: &dyn Scene, seed: u64, n: usize, lateral: f64) -> Tally {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let StreamedWindow {
        x_min: x0,
        x_max: x1,
    } = scene.window();
    let mut tally = Tally::default();
    for _ in 0..n {
        let x = rng.random_range(x0 + 2.0..x1 - 2.0);
        let y = scene.track_point(x).y + rng.random_range(-lateral..lateral);
        let o = Vector3::new(x, y, rng.random_range(0.05..11.0));
        let d = unit_from(rng.random(), rng.random());
        let max = rng.random_range(0.5..30.0);
        check_ray(scene, &o, &d, max, &mut tally);
    }
    tally
}

/// Horizontal rays tangent to random trunks, offset by ±[1e-8, 1e-3] m, and
/// rays grazing the top rim vertically offset by the same amounts.
fn grazing_cylinder_rays(scene: &dyn Scene, seed: u64, n: usize) -> Tally {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cylinders: Vec<_> = scene
        .obstacles()
        .iter()
        .filter_map(|o| match o {
            Obstacle::Cylinder(c) => Some(*c),
            Obstacle::Wall(_) => None,
        })
        .collect();
    assert!(!cylinders.is_empty());
    let mut tally = Tally::default();
    for i in 0..n {
        let c = cylinders[rng.random_range(0..cylinders.len())];
        let eps = 10f64.powf(rng.random_range(-8.0..-3.0)) * if rng.random() { 1.0 } else { -1.0 };
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let n_hat = Vector3::new(phi.cos(), phi.sin(), 0.0);
        let t_hat = Vector3::new(-phi.sin(), phi.cos(), 0.0);
        let back = rng.random_range(0.5..4.0);
        let (o, d) = if i % 4 == 3 {
            // Over the top: horizontal ray through the axis at height h + eps.
            let o = Vector3::new(c.x, c.y, c.height + eps) - n_hat * (c.radius + back);
            (o, n_hat)
        } else {
            let o = Vector3::new(c.x, c.y, rng.random_range(0.2..c.height - 0.2))
                + n_hat * (c.radius + eps)
                - t_hat * back;
            (o, t_hat)
        };
        check_ray(scene, &o, &d, back + 3.0, &mut tally);
    }
    tally
}

/// Rays parallel to canyon wall faces at ±[1e-8, 1e-3] m.
fn grazing_wall_rays(scene: &dyn Scene, seed: u64, n: usize) -> Tally {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let walls: Vec<_> = scene
        .obstacles()
        .iter()
        .filter_map(|o| match o {
            Obstacle::Wall(w) => Some(*w),
            Obstacle::Cylinder(_) => None,
        })
        .collect();
    assert!(!walls.is_empty());
    let mut tally = Tally::default();
    for _ in 0..n {
        let w = walls[rng.random_range(0..walls.len())];
        let eps = 10f64.powf(rng.random_range(-8.0..-3.0));
        let (s, c) = w.yaw.sin_cos();
        let u = Vector3::new(c, s, 0.0);
        let side = if rng.random() { 1.0 } else { -1.0 };
        let nrm = Vector3::new(-s, c, 0.0) * side;
        let along = rng.random_range(-w.half_length..w.half_length);
        let o = Vector3::new(w.centre.x, w.centre.y, rng.random_range(0.2..5.0))
            + nrm * (w.half_thickness + eps)
            + u * along;
        let dir = if rng.random() { u } else { -u };
        check_ray(scene, &o, &dir, 5.0, &mut tally);
    }
    tally
}

fn forest_at(x: f64, seed: u64) -> World {
    let mut f = World::new(ForestConfig {
        seed,
        ..Default::default()
    })
    .unwrap();
    f.advance(&Vector3::new(x, 0.0, 1.5));
    f
}

fn canyon_at(x: f64, seed: u64) -> World {
    let mut c = World::new(CanyonConfig {
        seed,
        ..Default::default()
    })
    .unwrap();
    c.advance(&Vector3::new(x, 0.0, 1.5));
    c
}

fn report(name: &str, t: &Tally) {
    println!(
        "{name}: {} rays, {} hits, {} skipped, max error {:.2e} m",
        t.rays, t.hits, t.skipped, t.max_error
    );
    assert!(t.skipped * 100 <= t.rays, "too many skipped rays");
}

#[test]
fn forest_random_rays_match_reference() {
    for (x, seed) in [(20.0, 1), (300.0, 2)] {
        let f = forest_at(x, seed);
        let t = random_rays(&f, seed, 4000, 16.0);
        report("forest random", &t);
        assert!(t.hits > 1000);
    }
}

#[test]
fn forest_grazing_rays_have_no_phantom_hits_or_misses() {
    let f = forest_at(50.0, 3);
    let t = grazing_cylinder_rays(&f, 3, 8000);
    report("forest grazing", &t);
    assert_eq!(t.skipped, 0);
}

#[test]
fn canyon_random_and_grazing_rays_match_reference() {
    let c = canyon_at(60.0, 4);
    let t = random_rays(&c, 4, 4000, 2.5);
    report("canyon random", &t);
    assert!(t.hits > 2000);
    let g = grazing_wall_rays(&c, 5, 4000);
    report("canyon grazing", &g);
}

#[test]
fn switching_rays_match_reference_at_transitions() {
    let mut s = World::new(SwitchingConfig::default()).unwrap();
    for x in [100.0, 200.0, 300.0] {
        s.advance(&Vector3::new(x, 0.0, 1.5));
        let t = random_rays(&s, x as u64, 2000, 8.0);
        report("switching random", &t);
    }
}

#[test]
fn far_from_origin_rays_are_exact() {
    let f = forest_at(1000.0, 6);
    let StreamedWindow {
        x_min: x0,
        x_max: x1,
    } = f.window();
    assert!(x0 <= 990.0 && x1 >= 1040.0, "window {x0}..{x1}");
    report("forest x=1000 random", &random_rays(&f, 6, 3000, 16.0));
    let t = grazing_cylinder_rays(&f, 7, 4000);
    report("forest x=1000 grazing", &t);
    assert_eq!(t.skipped, 0);
    let c = canyon_at(1000.0, 8);
    report("canyon x=1000 random", &random_rays(&c, 8, 3000, 2.5));
    report("canyon x=1000 grazing", &grazing_wall_rays(&c, 9, 3000));
    // And 10 km out (beyond any realistic flight).
    let f = forest_at(10_000.0, 16);
    report("forest x=10km random", &random_rays(&f, 16, 2000, 16.0));
    let t = grazing_cylinder_rays(&f, 17, 2000);
    report("forest x=10km grazing", &t);
    assert_eq!(t.skipped, 0);
    let c = canyon_at(10_000.0, 18);
    report("canyon x=10km random", &random_rays(&c, 18, 2000, 2.5));
    report("canyon x=10km grazing", &grazing_wall_rays(&c, 19, 2000));
}

#[test]
fn degenerate_rays_do_not_panic() {
    let f = forest_at(20.0, 1);
    let o = Vector3::new(20.0, 0.0, 1.0);
    assert!(
        f.cast_ray(&Ray::new(
            Vector3::new(f64::NAN, 0.0, 1.0),
            Vector3::x(),
            5.0
        ))
        .is_none()
    );
    assert!(
        f.cast_ray(&Ray::new(o, Vector3::new(f64::INFINITY, 0.0, 0.0), 5.0))
            .is_none()
    );
    assert!(f.cast_ray(&Ray::new(o, Vector3::x(), -1.0)).is_none());
    // Straight down hits the ground at the origin's height.
    let h = f
        .cast_ray(&Ray::new(Vector3::new(2.0, 0.0, 1.25), -Vector3::z(), 5.0))
        .unwrap();
    assert!((h.distance - 1.25).abs() < 1e-12);
    assert_eq!(h.normal, Vector3::z());
    // Straight up from the start corridor: nothing.
    assert!(
        f.cast_ray(&Ray::new(Vector3::new(2.0, 0.0, 1.25), Vector3::z(), 50.0))
            .is_none()
    );
}

mod prop {
    use super::*;
    use crate::strategies::{point_in, seed, unit_vector};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Any seed, any direction: the scene agrees with the reference.
        #[test]
        fn rays_match_reference_for_any_seed(
            s in seed(),
            o in point_in(8.0, 45.0, 16.0, 0.05, 11.0),
            d in unit_vector(),
            max in 0.5f64..30.0,
        ) {
            let f = forest_at(20.0, s);
            let mut tally = Tally::default();
            check_ray(&f, &o, &d, max, &mut tally);
            let c = canyon_at(20.0, s);
            let oc = Vector3::new(o.x, c.track_point(o.x).y + o.y / 6.0, o.z);
            check_ray(&c, &oc, &d, max, &mut tally);
        }
    }
}

/// Batched fans (laser-like and camera-like, any attitude) agree with the
/// reference and with single casts.
#[test]
fn batched_rays_match_reference_and_single_casts() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let scenes: Vec<Box<dyn Scene>> = vec![
        Box::new(forest_at(40.0, 13)),
        Box::new(canyon_at(40.0, 14)),
        Box::new(forest_at(1000.0, 15)),
    ];
    for scene in &scenes {
        let mut tally = Tally::default();
        let StreamedWindow {
            x_min: x0,
            x_max: x1,
        } = scene.window();
        for i in 0..300 {
            let x = rng.random_range(x0 + 5.0..x1 - 5.0);
            let mut o = Vector3::new(
                x,
                scene.track_point(x).y + rng.random_range(-1.5..1.5),
                rng.random_range(0.3..3.0),
            );
            // Every third fan starts within 10 cm of a trunk surface (wide
            // angular bounds, ray origins inside obstacles too).
            if i % 3 == 0
                && let Some(Obstacle::Cylinder(c)) = scene
                    .obstacles()
                    .iter()
                    .find(|ob| matches!(ob, Obstacle::Cylinder(c) if (c.x - x).abs() < 3.0))
            {
                let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let r = c.radius + rng.random_range(-0.05..0.1);
                o = Vector3::new(c.x + r * a.cos(), c.y + r * a.sin(), o.z);
            }
            let n = rng.random_range(1..150);
            let max = if rng.random() { 5.0 } else { 20.0 };
            let dirs: Vec<_> = (0..n)
                .map(|_| unit_from(rng.random(), rng.random()))
                .collect();
            let mut hits = vec![None; n];
            scene.cast_rays(&RayFan::new(o, &dirs, max), &mut hits);
            for (d, h) in dirs.iter().zip(&hits) {
                let reference = ray_scene(&o, d, max, scene.obstacles());
                tally.rays += 1;
                if reference.margin < SKIP_MARGIN {
                    tally.skipped += 1;
                    continue;
                }
                assert_eq!(h.is_some(), reference.distance.is_some(), "o {o:?} d {d:?}");
                if let (Some(h), Some(t)) = (h, reference.distance) {
                    tally.hits += 1;
                    assert!((h.distance - t).abs() < TOLERANCE);
                    let single = scene.cast_ray(&Ray::new(o, *d, max)).unwrap();
                    assert!((single.distance - h.distance).abs() < 1e-12);
                }
            }
        }
        report("batched", &tally);
    }
}
