//! Canyon geometry: heading bounds, width, continuity.

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{CanyonConfig, Obstacle, Ray, WallBox, World};

fn walls(c: &World, x0: f64, x1: f64) -> Vec<WallBox> {
    c.obstacles_in(x0, x1)
        .into_iter()
        .map(|o| match o {
            Obstacle::Wall(w) => w,
            Obstacle::Cylinder(_) => panic!("a canyon has no trees"),
        })
        .collect()
}

#[test]
fn heading_never_leaves_its_bound_and_steps_are_bounded() {
    for (seed, change) in [(0, 0.1), (1, 0.2), (2, 0.02)] {
        let cfg = CanyonConfig {
            seed,
            max_heading_change: change,
            ..Default::default()
        };
        let c = World::new(cfg).unwrap();
        let w = walls(&c, -50.0, 3000.0);
        // Walls come in (left, right) pairs per segment, in segment order.
        // (The window filter cuts left and right walls at different
        // segments near x = 3000: skip the last 40 walls.)
        let mut max_abs: f64 = 0.0;
        let mut prev: Option<f64> = None;
        for pair in w[..w.len() - 40].chunks_exact(2) {
            assert_eq!(pair[0].yaw, pair[1].yaw);
            let h = pair[0].yaw;
            max_abs = max_abs.max(h.abs());
            assert!(h.abs() <= cfg.max_heading, "heading {h}");
            if let Some(p) = prev {
                assert!((h - p).abs() <= change + 1e-12, "step {}", h - p);
            }
            prev = Some(h);
        }
        println!(
            "seed {seed}: {} segments, max |heading| {max_abs:.4}",
            w.len() / 2
        );
        // The walk explores: it reaches a good part of the bound.
        assert!(max_abs > 0.5 * cfg.max_heading, "max |heading| {max_abs}");
    }
}

#[test]
fn centre_line_keeps_half_width_to_walls() {
    let cfg = CanyonConfig {
        seed: 3,
        ..Default::default()
    };
    let mut c = World::new(cfg).unwrap();
    let mut at_half_width = 0;
    let n = 4000;
    for i in 0..n {
        let x = 5.0 + i as f64 * 0.1;
        c.advance(&Vector3::new(x, 0.0, 1.0));
        let y = c.track_point(x).y;
        // 3 m high: the ground is further than the walls.
        let d = c.signed_distance(&Vector3::new(x, y, 3.0), 0.0).distance;
        assert!(
            d >= 0.5 * cfg.width - 1e-9,
            "x {x}: distance {d} to the walls"
        );
        // Along the heading the free width is exactly `width`; measured
        // along y it is width / cos(heading) >= width.
        assert!(
            d <= 0.5 * cfg.width + 1e-9 + 0.5 * cfg.width * 0.25,
            "x {x}: {d}"
        );
        at_half_width += ((d - 0.5 * cfg.width).abs() < 1e-9) as usize;
    }
    // Away from bends the nearest wall is exactly width/2 away.
    assert!(at_half_width > n / 2, "{at_half_width}");
}

#[test]
fn walls_are_closed_seen_from_inside() {
    // Horizontal rays from the centre line toward the sides always hit a
    // wall: no gap between segments.
    let cfg = CanyonConfig {
        seed: 4,
        max_heading_change: 0.2,
        ..Default::default()
    };
    let mut c = World::new(cfg).unwrap();
    for i in 0..3000 {
        let x = 15.0 + i as f64 * 0.173;
        c.advance(&Vector3::new(x, 0.0, 1.0));
        let tp = c.track_point(x);
        let o = Vector3::new(x, tp.y, 2.0);
        // The walls are graphs y(x) with |dy/dx| <= tan(max_heading) = 1: a
        // ray steeper than that must cross one of them unless there is a gap.
        for k in 0..16 {
            let rel = 0.8 + (std::f64::consts::PI - 1.6) * k as f64 / 15.0;
            for s in [1.0, -1.0] {
                let a = s * rel;
                let d = Vector3::new(a.cos(), a.sin(), 0.0);
                let hit = c.cast_ray(&Ray::new(o, d, 40.0));
                assert!(hit.is_some(), "ray escaped at x {x}, angle {a}");
            }
        }
    }
}

#[test]
fn start_has_a_straight_lead_in() {
    let c = World::new(CanyonConfig::default()).unwrap();
    for x in [-4.0, -1.0, -0.01] {
        let tp = c.track_point(x);
        assert_eq!((tp.y, tp.heading), (0.0, 0.0));
    }
    let p = c.free_position(1.0, 1.5, 0.5).unwrap();
    assert!((p - Vector3::new(1.0, 0.0, 1.5)).norm() < 0.05, "{p:?}");
}
