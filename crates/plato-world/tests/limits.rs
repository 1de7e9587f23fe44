//! Documented limits are enforced, and nothing past them fails silently:
//! streaming windows, far canyon and switching queries, invalid sphere
//! radii.

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{
    CanyonConfig, ForestConfig, MAX_CANYON_SEGMENTS, Obstacle, StreamingConfig, SwitchingConfig,
    World, WorldError,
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
        let forest = World::new(ForestConfig {
            streaming: cfg,
            ..Default::default()
        });
        assert!(forest.is_err());
        let canyon = World::new(CanyonConfig {
            streaming: cfg,
            ..Default::default()
        });
        assert!(canyon.is_err());
        let switching = World::new(SwitchingConfig {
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
    let mut c = World::new(cfg).unwrap();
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
    let c = World::new(CanyonConfig {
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

/// The switching world repeats its pattern `section_pairs` times (all its
/// canyon sections together at most `MAX_CANYON_SEGMENTS` random segments);
/// past its end the world is open and the centre line keeps the last
/// forest's y with heading 0. A query at 1e9 m used to generate every
/// section up to there (over 30 s); the work it does now is bounded (counted
/// in the crate's unit tests) and its answer is the end's.
#[test]
fn far_switching_queries_are_bounded_by_the_last_section() {
    let cfg = SwitchingConfig::default();
    assert_eq!(cfg.section_pairs(), 7410);
    let end = cfg.end_x();
    assert_eq!(end, 7410.0 * cfg.period());
    let mut s = World::new(cfg).unwrap();
    let beyond = s.track_point(1e9);
    assert_eq!(beyond.heading, 0.0);
    assert!(beyond.y.is_finite());
    for x in [end, 2e9, 1e11, 1e12] {
        assert_eq!(s.track_point(x), beyond, "x = {x}");
    }
    assert!(s.obstacles_in(1e9 - 10.0, 1e9 + 10.0).is_empty());
    assert!(!cfg.in_canyon(1e9) && !cfg.in_canyon(end + 1.0));
    let p = s.free_position(1e9, 1.5, 0.5).unwrap();
    assert_eq!(p.y, beyond.y);
    s.advance(&Vector3::new(1e9, beyond.y, 1.5));
    assert!(s.obstacles().is_empty());
    assert!(!s.collides(&p, 0.2));
    // The last pair is an ordinary canyon and forest, the centre line
    // continuous into the open world.
    let last = end - cfg.period();
    assert!(cfg.in_canyon(last + 1.0) && !cfg.in_canyon(last + cfg.canyon_length + 1.0));
    let walls = s.obstacles_in(last + 5.0, last + 20.0);
    assert!(walls.len() > 10 && walls.iter().all(|o| matches!(o, Obstacle::Wall(_))));
    let trees = s.obstacles_in(end - 50.0, end);
    assert!(trees.len() > 10 && trees.iter().all(|o| matches!(o, Obstacle::Cylinder(_))));
    assert_eq!(s.track_point(end - 1e-6), beyond);
}

/// Bit-identical switching world for ordinary positions (experiment
/// results must not change): centre line, obstacles and a free position
/// recorded before the world types were merged and the section bound was
/// introduced (at af4e054).
#[test]
fn switching_world_is_pinned() {
    let s = World::new(SwitchingConfig {
        seed: 3,
        ..Default::default()
    })
    .unwrap();
    let got: Vec<(u64, u64)> = [-7.0, 0.0, 12.3, 101.7, 150.0, 250.0, 2500.0, 1e5]
        .iter()
        .map(|&x| {
            let t = s.track_point(x);
            (t.y.to_bits(), t.heading.to_bits())
        })
        .collect();
    assert_eq!(got, SWITCHING_PINNED);
    for ((a, b), (n, hash)) in [(95.0, 130.0), (2490.0, 2530.0), (99990.0, 100020.0)]
        .into_iter()
        .zip(SWITCHING_OBSTACLES)
    {
        let obstacles = s.obstacles_in(a, b);
        assert_eq!(
            (obstacles.len(), obstacle_hash(&obstacles)),
            (n, hash),
            "{a}..{b}"
        );
    }
    let p = s.free_position(1e5 + 0.3, 1.5, 0.5).unwrap();
    assert_eq!(
        [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()],
        [
            4681608381500017869,
            4643770888441514973,
            4609434218613702656
        ]
    );
}

/// FNV-style hash of the bits of every obstacle field, in order.
fn obstacle_hash(obstacles: &[Obstacle]) -> u64 {
    let mut h: u64 = 0;
    for o in obstacles {
        let fields = match o {
            Obstacle::Cylinder(c) => vec![c.x, c.y, c.radius, c.height],
            Obstacle::Wall(w) => vec![
                w.centre.x,
                w.centre.y,
                w.yaw,
                w.half_length,
                w.half_thickness,
                w.height,
            ],
        };
        for f in fields {
            h = (h ^ f.to_bits()).wrapping_mul(1099511628211);
        }
    }
    h
}

const SWITCHING_PINNED: [(u64, u64); 8] = [
    (0, 0),
    (0, 13814149235283004583),
    (4589569237406732682, 4596043437947220237),
    (13846749887763229258, 0),
    (13846749887763229258, 0),
    (13844527609641492878, 4602106583561939863),
    (4624177773185913190, 0),
    (4643771021182313215, 13806277147652583232),
];

const SWITCHING_OBSTACLES: [(usize, u64); 3] = [
    (103, 679916690297156749),
    (135, 10233470476531084985),
    (103, 56215080793522360),
];

/// A NaN, infinite or negative radius is not a sphere: treated like a
/// non-finite centre, i.e. as a failure (distance -inf, gradient +z, and
/// `collides` is true) rather than a NaN distance or a silent "free".
#[test]
fn invalid_radius_is_a_reported_failure() {
    let forest = World::new(ForestConfig::default()).unwrap();
    let canyon = World::new(CanyonConfig::default()).unwrap();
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
