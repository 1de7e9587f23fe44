//! Sensors (laser fan, camera); the observation builder that puts a
//! reading after the proprioception is [`crate::ObservationBuilder`].
//!
//! Body frame: x forward, y left, z up; the sensors sit at the vehicle's
//! centre. World frame: z up (see [`crate::Scene`]). The sensors need only
//! the geometric core ([`Geometry`]), so they read any implementation of
//! it, and they refuse (with [`WorldError::BeyondCoverage`]) to cast a ray
//! that leaves the region the geometry covers ([`Geometry::coverage`]: a
//! streamed world's window) instead of silently missing obstacles there.

use nalgebra::{UnitQuaternion, Vector3};
use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::coverage::Coverage;
use crate::error::{WorldError, check_non_negative, check_range};
use crate::ray::{Ray, RayFan, RayHit};
use crate::scene::Geometry;

/// A sensor that writes `dim()` values per reading.
///
/// Object safe: usable as `&dyn Sensor` / `Box<dyn Sensor>`.
pub trait Sensor {
    /// Number of values written by [`Sensor::sense`].
    fn dim(&self) -> usize;

    /// Largest distance (m) from the sensor at which it queries the
    /// geometry (the length of its rays); 0 for a sensor that does not
    /// query it. With a streamed world,
    /// [`StreamingConfig::check_sensor_range`](crate::StreamingConfig::check_sensor_range)
    /// of this value guarantees complete readings in every orientation.
    fn max_range(&self) -> f64;

    /// Reads `geometry` from the vehicle pose (`position` in the world
    /// frame, m; `orientation` rotates body vectors into the world frame)
    /// and writes `dim()` values into `out[..dim()]` (a shorter `out`
    /// receives a prefix). Noise is drawn from `rng` only when its sigma is
    /// positive.
    ///
    /// # Errors
    /// [`WorldError::BeyondCoverage`] when a ray segment (the full range,
    /// from this pose) leaves [`Geometry::coverage`], e.g. a streamed world
    /// not advanced to `position` or a window shorter than the range in the
    /// direction looked at. `out` may then be partly written and `rng`
    /// partly used. A non-finite position is not checked: its rays keep
    /// the geometry's fallback for non-finite input (the crate's worlds:
    /// no hit, so the laser reads its range and the camera the sky).
    fn sense(
        &self,
        geometry: &dyn Geometry,
        position: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError>;
}

impl<S: Sensor + ?Sized> Sensor for Box<S> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn max_range(&self) -> f64 {
        (**self).max_range()
    }
    fn sense(
        &self,
        geometry: &dyn Geometry,
        position: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError> {
        (**self).sense(geometry, position, orientation, rng, out)
    }
}

/// Rays cast per [`Geometry::cast_rays`] call by the sensors (stack buffers).
const RAY_CHUNK: usize = 128;

/// A draw of `N(0, sigma²)` from `rng` (0 without drawing when `sigma ≤ 0`):
/// the noise of every sensor and of the proprioceptive observation.
#[inline]
pub fn gaussian(rng: &mut dyn RngCore, sigma: f64) -> f64 {
    if sigma > 0.0 {
        let z: f64 = StandardNormal.sample(rng);
        sigma * z
    } else {
        0.0
    }
}

/// Laser range finder parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LaserConfig {
    /// Number of beams, default 30, allowed [1, 4096].
    pub beams: usize,
    /// Angular width of the horizontal fan (rad), default pi (180°),
    /// allowed (0, 2 pi]; centred on body +x.
    pub field_of_view: f64,
    /// Maximum range (m), default 5, allowed (0, 1e3]; no hit reads `range`.
    pub range: f64,
    /// Standard deviation of additive Gaussian range noise (m), default 0,
    /// allowed [0, inf); readings are clamped to `[0, range]` after noise.
    pub noise_sigma: f64,
}

