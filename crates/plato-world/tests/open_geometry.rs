//! The geometric core is open: user-defined shapes (not the crate's
//! obstacle types: vertical planes, any parry3d shape) implement
//! [`Geometry`] in a few lines and are read by the laser, the camera and the
//! observation builder.

use nalgebra::{UnitQuaternion, Vector3};
use plato_world::prelude::*;
use plato_world::{
    Camera, CameraConfig, Coverage, ForestConfig, Kinematics, Laser, LaserConfig,
    ObservationBuilder, Proprioception, Ray, RayFan, RayHit, SignedDistance, World,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Infinitely large, infinitely thin vertical planes `x = c` (m), no
/// ground: the whole implementation is the two required methods.
struct Planes(Vec<f64>);

impl Geometry for Planes {
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        let mut best = SignedDistance {
            distance: f64::INFINITY,
            gradient: Vector3::x(),
        };
        for &c in &self.0 {
            let d = (centre.x - c).abs() - radius;
            if d < best.distance {
                let side = if centre.x >= c { 1.0 } else { -1.0 };
                best = SignedDistance {
                    distance: d,
                    gradient: Vector3::new(side, 0.0, 0.0),
                };
            }
        }
        best
    }

    fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        let (origin, direction) = (&ray.origin, &ray.direction);
        let mut best: Option<RayHit> = None;
        for &c in &self.0 {
            if direction.x == 0.0 {
                continue;
            }
            let t = (c - origin.x) / direction.x;
            if (0.0..=ray.max_distance).contains(&t) && best.is_none_or(|h| t < h.distance) {
                best = Some(RayHit {
                    distance: t,
                    normal: Vector3::new(-direction.x.signum(), 0.0, 0.0),
                });
            }
        }
        best
    }
}

/// Analytic laser reading of beam `body` (body frame) at `position` /
/// `orientation` among `planes`, for a laser of `range` m.
fn expected_range(
    planes: &[f64],
    position: &Vector3<f64>,
    orientation: &UnitQuaternion<f64>,
    body: &Vector3<f64>,
    range: f64,
) -> f64 {
    let w = orientation * body;
    planes
        .iter()
        .filter(|_| w.x != 0.0)
        .map(|&c| (c - position.x) / w.x)
        .filter(|t| (0.0..=range).contains(t))
        .fold(range, f64::min)
}

#[test]
fn laser_reads_a_user_defined_geometry() {
    let planes = Planes(vec![-3.0, 2.0, 4.5]);
    let p = Vector3::new(0.25, -1.0, 1.0);
    for (fov, beams, yaw) in [
        (std::f64::consts::PI, 30, 0.0),
        (std::f64::consts::TAU, 72, 0.4),
        (1.0, 5, -2.5),
    ] {
        let config = LaserConfig {
            beams,
            field_of_view: fov,
            range: 5.0,
            noise_sigma: 0.0,
        };
        let laser = Laser::new(config).unwrap();
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let mut out = vec![f64::NAN; beams];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        laser.sense(&planes, &p, &q, &mut rng, &mut out).unwrap();
        let mut hits = 0;
        for (r, d) in out.iter().zip(laser.directions()) {
            let e = expected_range(&planes.0, &p, &q, d, 5.0);
            assert_eq!(*r, e, "fov {fov} yaw {yaw} beam {d:?}");
            hits += usize::from(e < 5.0);
        }
        assert!(hits > 0, "fov {fov}: some beam hits a plane");
    }
    // Straight ahead the plane x = 2 is 1.75 m away.
    let one = Laser::new(LaserConfig {
        beams: 1,
        ..Default::default()
    })
    .unwrap();
    let mut r = [0.0];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    one.sense(&planes, &p, &UnitQuaternion::identity(), &mut rng, &mut r)
        .unwrap();
    assert_eq!(r, [1.75]);
}

