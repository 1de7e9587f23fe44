//! Streaming determinism, windows, free positions, switching layout.

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{
    CanyonConfig, ForestConfig, Obstacle, StreamedWindow, StreamingConfig, SwitchingConfig, World,
};

fn scenes(seed: u64) -> Vec<(&'static str, Box<dyn Scene>)> {
    vec![
        (
            "forest",
            Box::new(
                World::new(ForestConfig {
                    seed,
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
                    ..Default::default()
                })
                .unwrap(),
            ),
        ),
    ]
}

fn at(x: f64) -> Vector3<f64> {
    Vector3::new(x, 0.0, 1.5)
}

#[test]
fn advance_patterns_give_identical_obstacles() {
    let target = 517.3;
    for ((name, mut a), ((_, mut b), (_, mut c))) in scenes(21)
        .into_iter()
        .zip(scenes(21).into_iter().zip(scenes(21)))
    {
        // A: fly there in small steps.
        let mut x = 0.0;
        while x < target {
            a.advance(&at(x));
            x += 0.37;
        }
        a.advance(&at(target));
        // B: jump there.
        b.advance(&at(target));
        // C: overshoot to 1200 m, then come back.
        c.advance(&at(1200.0));
        c.advance(&at(target));
        assert_eq!(a.window(), b.window(), "{name}");
        assert_eq!(a.obstacles(), b.obstacles(), "{name}: stepwise vs jump");
        assert_eq!(a.obstacles(), c.obstacles(), "{name}: jump back");
        // And both equal a fresh regeneration of the window.
        let StreamedWindow {
            x_min: x0,
            x_max: x1,
        } = a.window();
        let fresh = scenes(21).into_iter().find(|(n, _)| *n == name).unwrap().1;
        assert_eq!(
            a.obstacles(),
            fresh.obstacles_in(x0, x1).as_slice(),
            "{name}: fresh"
        );
        assert!(a.obstacles().len() > 20, "{name}: {}", a.obstacles().len());
    }
}

#[test]
fn obstacles_in_does_not_depend_on_query_order() {
    for ((name, a), (_, mut b)) in scenes(22).into_iter().zip(scenes(22)) {
        let first = a.obstacles_in(300.0, 320.0);
        let _ = b.obstacles_in(0.0, 1000.0);
        b.advance(&at(800.0));
        let _ = b.obstacles_in(700.0, 710.0);
        assert_eq!(first, b.obstacles_in(300.0, 320.0), "{name}");
        // A sub-range is a subset of the larger range, in the same order.
        let big = a.obstacles_in(290.0, 330.0);
        assert!(first.iter().all(|o| big.contains(o)), "{name}");
    }
}

#[test]
fn seeds_change_the_world() {
    for ((name, a), (_, b)) in scenes(1).into_iter().zip(scenes(2)) {
        assert_ne!(
            a.obstacles_in(20.0, 60.0),
            b.obstacles_in(20.0, 60.0),
            "{name}"
        );
    }
}

#[test]
fn window_covers_ahead_and_drops_behind() {
    let streaming = StreamingConfig {
        behind: 7.0,
        ahead: 33.0,
        chunk: 5.0,
    };
    let mut f = World::new(ForestConfig {
        streaming,
        ..Default::default()
    })
    .unwrap();
    for x in [0.0, 3.2, 57.9, 400.0, 1000.0, 250.0] {
        f.advance(&at(x));
        let StreamedWindow {
            x_min: x0,
            x_max: x1,
        } = f.window();
        assert!(x0 <= x - 7.0 && x0 > x - 7.0 - 5.0, "{x}: {x0}");
        assert!(x1 >= x + 33.0 && x1 < x + 33.0 + 5.0, "{x}: {x1}");
        for o in f.obstacles() {
            let (lo, hi) = o.x_range();
            assert!(
                hi >= x0 && lo <= x1,
                "obstacle {lo}..{hi} outside {x0}..{x1}"
            );
        }
    }
    // Non-finite positions are ignored.
    let before = f.window();
    f.advance(&Vector3::new(f64::NAN, 0.0, 0.0));
    assert_eq!(before, f.window());
}