impl Default for LaserConfig {
    fn default() -> Self {
        Self {
            beams: 30,
            field_of_view: std::f64::consts::PI,
            range: 5.0,
            noise_sigma: 0.0,
        }
    }
}

/// A horizontal fan of beams in the body x–y plane.
///
/// Beam `i` points at azimuth `-fov/2 + i fov/(beams-1)` (counter-clockwise
/// from body +x, so beam 0 looks right, the last beam left; a single beam
/// looks straight ahead). Values are ranges in metres.
#[derive(Debug, Clone)]
pub struct Laser {
    config: LaserConfig,
    directions: Vec<Vector3<f64>>,
}

impl Laser {
    /// Validates `config` and precomputes the beam directions.
    pub fn new(config: LaserConfig) -> Result<Self, WorldError> {
        if config.beams == 0 || config.beams > 4096 {
            return Err(WorldError::InvalidParameter {
                field: "LaserConfig::beams",
                value: config.beams as f64,
                allowed: "[1, 4096]".into(),
            });
        }
        check_range(
            "LaserConfig::field_of_view",
            config.field_of_view,
            0.0,
            std::f64::consts::TAU,
            true,
            "(0, 2 pi] rad",
        )?;
        check_range(
            "LaserConfig::range",
            config.range,
            0.0,
            1e3,
            true,
            "(0, 1e3] m",
        )?;
        check_non_negative("LaserConfig::noise_sigma", config.noise_sigma, "[0, inf) m")?;
        let n = config.beams;
        let directions = (0..n)
            .map(|i| {
                let a = if n == 1 {
                    0.0
                } else {
                    -0.5 * config.field_of_view + i as f64 * config.field_of_view / (n - 1) as f64
                };
                Vector3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        Ok(Self { config, directions })
    }

    /// The configuration.
    pub fn config(&self) -> &LaserConfig {
        &self.config
    }

    /// Beam directions in the body frame (unit vectors).
    pub fn directions(&self) -> &[Vector3<f64>] {
        &self.directions
    }
}

impl Sensor for Laser {
    fn dim(&self) -> usize {
        self.config.beams
    }

    fn max_range(&self) -> f64 {
        self.config.range
    }

    fn sense(
        &self,
        geometry: &dyn Geometry,
        position: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError> {
        let range = self.config.range;
        cast_fan(
            geometry,
            Fan {
                field: "LaserConfig::range",
                position,
                orientation,
                directions: &self.directions,
                range,
            },
            out,
            &mut |hit, _| {
                let r = hit.map_or(range, |h| h.distance) + gaussian(rng, self.config.noise_sigma);
                if r.is_finite() {
                    r.clamp(0.0, range)
                } else {
                    range
                }
            },
        )
    }
}

/// Camera parameters. Luminance values are in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CameraConfig {
    /// Image rows, default 5, allowed [1, 1024].
    pub rows: usize,
    /// Image columns, default 20, allowed [1, 1024].
    pub cols: usize,
    /// Horizontal field of view (rad), default 100° (1.745), allowed (0, pi].
    pub horizontal_fov: f64,
    /// Vertical field of view (rad), default 25° (0.436, square 5° pixels
    /// at the defaults), allowed (0, pi).
    pub vertical_fov: f64,
    /// Downward tilt of the optical axis from body +x (rad), default 0,
    /// allowed [-pi/2, pi/2].
    pub pitch_down: f64,
    /// Maximum ray length (m), default 20, allowed (0, 1e3]; beyond it the
    /// pixel shows the sky value.
    pub range: f64,
    /// Distance fog scale (m), default 8, allowed (0, inf): a hit at distance
    /// d is blended toward `sky` with weight `(1 - e^(-d/fog)) / (1 - e^(-range/fog))`.
    pub fog_distance: f64,
    /// Luminance of the sky / fog, default 0.9, allowed [0, 1].
    pub sky: f64,
    /// Albedo of obstacles, default 0.55, allowed [0, 1].
    pub obstacle_albedo: f64,
    /// Albedo of the ground, default 0.35, allowed [0, 1].
    pub ground_albedo: f64,
    /// Ambient light fraction, default 0.3, allowed [0, 1].
    pub ambient: f64,
    /// Direction toward the light (world frame, normalised internally),
    /// default (-0.4, 0.3, 0.866).
    pub light_direction: [f64; 3],
    /// Standard deviation of additive Gaussian luminance noise, default
    /// 0.01, allowed [0, inf); pixels are clamped to [0, 1] after noise.
    pub noise_sigma: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            rows: 5,
            cols: 20,
            horizontal_fov: 100f64.to_radians(),
            vertical_fov: 25f64.to_radians(),
            pitch_down: 0.0,
            range: 20.0,
            fog_distance: 8.0,
            sky: 0.9,
            obstacle_albedo: 0.55,
            ground_albedo: 0.35,
            ambient: 0.3,
            light_direction: [-0.4, 0.3, 0.866],
            noise_sigma: 0.01,
        }
    }
}

