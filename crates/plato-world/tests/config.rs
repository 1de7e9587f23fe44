//! Configuration validation and serde.

use plato_world::{
    Camera, CameraConfig, CanyonConfig, ForestConfig, Laser, LaserConfig, SensorConfig,
    StreamingConfig, SwitchingConfig, World, WorldConfig, WorldError,
};

fn field_of(e: WorldError) -> &'static str {
    match e {
        WorldError::InvalidParameter { field, .. } => field,
        WorldError::LengthMismatch { what, .. } => what,
        other => panic!("unexpected error: {other}"),
    }
}

#[test]
fn forest_errors_name_the_field() {
    let d = ForestConfig::default();
    let cases = [
        (ForestConfig { radius: -0.5, ..d }, "ForestConfig::radius"),
        (
            ForestConfig {
                radius: f64::NAN,
                ..d
            },
            "ForestConfig::radius",
        ),
        (
            ForestConfig {
                mean_spacing: 1.0,
                ..d
            },
            "ForestConfig::mean_spacing",
        ),
        (
            ForestConfig {
                half_width: 0.0,
                ..d
            },
            "ForestConfig::half_width",
        ),
        (ForestConfig { height: -1.0, ..d }, "ForestConfig::height"),
        (
            ForestConfig {
                start_clearance: -1.0,
                ..d
            },
            "ForestConfig::start_clearance",
        ),
        (
            ForestConfig {
                streaming: StreamingConfig {
                    chunk: 0.0,
                    ..Default::default()
                },
                ..d
            },
            "StreamingConfig::chunk",
        ),
        (
            ForestConfig {
                streaming: StreamingConfig {
                    behind: -1.0,
                    ..Default::default()
                },
                ..d
            },
            "StreamingConfig::behind",
        ),
    ];
    for (cfg, field) in cases {
        assert_eq!(field_of(World::new(cfg).unwrap_err()), field);
    }
    // The message states the allowed range.
    let msg = World::new(ForestConfig {
        mean_spacing: 1.0,
        ..d
    })
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("mean_spacing") && msg.contains("diameter"),
        "{msg}"
    );
    // The smallest allowed spacing keeps the minimum spacing at the diameter.
    let lo = 2.0 * d.radius * plato_world::SPACING_RATIO;
    assert!(
        World::new(ForestConfig {
            mean_spacing: lo,
            ..d
        })
        .is_ok()
    );
    assert!(
        World::new(ForestConfig {
            mean_spacing: lo * 0.999,
            ..d
        })
        .is_err()
    );
}

#[test]
fn canyon_errors_name_the_field() {
    let d = CanyonConfig::default();
    let cases = [
        (CanyonConfig { width: 0.0, ..d }, "CanyonConfig::width"),
        (
            CanyonConfig {
                wall_height: 0.0,
                ..d
            },
            "CanyonConfig::wall_height",
        ),
        (
            CanyonConfig {
                wall_thickness: -0.1,
                ..d
            },
            "CanyonConfig::wall_thickness",
        ),
        (
            CanyonConfig {
                segment_length: 0.0,
                ..d
            },
            "CanyonConfig::segment_length",
        ),
        (
            CanyonConfig {
                max_heading_change: 0.3,
                ..d
            },
            "CanyonConfig::max_heading_change",
        ),
        (
            CanyonConfig {
                max_heading_change: -0.1,
                ..d
            },
            "CanyonConfig::max_heading_change",
        ),
        (
            CanyonConfig {
                max_heading: 2.0,
                ..d
            },
            "CanyonConfig::max_heading",
        ),
        (CanyonConfig { lead_in: -1.0, ..d }, "CanyonConfig::lead_in"),
    ];
    for (cfg, field) in cases {
        assert_eq!(field_of(World::new(cfg).unwrap_err()), field);
    }
    let s = SwitchingConfig::default();
    assert_eq!(
        field_of(
            World::new(SwitchingConfig {
                canyon_length: 1.0,
                ..s
            })
            .unwrap_err()
        ),
        "SwitchingConfig::canyon_length"
    );
    assert_eq!(
        field_of(
            World::new(SwitchingConfig {
                forest: ForestConfig {
                    radius: 0.0,
                    ..s.forest
                },
                ..s
            })
            .unwrap_err()
        ),
        "ForestConfig::radius"
    );
}

#[test]
fn sensor_errors_name_the_field() {
    let l = LaserConfig::default();
    for (cfg, field) in [
        (LaserConfig { beams: 0, ..l }, "LaserConfig::beams"),
        (LaserConfig { range: 0.0, ..l }, "LaserConfig::range"),
        (
            LaserConfig {
                field_of_view: 0.0,
                ..l
            },
            "LaserConfig::field_of_view",
        ),
        (
            LaserConfig {
                noise_sigma: -0.1,
                ..l
            },
            "LaserConfig::noise_sigma",
        ),
    ] {
        assert_eq!(field_of(Laser::new(cfg).unwrap_err()), field);
    }
    let c = CameraConfig::default();
    for (cfg, field) in [
        (CameraConfig { rows: 0, ..c }, "CameraConfig::rows"),
        (CameraConfig { cols: 0, ..c }, "CameraConfig::cols"),
        (
            CameraConfig {
                horizontal_fov: 0.0,
                ..c
            },
            "CameraConfig::horizontal_fov",
        ),
        (
            CameraConfig {
                vertical_fov: 4.0,
                ..c
            },
            "CameraConfig::vertical_fov",
        ),
        (
            CameraConfig {
                range: f64::INFINITY,
                ..c
            },
            "CameraConfig::range",
        ),
        (CameraConfig { sky: 1.5, ..c }, "CameraConfig::sky"),
        (
            CameraConfig {
                light_direction: [0.0; 3],
                ..c
            },
            "CameraConfig::light_direction",
        ),
        (
            CameraConfig {
                noise_sigma: f64::NAN,
                ..c
            },
            "CameraConfig::noise_sigma",
        ),
    ] {
        assert_eq!(field_of(Camera::new(cfg).unwrap_err()), field);
    }
}

#[test]
fn configs_round_trip_through_json_with_defaults() {
    let world = WorldConfig::Switching(SwitchingConfig {
        seed: 5,
        ..Default::default()
    });
    let json = serde_json::to_string(&world).unwrap();
    assert_eq!(serde_json::from_str::<WorldConfig>(&json).unwrap(), world);
    let sensor = SensorConfig::Camera(CameraConfig::default());
    let json = serde_json::to_string(&sensor).unwrap();
    assert_eq!(serde_json::from_str::<SensorConfig>(&json).unwrap(), sensor);
    // Missing fields take their defaults.
    let f: ForestConfig = serde_json::from_str(r#"{"radius": 0.4, "seed": 3}"#).unwrap();
    assert_eq!(
        f,
        ForestConfig {
            radius: 0.4,
            seed: 3,
            ..Default::default()
        }
    );
    let scene = WorldConfig::Forest(f).build().unwrap();
    assert!(!scene.obstacles().is_empty());
    assert!(
        WorldConfig::Canyon(CanyonConfig {
            width: -1.0,
            ..Default::default()
        })
        .build()
        .is_err()
    );
}
