//! Observations: layout and the Jacobian of their state-determined part.

use nalgebra::SVector;
use plato_dynamics::{Dynamics, Quadrotor};
use plato_quadrotor::{LocalMapConfig, ObservationKind, QuadrotorObservation};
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
    fn state_jacobian_matches_finite_differences(x in flight_state(), full in any::<bool>()) {
        let quad = Quadrotor::hummingbird();
        let mut scene = World::new(ForestConfig { seed: 1, ..ForestConfig::default() }).unwrap();
        scene.advance(&nalgebra::Vector3::new(x[0], 0.0, 1.0));
        let kind = if full {
            ObservationKind::FullState(LocalMapConfig::default())
        } else {
            ObservationKind::Sensor(SensorConfig::Laser(LaserConfig::default()))
        };
        let o = QuadrotorObservation::new(&kind, 0, ProprioceptiveNoise::default()).unwrap();
        let p = o.proprioceptive_dim();
        prop_assert_eq!(p, if full { 12 } else { 10 });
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
        prop_assert!(j.rows(p, 12 - p).iter().all(|v| *v == 0.0));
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