#[test]
fn defaults_of_the_core_follow_the_required_methods() {
    let planes = Planes(vec![2.0]);
    // `collides` from the signed distance (touching counts).
    assert!(planes.collides(&Vector3::new(1.5, 0.0, 0.0), 0.6));
    assert!(planes.collides(&Vector3::new(1.5, 0.0, 0.0), 0.5));
    assert!(!planes.collides(&Vector3::new(1.5, 0.0, 0.0), 0.4));
    // A NaN distance reads as a collision, never as free space.
    struct Undefined;
    impl Geometry for Undefined {
        fn signed_distance(&self, _: &Vector3<f64>, _: f64) -> SignedDistance {
            SignedDistance {
                distance: f64::NAN,
                gradient: Vector3::z(),
            }
        }
        fn cast_ray(&self, _: &Ray) -> Option<RayHit> {
            None
        }
    }
    assert!(Undefined.collides(&Vector3::zeros(), 0.1));
    // `cast_rays` loops over `cast_ray`.
    let o = Vector3::new(0.0, 0.0, 1.0);
    let dirs: Vec<_> = (0..16)
        .map(|i| {
            let a = i as f64 * 0.4;
            Vector3::new(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let mut hits = vec![None; dirs.len()];
    planes.cast_rays(&RayFan::new(o, &dirs, 10.0), &mut hits);
    for (d, h) in dirs.iter().zip(&hits) {
        assert_eq!(*h, planes.cast_ray(&Ray::new(o, *d, 10.0)));
    }
    // Coverage: all of space.
    let Coverage { lo, hi } = planes.coverage();
    assert!(lo.iter().all(|&v| v == f64::NEG_INFINITY));
    assert!(hi.iter().all(|&v| v == f64::INFINITY));
    assert_eq!(planes.coverage(), Coverage::everywhere());
}

#[test]
fn camera_and_observations_read_a_user_defined_geometry() {
    let planes = Planes(vec![6.0]);
    let camera = Camera::new(CameraConfig {
        noise_sigma: 0.0,
        ..Default::default()
    })
    .unwrap();
    let obs = ObservationBuilder::new(camera);
    let state = Kinematics {
        position: Vector3::new(0.0, 0.0, 1.5),
        orientation: UnitQuaternion::identity(),
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    };
    let mut out = vec![0.0; obs.dim()];
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    obs.build(&planes, &state, &[], &mut rng, &mut out).unwrap();
    // Every pixel looks forward, so every ray meets the plane within 20 m:
    // the shading of a hit at the analytic distance with normal -x.
    let cam = obs.sensor();
    for (v, d) in out[Proprioception::DIM..].iter().zip(cam.directions()) {
        let t = 6.0 / d.x;
        let expected = cam.shade(t, &-Vector3::x(), cam.config().obstacle_albedo);
        assert_eq!(*v, expected);
    }
}

/// Generic code over the core accepts the crate's worlds and user shapes
/// alike; a scene's `&dyn Scene` / `Box<dyn Scene + Send + Sync>` coerce
/// to `&dyn Geometry` and call every trait's methods.
#[test]
fn worlds_and_user_shapes_share_the_core() {
    fn ahead<G: Geometry + ?Sized>(g: &G, p: &Vector3<f64>) -> f64 {
        g.cast_ray(&Ray::new(*p, Vector3::x(), 50.0))
            .map_or(50.0, |h| h.distance)
    }
    fn scan(g: &dyn Geometry, p: &Vector3<f64>) -> Vec<f64> {
        let laser = Laser::new(LaserConfig::default()).unwrap();
        let mut out = vec![0.0; 30];
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        laser
            .sense(g, p, &UnitQuaternion::identity(), &mut rng, &mut out)
            .unwrap();
        out
    }
    let p = Vector3::new(1.0, 0.0, 1.5);
    assert_eq!(ahead(&Planes(vec![3.0]), &p), 2.0);
    let mut boxed: Box<dyn Scene + Send + Sync> =
        Box::new(World::new(ForestConfig::default()).unwrap());
    boxed.advance(&p);
    let scene: &dyn Scene = boxed.as_ref();
    let window = scene.window();
    assert!(window.x_min <= p.x && p.x <= window.x_max && !scene.obstacles().is_empty());
    assert!(scene.coverage().contains(&p));
    assert!(ahead(scene, &p) < 50.0);
    let geometry: &dyn Geometry = scene;
    assert_eq!(scan(geometry, &p), scan(scene, &p));
    // Beam 15 of the default fan points at azimuth pi/58.
    let r = scan(&Planes(vec![3.0]), &p)[15];
    assert!((r - 2.0 / (std::f64::consts::PI / 58.0).cos()).abs() < 1e-12);
}

/// Any parry3d shape (here a box) at a pose, in `f32` as parry computes.
struct Parry {
    shape: Box<dyn parry3d::shape::Shape>,
    pose: parry3d::math::Pose,
}

fn to_f32(v: &Vector3<f64>) -> parry3d::math::Vec3 {
    parry3d::math::Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

fn to_f64(v: parry3d::math::Vec3) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

impl Geometry for Parry {
    fn signed_distance(&self, centre: &Vector3<f64>, radius: f64) -> SignedDistance {
        let p = to_f32(centre);
        let proj = self.shape.project_point(&self.pose, p, false);
        let away = if proj.is_inside {
            proj.point - p
        } else {
            p - proj.point
        };
        let d = away.length() as f64;
        SignedDistance {
            distance: if proj.is_inside { -d } else { d } - radius,
            gradient: to_f64(away.normalize_or_zero()),
        }
    }

    fn cast_ray(&self, ray: &Ray) -> Option<RayHit> {
        let parry_ray = parry3d::query::Ray::new(to_f32(&ray.origin), to_f32(&ray.direction));
        self.shape
            .cast_ray_and_get_normal(&self.pose, &parry_ray, ray.max_distance as f32, true)
            .map(|h| RayHit {
                distance: h.time_of_impact as f64,
                normal: to_f64(h.normal),
            })
    }
}

#[test]
fn parry3d_shapes_are_geometries() {
    let block = Parry {
        shape: Box::new(parry3d::shape::Cuboid::new(parry3d::math::Vec3::new(
            0.5, 2.0, 1.0,
        ))),
        pose: parry3d::math::Pose::translation(4.0, 0.0, 1.0),
    };
    let p = Vector3::new(0.0, 0.0, 1.0);
    let sd = block.signed_distance(&p, 0.25);
    assert!((sd.distance - 3.25).abs() < 1e-6 && (sd.gradient + Vector3::x()).norm() < 1e-6);
    assert!(block.collides(&Vector3::new(3.0, 0.0, 1.0), 0.6));
    assert!(!block.collides(&Vector3::new(3.0, 0.0, 1.0), 0.4));
    let laser = Laser::new(LaserConfig {
        beams: 3,
        field_of_view: 0.2,
        ..Default::default()
    })
    .unwrap();
    let mut ranges = [0.0; 3];
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    laser
        .sense(
            &block,
            &p,
            &UnitQuaternion::identity(),
            &mut rng,
            &mut ranges,
        )
        .unwrap();
    // The face x = 3.5 at azimuths -0.1, 0, 0.1 rad.
    for (r, a) in ranges.iter().zip([-0.1f64, 0.0, 0.1]) {
        assert!((r - 3.5 / a.cos()).abs() < 1e-5, "{r} at {a}");
    }
}