#[test]
fn free_positions_are_free_deterministic_and_on_track() {
    for ((name, mut a), (_, b)) in scenes(23).into_iter().zip(scenes(23)) {
        for i in 0..30 {
            let x = 1.0 + i as f64 * 33.3;
            let clearance = 0.5;
            let p = a
                .free_position(x, 1.5, clearance)
                .unwrap_or_else(|| panic!("{name} {x}"));
            assert_eq!(
                Some(p),
                b.free_position(x, 1.5, clearance),
                "{name}: not deterministic"
            );
            assert!(
                (p.x - x).abs() <= 2.0 + 1e-12 && p.z == 1.5,
                "{name}: {p:?}"
            );
            a.advance(&p);
            let sd = a.signed_distance(&p, 0.0).distance;
            assert!(sd >= clearance - 1e-9, "{name}: {p:?} only {sd} m free");
            let tp = a.track_point(p.x);
            assert!(
                (p.y - tp.y).abs() <= 15.0,
                "{name}: {p:?} far from the centre line"
            );
        }
        assert_eq!(
            a.free_position(10.0, 0.3, 0.5),
            None,
            "{name}: below clearance"
        );
        assert_eq!(a.free_position(f64::NAN, 1.5, 0.5), None);
        assert_eq!(a.free_position(10.0, 1.5, -1.0), None);
    }
}

#[test]
fn canyon_free_positions_stay_inside_the_canyon() {
    let cfg = CanyonConfig {
        seed: 24,
        ..Default::default()
    };
    let c = World::new(cfg).unwrap();
    for i in 0..50 {
        let x = 3.0 + i as f64 * 19.7;
        let p = c.free_position(x, 1.5, 0.8).unwrap();
        let tp = c.track_point(p.x);
        assert!(
            (p.y - tp.y).abs() * tp.heading.cos() <= 0.5 * cfg.width - 0.8 + 1e-9,
            "{p:?} {tp:?}"
        );
    }
    // Nothing fits when the clearance exceeds the half-width.
    assert_eq!(c.free_position(50.0, 5.0, 2.5), None);
}

#[test]
fn forest_start_corridor_is_clear() {
    let cfg = ForestConfig::default();
    let f = World::new(cfg).unwrap();
    for o in f.obstacles_in(-50.0, 30.0) {
        if let Obstacle::Cylinder(c) = o {
            assert!(c.x >= cfg.start_clearance, "{c:?}");
        }
    }
    assert_eq!(
        f.free_position(1.0, 1.5, 0.5),
        Some(Vector3::new(1.0, 0.0, 1.5))
    );
}

#[test]
fn switching_alternates_canyon_and_forest() {
    let cfg = SwitchingConfig {
        seed: 25,
        ..Default::default()
    };
    let s = World::new(cfg).unwrap();
    let period = cfg.canyon_length + cfg.forest_length;
    for k in 0..5 {
        let c0 = k as f64 * period;
        let f0 = c0 + cfg.canyon_length;
        for o in s.obstacles_in(c0 + 5.0, f0 - 5.0) {
            assert!(matches!(o, Obstacle::Wall(_)), "tree in canyon section {k}");
        }
        let trees = s.obstacles_in(f0 + 5.0, f0 + cfg.forest_length - 5.0);
        assert!(trees.len() > 100);
        for o in &trees {
            assert!(
                matches!(o, Obstacle::Cylinder(_)),
                "wall in forest section {k}"
            );
        }
        assert!(cfg.in_canyon(c0 + 1.0) && !cfg.in_canyon(f0 + 1.0));
    }
    // The centre line is continuous through the transitions.
    let mut y = s.track_point(0.0).y;
    let mut x = 0.0;
    while x < 3.0 * period {
        x += 0.05;
        let ny = s.track_point(x).y;
        assert!((ny - y).abs() <= 0.05 + 1e-9, "jump at x {x}: {y} -> {ny}");
        y = ny;
    }
    // Forest bands are centred on the canyon exit.
    let exit = s.track_point(cfg.canyon_length - 1e-9).y;
    let trees = s.obstacles_in(cfg.canyon_length, period);
    let mean_y = trees
        .iter()
        .map(|o| match o {
            Obstacle::Cylinder(c) => c.y,
            Obstacle::Wall(w) => w.centre.y,
        })
        .sum::<f64>()
        / trees.len() as f64;
    assert!(
        (mean_y - exit).abs() < 2.0,
        "band centre {mean_y} vs exit {exit}"
    );
}