/// A low-resolution grayscale camera rendered by ray casting.
///
/// Pixel `(r, c)` (row 0 at the top, column 0 at the left) is written at
/// index `r * cols + c` (row-major). Its ray has elevation
/// `vfov/2 - (r + 1/2) vfov/rows - pitch_down` and azimuth
/// `hfov/2 - (c + 1/2) hfov/cols` (equiangular pixels; positive azimuth is
/// to the left). The value is Lambertian shading of the hit,
/// `albedo (ambient + (1 - ambient) max(0, n . l))`, blended toward the sky
/// value by distance fog (see [`CameraConfig::fog_distance`]); rays that hit
/// nothing within `range` read `sky`. Then noise and clamping to [0, 1].
#[derive(Debug, Clone)]
pub struct Camera {
    config: CameraConfig,
    directions: Vec<Vector3<f64>>,
    light: Vector3<f64>,
    fog_norm: f64,
}

impl CameraConfig {
    /// Validates every field (see the field docs for the ranges; the light
    /// direction must be a non-zero finite vector).
    pub fn validate(&self) -> Result<(), WorldError> {
        for (field, v) in [
            ("CameraConfig::rows", self.rows),
            ("CameraConfig::cols", self.cols),
        ] {
            if v == 0 || v > 1024 {
                return Err(WorldError::InvalidParameter {
                    field,
                    value: v as f64,
                    allowed: "[1, 1024]".into(),
                });
            }
        }
        use std::f64::consts::{FRAC_PI_2, PI};
        check_range(
            "CameraConfig::horizontal_fov",
            self.horizontal_fov,
            0.0,
            PI,
            true,
            "(0, pi] rad",
        )?;
        if !(self.vertical_fov > 0.0 && self.vertical_fov < PI) {
            return Err(WorldError::InvalidParameter {
                field: "CameraConfig::vertical_fov",
                value: self.vertical_fov,
                allowed: "(0, pi) rad".into(),
            });
        }
        check_range(
            "CameraConfig::pitch_down",
            self.pitch_down,
            -FRAC_PI_2,
            FRAC_PI_2,
            false,
            "[-pi/2, pi/2] rad",
        )?;
        check_range(
            "CameraConfig::range",
            self.range,
            0.0,
            1e3,
            true,
            "(0, 1e3] m",
        )?;
        check_range(
            "CameraConfig::fog_distance",
            self.fog_distance,
            0.0,
            f64::MAX,
            true,
            "(0, inf) m",
        )?;
        for (field, v) in [
            ("CameraConfig::sky", self.sky),
            ("CameraConfig::obstacle_albedo", self.obstacle_albedo),
            ("CameraConfig::ground_albedo", self.ground_albedo),
            ("CameraConfig::ambient", self.ambient),
        ] {
            check_range(field, v, 0.0, 1.0, false, "[0, 1]")?;
        }
        check_non_negative("CameraConfig::noise_sigma", self.noise_sigma, "[0, inf)")?;
        let ln = Vector3::from(self.light_direction).norm();
        if !(ln.is_finite() && ln > 0.0) {
            return Err(WorldError::InvalidParameter {
                field: "CameraConfig::light_direction",
                value: ln,
                allowed: "non-zero finite vector (norm in (0, inf))".into(),
            });
        }
        Ok(())
    }

