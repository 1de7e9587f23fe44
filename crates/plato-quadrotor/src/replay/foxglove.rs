//! The messages of a replay as JSON, with their JSON schemas: Foxglove's
//! well-known schemas (`foxglove.FrameTransform`, `foxglove.PoseInFrame`,
//! `foxglove.LaserScan`, `foxglove.RawImage`, `foxglove.SceneUpdate`;
//! only the fields written here are described) and the replay's own
//! (`plato.RotorSpeeds`, `plato.FlightOutcome`). Units: metres, radians,
//! rad/s; quaternions rotate body vectors into the parent frame.

use nalgebra::{UnitQuaternion, Vector3};
use plato_world::Obstacle;
use serde_json::{Value, json};

/// The world frame (z up, metres; the track runs along +x).
pub(crate) const WORLD_FRAME: &str = "world";
/// The vehicle's body frame (x forward, y left, z up).
pub(crate) const BODY_FRAME: &str = "body";

fn number() -> Value {
    json!({ "type": "number" })
}

fn object(title: &str, properties: Value) -> Value {
    json!({ "title": title, "type": "object", "properties": properties })
}

fn array(items: Value) -> Value {
    json!({ "type": "array", "items": items })
}

fn time_schema() -> Value {
    object(
        "time",
        json!({
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 },
        }),
    )
}

fn vector3_schema() -> Value {
    object(
        "foxglove.Vector3",
        json!({ "x": number(), "y": number(), "z": number() }),
    )
}

fn quaternion_schema() -> Value {
    object(
        "foxglove.Quaternion",
        json!({ "x": number(), "y": number(), "z": number(), "w": number() }),
    )
}

fn pose_schema() -> Value {
    object(
        "foxglove.Pose",
        json!({ "position": vector3_schema(), "orientation": quaternion_schema() }),
    )
}

fn color_schema() -> Value {
    object(
        "foxglove.Color",
        json!({ "r": number(), "g": number(), "b": number(), "a": number() }),
    )
}

/// `foxglove.FrameTransform`: the pose of a child frame in its parent.
pub(crate) fn frame_transform_schema() -> Value {
    object(
        "foxglove.FrameTransform",
        json!({
            "timestamp": time_schema(),
            "parent_frame_id": { "type": "string" },
            "child_frame_id": { "type": "string" },
            "translation": vector3_schema(),
            "rotation": quaternion_schema(),
        }),
    )
}

/// `foxglove.PoseInFrame`: a timestamped pose in a frame.
pub(crate) fn pose_in_frame_schema() -> Value {
    object(
        "foxglove.PoseInFrame",
        json!({
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "pose": pose_schema(),
        }),
    )
}

/// `foxglove.LaserScan`: a planar fan of ranges (m) at equally spaced
/// bearings (rad, counter-clockwise about z from +x).
pub(crate) fn laser_scan_schema() -> Value {
    object(
        "foxglove.LaserScan",
        json!({
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "pose": pose_schema(),
            "start_angle": number(),
            "end_angle": number(),
            "ranges": array(number()),
            "intensities": array(number()),
        }),
    )
}

/// `foxglove.RawImage`: an uncompressed image (`data` base64 in JSON).
pub(crate) fn raw_image_schema() -> Value {
    object(
        "foxglove.RawImage",
        json!({
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "width": { "type": "integer", "minimum": 0 },
            "height": { "type": "integer", "minimum": 0 },
            "encoding": { "type": "string" },
            "step": { "type": "integer", "minimum": 0 },
            "data": { "type": "string", "contentEncoding": "base64" },
        }),
    )
}

/// `foxglove.SceneUpdate` with entities of cubes, cylinders and lines.
pub(crate) fn scene_update_schema() -> Value {
    let cube = object(
        "foxglove.CubePrimitive",
        json!({ "pose": pose_schema(), "size": vector3_schema(), "color": color_schema() }),
    );
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        json!({
            "pose": pose_schema(),
            "size": vector3_schema(),
            "bottom_scale": number(),
            "top_scale": number(),
            "color": color_schema(),
        }),
    );
    let line = object(
        "foxglove.LinePrimitive",
        json!({
            "type": { "type": "integer", "description": "0 line strip, 1 loop, 2 list" },
            "pose": pose_schema(),
            "thickness": number(),
            "scale_invariant": { "type": "boolean" },
            "points": array(vector3_schema()),
            "color": color_schema(),
        }),
    );
    let entity = object(
        "foxglove.SceneEntity",
        json!({
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "id": { "type": "string" },
            "lifetime": time_schema(),
            "frame_locked": { "type": "boolean" },
            "cubes": array(cube),
            "cylinders": array(cylinder),
            "lines": array(line),
        }),
    );
    object(
        "foxglove.SceneUpdate",
        json!({ "deletions": array(json!({ "type": "object" })), "entities": array(entity) }),
    )
}

