//! Observations: layout and the Jacobian of their state-determined part.

use nalgebra::SVector;
use plato_dynamics::{Dynamics, Quadrotor};
use plato_quadrotor::{
    FullStateLayout, LocalMapConfig, MapFrame, ObservationKind, QuadrotorObservation,
};
use plato_world::prelude::*;
use plato_world::{ForestConfig, LaserConfig, ProprioceptiveNoise, Scene, SensorConfig, World};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::strategies::flight_state;

fn observe(o: &QuadrotorObservation, scene: &dyn Scene, x: &SVector<f64, 13>) -> Vec<f64> {
    let mut out = vec![0.0; o.dim()];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    o.build(scene, x, &[], &mut rng, &mut out).unwrap();
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn state_jacobian_matches_finite_differences(x in flight_state(), full in any::<bool>(), raw in any::<bool>()) {
        let quad = Quadrotor::hummingbird();
        let mut scene = World::new(ForestConfig { seed: 1, ..ForestConfig::default() }).unwrap();
        scene.advance(&nalgebra::Vector3::new(x[0], 0.0, 1.0));
        let layout = if raw { FullStateLayout::Raw } else { FullStateLayout::TrackRelative };
        let kind = if full {
            ObservationKind::FullState(LocalMapConfig { state: layout, ..LocalMapConfig::default() })
        } else {
            ObservationKind::Sensor(SensorConfig::Laser(LaserConfig::default()))
        };
        let o = QuadrotorObservation::new(&kind, 0, ProprioceptiveNoise::default()).unwrap();
        let p = o.proprioceptive_dim();
        prop_assert_eq!(p, if full { layout.dim() } else { 10 });
        let j = o.state_jacobian(&x);
        let h = 1e-6;
        for k in 0..12 {
            let mut d = SVector::<f64, 12>::zeros();
            d[k] = h;
            let plus = observe(&o, &scene, &quad.integrate(&x, &d));
            let minus = observe(&o, &scene, &quad.integrate(&x, &(-d)));
            for r in 0..p {
                let fd = (plus[r] - minus[r]) / (2.0 * h);
                prop_assert!((fd - j[(r, k)]).abs() < 1e-5, "d o[{}] / d dx[{}]: {} vs {}", r, k, j[(r, k)], fd);
            }
        }
        prop_assert!(j.rows(p, 13 - p).iter().all(|v| *v == 0.0));
    }
}

#[test]
fn laser_and_camera_observations_have_the_paper_sizes() {
    let laser = QuadrotorObservation::new(
        &ObservationKind::Sensor(SensorConfig::Laser(LaserConfig::default())),
        0,
        ProprioceptiveNoise::default(),
    )
    .unwrap();
    assert_eq!(laser.dim(), 40);
    let camera = QuadrotorObservation::new(
        &ObservationKind::Sensor(SensorConfig::Camera(Default::default())),
        2,
        ProprioceptiveNoise::default(),
    )
    .unwrap();
    assert_eq!(camera.dim(), 112);
}

#[test]
fn the_full_state_variants_have_their_layout_and_frame() {
    let mut scene = World::new(ForestConfig {
        seed: 3,
        ..ForestConfig::default()
    })
    .unwrap();
    let p = nalgebra::Vector3::new(20.0, 1.0, 1.2);
    scene.advance(&p);
    let at = |yaw: f64| {
        let q = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let v = nalgebra::Vector3::new(2.0, 0.0, 0.0);
        plato_dynamics::quadrotor::state_from_parts(&p, &q, &v, &nalgebra::Vector3::zeros())
    };
    let full = |frame, state| {
        let m = LocalMapConfig {
            frame,
            state,
            ..LocalMapConfig::default()
        };
        QuadrotorObservation::new(
            &ObservationKind::FullState(m),
            0,
            ProprioceptiveNoise::default(),
        )
        .unwrap()
    };
    // The raw state: position, orientation, velocity, angular velocity.
    let raw = full(MapFrame::World, FullStateLayout::Raw);
    assert_eq!(raw.dim(), 13 + 49);
    let o = observe(&raw, &scene, &at(0.3));
    assert_eq!(&o[..3], p.as_slice());
    assert_eq!(&o[7..10], &[2.0, 0.0, 0.0]);
    // A world-aligned map does not turn with the vehicle; a heading map does.
    let map = |frame, yaw| {
        observe(
            &full(frame, FullStateLayout::TrackRelative),
            &scene,
            &at(yaw),
        )[12..]
            .to_vec()
    };
    assert_eq!(map(MapFrame::World, 0.0), map(MapFrame::World, 0.7));
    assert_ne!(map(MapFrame::Heading, 0.0), map(MapFrame::Heading, 0.7));
    assert_eq!(map(MapFrame::World, 0.0), map(MapFrame::Heading, 0.0));
}