    /// Pixel ray directions in the body frame, row-major (see [`Camera`]).
    fn pixel_directions(&self) -> Vec<Vector3<f64>> {
        let (rows, cols) = (self.rows, self.cols);
        let mut directions = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            let el = 0.5 * self.vertical_fov
                - (r as f64 + 0.5) * self.vertical_fov / rows as f64
                - self.pitch_down;
            for c in 0..cols {
                let az = 0.5 * self.horizontal_fov
                    - (c as f64 + 0.5) * self.horizontal_fov / cols as f64;
                directions.push(Vector3::new(
                    el.cos() * az.cos(),
                    el.cos() * az.sin(),
                    el.sin(),
                ));
            }
        }
        directions
    }
}

impl Camera {
    /// Validates `config` ([`CameraConfig::validate`]) and precomputes the
    /// pixel rays.
    pub fn new(config: CameraConfig) -> Result<Self, WorldError> {
        config.validate()?;
        let l = Vector3::from(config.light_direction);
        let ln = l.norm();
        let fog_norm = 1.0 - (-config.range / config.fog_distance).exp();
        Ok(Self {
            config,
            directions: config.pixel_directions(),
            light: l / ln,
            fog_norm,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Pixel ray directions in the body frame, row-major.
    pub fn directions(&self) -> &[Vector3<f64>] {
        &self.directions
    }

    /// Noise-free luminance of a hit at `distance` (m) with world `normal`
    /// on a surface of `albedo`.
    pub fn shade(&self, distance: f64, normal: &Vector3<f64>, albedo: f64) -> f64 {
        let c = &self.config;
        let lambert = c.ambient + (1.0 - c.ambient) * normal.dot(&self.light).max(0.0);
        let surface = albedo * lambert;
        let fog = ((1.0 - (-distance / c.fog_distance).exp()) / self.fog_norm).clamp(0.0, 1.0);
        surface * (1.0 - fog) + c.sky * fog
    }
}

impl Sensor for Camera {
    fn dim(&self) -> usize {
        self.config.rows * self.config.cols
    }

    fn max_range(&self) -> f64 {
        self.config.range
    }

    fn sense(
        &self,
        geometry: &dyn Geometry,
        position: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError> {
        let c = &self.config;
        cast_fan(
            geometry,
            Fan {
                field: "CameraConfig::range",
                position,
                orientation,
                directions: &self.directions,
                range: c.range,
            },
            out,
            &mut |hit, w| {
                let v = match hit {
                    Some(hit) => {
                        // Ground hits have normal +z at z = 0.
                        let p = position + w * hit.distance;
                        let ground = hit.normal.z > 0.999_999 && p.z.abs() < 1e-6;
                        let albedo = if ground {
                            c.ground_albedo
                        } else {
                            c.obstacle_albedo
                        };
                        self.shade(hit.distance, &hit.normal, albedo)
                    }
                    None => c.sky,
                };
                let v = v + gaussian(rng, c.noise_sigma);
                if v.is_finite() {
                    v.clamp(0.0, 1.0)
                } else {
                    c.sky
                }
            },
        )
    }
}

/// A body-frame ray fan placed at a pose.
struct Fan<'a> {
    /// The sensor's range field, named by [`WorldError::BeyondCoverage`].
    field: &'static str,
    position: &'a Vector3<f64>,
    orientation: &'a UnitQuaternion<f64>,
    directions: &'a [Vector3<f64>],
    range: f64,
}

impl Fan<'_> {
    /// Largest ray length (m) keeping every ray segment of the fan inside
    /// `coverage` (0 when the origin is outside it). Error path only.
    fn allowed_range(&self, coverage: &Coverage) -> f64 {
        self.directions
            .iter()
            .map(|d| coverage.reach(&Ray::new(*self.position, self.orientation * d, self.range)))
            .fold(self.range, f64::min)
    }

    fn beyond_coverage(&self, coverage: &Coverage) -> WorldError {
        WorldError::BeyondCoverage {
            field: self.field,
            value: self.range,
            allowed: self.allowed_range(coverage),
        }
    }
}

/// Casts the fan (body-frame directions rotated into the world by the
/// orientation) from its position in batches of `RAY_CHUNK` (stack buffers,
/// no allocation) and writes `reading(hit, world_direction)` of ray `i`
/// into `out[i]`. Each batch is first checked against
/// [`Geometry::coverage`]: every ray segment of full range must lie inside
/// it ([`Coverage::contains_ray`]).
fn cast_fan(
    geometry: &dyn Geometry,
    fan: Fan<'_>,
    out: &mut [f64],
    reading: &mut dyn FnMut(Option<&RayHit>, &Vector3<f64>) -> f64,
) -> Result<(), WorldError> {
    let coverage = geometry.coverage();
    let position = fan.position;
    // Non-finite positions keep the queries' documented fallbacks.
    let check = position.iter().all(|v| v.is_finite());
    if check && !coverage.contains(position) {
        return Err(fan.beyond_coverage(&coverage));
    }
    let mut world = [Vector3::zeros(); RAY_CHUNK];
    let mut hits = [None; RAY_CHUNK];
    for (dirs, outs) in fan
        .directions
        .chunks(RAY_CHUNK)
        .zip(out.chunks_mut(RAY_CHUNK))
    {
        let n = dirs.len().min(outs.len());
        let mut leaves = false;
        for (w, d) in world.iter_mut().zip(&dirs[..n]) {
            *w = fan.orientation * d;
            leaves |= check && !coverage.contains(&(position + *w * fan.range));
        }
        if leaves {
            return Err(fan.beyond_coverage(&coverage));
        }
        let rays = RayFan::new(*position, &world[..n], fan.range);
        geometry.cast_rays(&rays, &mut hits[..n]);
        for ((o, h), w) in outs.iter_mut().zip(&hits[..n]).zip(&world[..n]) {
            *o = reading(h.as_ref(), w);
        }
    }
    Ok(())
}

/// Configuration of either sensor (serde-friendly).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SensorConfig {
    /// A laser fan.
    Laser(LaserConfig),
    /// A camera.
    Camera(CameraConfig),
}

/// Either sensor, as one type.
#[derive(Debug, Clone)]
pub enum AnySensor {
    /// A laser fan.
    Laser(Laser),
    /// A camera.
    Camera(Camera),
}

impl SensorConfig {
    /// Validates and builds the sensor.
    pub fn build(&self) -> Result<AnySensor, WorldError> {
        Ok(match self {
            SensorConfig::Laser(c) => AnySensor::Laser(Laser::new(*c)?),
            SensorConfig::Camera(c) => AnySensor::Camera(Camera::new(*c)?),
        })
    }
}

impl Sensor for AnySensor {
    fn dim(&self) -> usize {
        match self {
            AnySensor::Laser(s) => s.dim(),
            AnySensor::Camera(s) => s.dim(),
        }
    }
    fn max_range(&self) -> f64 {
        match self {
            AnySensor::Laser(s) => s.max_range(),
            AnySensor::Camera(s) => s.max_range(),
        }
    }
    fn sense(
        &self,
        geometry: &dyn Geometry,
        position: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        rng: &mut dyn RngCore,
        out: &mut [f64],
    ) -> Result<(), WorldError> {
        match self {
            AnySensor::Laser(s) => s.sense(geometry, position, orientation, rng, out),
            AnySensor::Camera(s) => s.sense(geometry, position, orientation, rng, out),
        }
    }
}
