//! Documented limits are enforced, and nothing past them fails silently:
//! streaming windows, far canyon queries, invalid sphere radii.

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{
    Canyon, CanyonConfig, Forest, ForestConfig, MAX_CANYON_SEGMENTS, StreamingConfig, Switching,
    SwitchingConfig, WorldError,
};

fn rejected_field(r: Result<(), WorldError>) -> (&'static str, String) {
    match r {
        Err(WorldError::InvalidParameter { field, allowed, .. }) => (field, allowed),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

/// `ahead = 1e300` used to pass validation and then allocate until the
/// process aborted; every window field is limited to the documented 1e6 m,
/// checked before anything is generated.
#[test]
fn streaming_window_limits_are_enforced_at_validation() {
    let d = StreamingConfig::default();
    for (cfg, field) in [
        (
            StreamingConfig { ahead: 1e300, ..d },
            "StreamingConfig::ahead",
        ),
        (
            StreamingConfig { ahead: 1e7, ..d },
            "StreamingConfig::ahead",
        ),
        (
            StreamingConfig { ahead: 3e6, ..d },
            "StreamingConfig::ahead",
        ),
        (
            StreamingConfig {
                ahead: f64::INFINITY,
                ..d
            },
            "StreamingConfig::ahead",
        ),
        (
            StreamingConfig { behind: 1e300, ..d },
            "StreamingConfig::behind",
        ),
        (
            StreamingConfig {
                behind: 1e6 * (1.0 + 1e-15),
                ..d
            },
            "StreamingConfig::behind",
        ),
        (
            StreamingConfig { chunk: 2e6, ..d },
            "StreamingConfig::chunk",
        ),
    ] {
        let (got, allowed) = rejected_field(cfg.validate());
        assert_eq!(got, field);
        assert!(allowed.contains("1e6"), "{allowed}");
        // The world constructors refuse it too (instead of hanging).
        let forest = Forest::new(ForestConfig {
            streaming: cfg,
            ..Default::default()
        });
        assert!(forest.is_err());
        let canyon = Canyon::new(CanyonConfig {
            streaming: cfg,
            ..Default::default()
        });
        assert!(canyon.is_err());
        let switching = Switching::new(SwitchingConfig {
            streaming: cfg,
            ..Default::default()
        });
        assert!(switching.is_err());
    }
    // The limits themselves are allowed.
    let edge = StreamingConfig {
        behind: 1e6,
        ahead: 1e6,
        chunk: 1e6,
    };
    assert_eq!(edge.validate(), Ok(()));
}

/// The canyon's centre line has at most `MAX_CANYON_SEGMENTS` random
/// segments; past its end the world is open (no walls) and the centre line
/// keeps the last joint's y with heading 0. So a query at any x generates
/// at most that many segments, instead of time and memory linear in x
/// (0.37 s at x = 1e7 m, over 30 s at 1e9 m before).
#[test]
fn far_canyon_queries_are_bounded_by_the_canyon_end() {
    let cfg = CanyonConfig::default();
    let mut c = Canyon::new(cfg).unwrap();
    // The end lies beyond MAX_CANYON_SEGMENTS * segment * cos(max_heading).
    let end_lower_bound =
        MAX_CANYON_SEGMENTS as f64 * cfg.segment_length * cfg.max_heading.cos() - cfg.lead_in;
    assert!(end_lower_bound > 7e5, "{end_lower_bound}");
    let near_end = c.track_point(0.99 * end_lower_bound);
    assert!(near_end.y.is_finite());
    let beyond = c.track_point(1e9);
    assert_eq!(beyond.heading, 0.0);
    assert!(beyond.y.is_finite());
    for x in [2e9, 1e11, 1e12] {
        assert_eq!(c.track_point(x), beyond, "x = {x}");
    }
    assert!(c.obstacles_in(1e9 - 10.0, 1e9 + 10.0).is_empty());
    assert!(
        c.obstacles_in(0.99 * end_lower_bound, 0.99 * end_lower_bound + 20.0)
            .len()
            > 10
    );
    let p = c.free_position(1e9, 1.5, 0.5).unwrap();
    assert_eq!(p.y, beyond.y);
    c.advance(&Vector3::new(1e9, beyond.y, 1.5));
    assert!(c.obstacles().is_empty());
    assert!(!c.collides(&Vector3::new(1e9, beyond.y, 1.5), 0.2));
}

/// Bit-identical canyon for ordinary positions (experiment results must not
/// change): values recorded before the segment bound was introduced.
#[test]
fn canyon_centre_line_is_pinned() {
    let c = Canyon::new(CanyonConfig {
        seed: 3,
        ..Default::default()
    })
    .unwrap();
    let got: Vec<(u64, u64)> = [-7.0, 0.0, 12.3, 101.7, 2500.0, 1e5]
        .iter()
        .map(|&x| {
            let t = c.track_point(x);
            (t.y.to_bits(), t.heading.to_bits())
        })
        .collect();
    assert_eq!(got, PINNED);
}

const PINNED: [(u64, u64); 6] = [
    (0, 0),
    (0, 4591450545147481933),
    (13819100913521307579, 13817610155799378808),
    (13854269054496932449, 13826633005111773763),
    (13870620228995959097, 4602698078003854657),
    (13879886205369680699, 4603272377516994100),
];

/// A NaN, infinite or negative radius is not a sphere: treated like a
/// non-finite centre, i.e. as a failure (distance -inf, gradient +z, and
/// `collides` is true) rather than a NaN distance or a silent "free".
#[test]
fn invalid_radius_is_a_reported_failure() {
    let forest = Forest::new(ForestConfig::default()).unwrap();
    let canyon = Canyon::new(CanyonConfig::default()).unwrap();
    let scenes: [&dyn Scene; 2] = [&forest, &canyon];
    for scene in scenes {
        let p = scene.free_position(1.0, 1.5, 0.5).unwrap();
        assert!(!scene.collides(&p, 0.2));
        assert!(scene.signed_distance(&p, 0.2).distance > 0.0);
        for r in [f64::NAN, f64::INFINITY, -0.1, f64::NEG_INFINITY] {
            let sd = scene.signed_distance(&p, r);
            assert_eq!(sd.distance, f64::NEG_INFINITY, "radius {r}");
            assert_eq!(sd.gradient, Vector3::z());
            assert!(scene.collides(&p, r), "radius {r}");
        }
        // Zero is a point query.
        assert!(scene.signed_distance(&p, 0.0).distance >= 0.5 - 1e-9);
    }
}