/// `plato.RotorSpeeds`: the four rotor speeds (rad/s) of one control step.
pub(crate) fn rotor_speeds_schema() -> Value {
    object(
        "plato.RotorSpeeds",
        json!({
            "timestamp": time_schema(),
            "step": { "type": "integer", "minimum": 0 },
            "time_s": number(),
            "rotor_speeds_rad_s": array(number()),
            "gap_to_learner_rad_s": number(),
        }),
    )
}

/// `plato.FlightOutcome`: how the replayed flight ended.
pub(crate) fn flight_outcome_schema() -> Value {
    object(
        "plato.FlightOutcome",
        json!({
            "timestamp": time_schema(),
            "steps": { "type": "integer", "minimum": 0 },
            "flight_time_s": number(),
            "distance_m": number(),
            "failed": { "type": "boolean" },
        }),
    )
}

/// A timestamp `{sec, nsec}` of `ns` nanoseconds.
pub(crate) fn time(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn vector3(v: &Vector3<f64>) -> Value {
    json!({ "x": v.x, "y": v.y, "z": v.z })
}

fn quaternion(q: &UnitQuaternion<f64>) -> Value {
    json!({ "x": q.i, "y": q.j, "z": q.k, "w": q.w })
}

fn pose(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Value {
    json!({ "position": vector3(p), "orientation": quaternion(q) })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({ "r": r, "g": g, "b": b, "a": a })
}

/// The body frame in the world frame at `ns`.
pub(crate) fn frame_transform(ns: u64, p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Value {
    json!({
        "timestamp": time(ns),
        "parent_frame_id": WORLD_FRAME,
        "child_frame_id": BODY_FRAME,
        "translation": vector3(p),
        "rotation": quaternion(q),
    })
}

/// The vehicle's pose in the world frame at `ns`.
pub(crate) fn pose_in_frame(ns: u64, p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Value {
    json!({ "timestamp": time(ns), "frame_id": WORLD_FRAME, "pose": pose(p, q) })
}

/// A laser scan in the body frame: `ranges` (m) from `start_angle` to
/// `end_angle` (rad).
pub(crate) fn laser_scan(ns: u64, start_angle: f64, end_angle: f64, ranges: &[f64]) -> Value {
    json!({
        "timestamp": time(ns),
        "frame_id": BODY_FRAME,
        "pose": pose(&Vector3::zeros(), &UnitQuaternion::identity()),
        "start_angle": start_angle,
        "end_angle": end_angle,
        "ranges": ranges,
        "intensities": [],
    })
}

/// A `mono8` image of `rows × cols` luminances in [0, 1] (row-major,
/// row 0 at the top), scaled to 0..=255.
pub(crate) fn mono8_image(ns: u64, rows: usize, cols: usize, luminance: &[f64]) -> Value {
    let pixels: Vec<u8> = luminance
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    json!({
        "timestamp": time(ns),
        "frame_id": BODY_FRAME,
        "width": cols,
        "height": rows,
        "encoding": "mono8",
        "step": cols,
        "data": base64(&pixels),
    })
}

/// Rotor speeds (rad/s) of step `step` at `ns`; `gap` is the Euclidean
/// distance (rad/s) to the learner's action (0 for the learner itself).
pub(crate) fn rotor_speeds(ns: u64, step: usize, time_s: f64, u: &[f64], gap: f64) -> Value {
    json!({
        "timestamp": time(ns),
        "step": step,
        "time_s": time_s,
        "rotor_speeds_rad_s": u,
        "gap_to_learner_rad_s": gap,
    })
}

/// How the flight ended.
pub(crate) fn flight_outcome(
    ns: u64,
    steps: usize,
    time_s: f64,
    distance_m: f64,
    failed: bool,
) -> Value {
    json!({
        "timestamp": time(ns),
        "steps": steps,
        "flight_time_s": time_s,
        "distance_m": distance_m,
        "failed": failed,
    })
}

/// One obstacle as a primitive: (`"cubes"` or `"cylinders"`, its JSON).
fn primitive(o: &Obstacle) -> (&'static str, Value) {
    match o {
        Obstacle::Cylinder(c) => (
            "cylinders",
            json!({
                "pose": pose(&Vector3::new(c.x, c.y, 0.5 * c.height), &UnitQuaternion::identity()),
                "size": vector3(&Vector3::new(2.0 * c.radius, 2.0 * c.radius, c.height)),
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": color(0.45, 0.3, 0.15, 1.0),
            }),
        ),
        Obstacle::Wall(w) => (
            "cubes",
            json!({
                "pose": pose(
                    &Vector3::new(w.centre.x, w.centre.y, 0.5 * w.height),
                    &UnitQuaternion::from_axis_angle(&Vector3::z_axis(), w.yaw),
                ),
                "size": vector3(&Vector3::new(
                    2.0 * w.half_length,
                    2.0 * w.half_thickness,
                    w.height,
                )),
                "color": color(0.6, 0.5, 0.4, 0.6),
            }),
        ),
    }
}

/// A permanent entity (lifetime 0) in the world frame.
fn entity(ns: u64, id: String) -> Value {
    json!({
        "timestamp": time(ns),
        "frame_id": WORLD_FRAME,
        "id": id,
        "lifetime": { "sec": 0, "nsec": 0 },
        "frame_locked": false,
        "metadata": [],
        "arrows": [],
        "cubes": [],
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    })
}

/// The obstacles as a scene update at `ns`: one entity per `chunk_m`
/// metres along x (`obstacles/<k>` for x in `[k chunk_m, (k+1) chunk_m)`
/// of the obstacle's centre).
pub(crate) fn obstacle_scene(ns: u64, obstacles: &[Obstacle], chunk_m: f64) -> Value {
    let mut chunks: std::collections::BTreeMap<i64, Value> = Default::default();
    for o in obstacles {
        let (lo, hi) = o.aabb();
        let k = (0.5 * (lo[0] + hi[0]) / chunk_m).floor() as i64;
        let e = chunks
            .entry(k)
            .or_insert_with(|| entity(ns, format!("obstacles/{k}")));
        let (kind, value) = primitive(o);
        if let Some(list) = e[kind].as_array_mut() {
            list.push(value);
        }
    }
    json!({ "deletions": [], "entities": chunks.into_values().collect::<Vec<_>>() })
}

/// A line strip of a scene: its entity id, its points (m, world frame)
/// and its colour (RGBA in [0, 1]).
pub(crate) type LineStrip<'a> = (&'a str, Vec<Vector3<f64>>, [f64; 4]);

/// Line strips as a scene update at `ns`, one entity each.
pub(crate) fn line_scene(ns: u64, lines: &[LineStrip<'_>]) -> Value {
    let entities: Vec<Value> = lines
        .iter()
        .map(|(id, points, [r, g, b, a])| {
            let mut e = entity(ns, (*id).to_string());
            e["lines"] = json!([{
                "type": 0,
                "pose": pose(&Vector3::zeros(), &UnitQuaternion::identity()),
                "thickness": 0.05,
                "scale_invariant": false,
                "points": points.iter().map(vector3).collect::<Vec<_>>(),
                "color": color(*r, *g, *b, *a),
                "colors": [],
                "indices": [],
            }]);
            e
        })
        .collect();
    json!({ "deletions": [], "entities": entities })
}

/// Standard base64 (RFC 4648, with padding) of `bytes`.
pub(crate) fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * i)) & 0x3F) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_of_rfc4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected);
        }
    }

    #[test]
    fn a_yawed_wall_is_a_rotated_cube() {
        let wall = Obstacle::Wall(plato_world::WallBox {
            centre: nalgebra::Vector2::new(3.0, 1.0),
            yaw: 0.5,
            half_length: 0.25,
            half_thickness: 0.25,
            height: 10.0,
        });
        let scene = obstacle_scene(0, &[wall], 20.0);
        let cube = &scene["entities"][0]["cubes"][0];
        assert_eq!(cube["size"]["z"], 10.0);
        assert_eq!(cube["pose"]["position"]["z"], 5.0);
        let qz = cube["pose"]["orientation"]["z"]
            .as_f64()
            .unwrap_or(f64::NAN);
        assert!((qz - (0.25f64).sin()).abs() < 1e-12);
    }
}
