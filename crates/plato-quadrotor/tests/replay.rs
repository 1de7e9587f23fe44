//! Flight replay (feature `replay`): a short evaluation flight written as
//! MCAP and read back with a small reader of the test's own (records,
//! schemas, channels, message counts and times, the summary's statistics,
//! a decoded pose against the state flown by `trace_evaluation_flight`).

use std::collections::{BTreeMap, HashMap};

use plato_algos::Method;
use plato_dynamics::quadrotor;
use plato_policy::{GaussianMlp, MlpConfig};
use plato_quadrotor::replay::{self, Replay};
use plato_quadrotor::{Trainer, TrainerConfig, trace_evaluation_flight};
use serde_json::Value;

use crate::common::tiny;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One message as read back.
struct Message {
    channel: u16,
    sequence: u32,
    log_time: u64,
    data: Value,
}

/// What the reader found in a file.
#[derive(Default)]
struct Parsed {
    /// Schema id -> (name, encoding).
    schemas: HashMap<u16, (String, String)>,
    /// Channel id -> (topic, schema id, message encoding).
    channels: HashMap<u16, (String, u16, String)>,
    messages: Vec<Message>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    /// (message count, per-channel counts) of the summary's Statistics.
    statistics: Option<(u64, HashMap<u16, u64>)>,
    data_end_seen: bool,
    footer_summary_start: u64,
}

/// A cursor over little-endian fields; every read checks the bounds.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> &'a [u8] {
        assert!(self.at + n <= self.bytes.len(), "record runs past its end");
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        s
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take(2).try_into().unwrap())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let n = self.u32() as usize;
        String::from_utf8(self.take(n).to_vec()).expect("UTF-8 string")
    }
    fn string_map(&mut self) -> BTreeMap<String, String> {
        let end = self.u32() as usize + self.at;
        let mut map = BTreeMap::new();
        while self.at < end {
            let k = self.string();
            map.insert(k, self.string());
        }
        assert_eq!(self.at, end, "map length");
        map
    }
    fn rest(&mut self) -> &'a [u8] {
        self.take(self.bytes.len() - self.at)
    }
}

/// Parses one record's content by its opcode into `out`.
fn parse_record(opcode: u8, content: &[u8], in_summary: bool, out: &mut Parsed) {
    let mut c = Cursor {
        bytes: content,
        at: 0,
    };
    match opcode {
        0x01 => assert!(c.string().is_empty() && c.string().starts_with("plato-quadrotor")),
        0x02 => {
            out.footer_summary_start = c.u64();
            let _offsets = c.u64();
            let _crc = c.u32();
        }
        0x03 if !in_summary => {
            let id = c.u16();
            let name = c.string();
            let encoding = c.string();
            let n = c.u32() as usize;
            let schema: Value = serde_json::from_slice(c.take(n)).expect("schema is JSON");
            assert_eq!(schema["title"], name.as_str());
            out.schemas.insert(id, (name, encoding));
        }
        0x04 if !in_summary => {
            let id = c.u16();
            let schema = c.u16();
            let topic = c.string();
            let encoding = c.string();
            let _ = c.string_map();
            out.channels.insert(id, (topic, schema, encoding));
        }
        0x05 => {
            assert!(!in_summary, "a message in the summary section");
            let channel = c.u16();
            let sequence = c.u32();
            let log_time = c.u64();
            assert_eq!(c.u64(), log_time, "publish time");
            let data = serde_json::from_slice(c.rest()).expect("message is JSON");
            out.messages.push(Message {
                channel,
                sequence,
                log_time,
                data,
            });
        }
        0x0B => {
            let count = c.u64();
            let _ = (
                c.u16(),
                c.u32(),
                c.u32(),
                c.u32(),
                c.u32(),
                c.u64(),
                c.u64(),
            );
            let end = c.u32() as usize + c.at;
            let mut per_channel = HashMap::new();
            while c.at < end {
                per_channel.insert(c.u16(), c.u64());
            }
            out.statistics = Some((count, per_channel));
        }
        0x0C => {
            let name = c.string();
            out.metadata.push((name, c.string_map()));
        }
        0x0F => {
            let _crc = c.u32();
            out.data_end_seen = true;
        }
        _ => return,
    }
    assert!(
        opcode == 0x05 || c.at == content.len(),
        "record {opcode:#x} length"
    );
}

/// Reads every record between the two magics.
fn parse(bytes: &[u8]) -> Parsed {
    assert!(bytes.len() > 16, "file too short");
    assert_eq!(&bytes[..8], MAGIC, "leading magic");
    assert_eq!(&bytes[bytes.len() - 8..], MAGIC, "trailing magic");
    let body = &bytes[..bytes.len() - 8];
    let mut out = Parsed::default();
    let mut at = 8;
    let mut last_opcode = 0;
    while at < body.len() {
        assert!(at + 9 <= body.len(), "truncated record header at {at}");
        let opcode = body[at];
        let len = u64::from_le_bytes(body[at + 1..at + 9].try_into().unwrap()) as usize;
        let content = &body[at + 9..at + 9 + len];
        parse_record(opcode, content, out.data_end_seen, &mut out);
        last_opcode = opcode;
        at += 9 + len;
    }
    assert_eq!(at, body.len(), "records end at the trailing magic");
    assert_eq!(last_opcode, 0x02, "the last record is the footer");
    out
}

fn trained_forest_policy() -> (TrainerConfig, GaussianMlp<4>) {
    let config = tiny();
    let mut trainer = Trainer::new(config.clone(), Method::Supervised, 3).unwrap();
    trainer.run_iteration(&mut ()).unwrap();
    (config, trainer.policy().clone())
}

/// The messages of `topic`, checked to be in sequence with increasing
/// (strictly, if `strict`) log times.
fn topic<'a>(parsed: &'a Parsed, topic: &str, strict: bool) -> Vec<&'a Message> {
    let (&id, _) = parsed
        .channels
        .iter()
        .find(|(_, (t, _, _))| t == topic)
        .unwrap_or_else(|| panic!("no channel {topic}"));
    let messages: Vec<&Message> = parsed.messages.iter().filter(|m| m.channel == id).collect();
    for (k, pair) in messages.windows(2).enumerate() {
        assert_eq!(pair[1].sequence, k as u32 + 1, "{topic} sequence");
        let increases = if strict {
            pair[1].log_time > pair[0].log_time
        } else {
            pair[1].log_time >= pair[0].log_time
        };
        assert!(increases, "{topic}: log times must increase");
    }
    messages
}

fn check_schemas_and_summary(parsed: &Parsed, sensor_topic: &str, sensor_schema: &str) {
    let expected = [
        (replay::TOPIC_TF, "foxglove.FrameTransform"),
        (replay::TOPIC_POSE, "foxglove.PoseInFrame"),
        (replay::TOPIC_OBSTACLES, "foxglove.SceneUpdate"),
        (replay::TOPIC_TRACK, "foxglove.SceneUpdate"),
        (replay::TOPIC_ACTION, "plato.RotorSpeeds"),
        (replay::TOPIC_EXPERT_ACTION, "plato.RotorSpeeds"),
        (replay::TOPIC_OUTCOME, "plato.FlightOutcome"),
        (sensor_topic, sensor_schema),
    ];
    assert_eq!(parsed.channels.len(), expected.len());
    for (t, schema) in expected {
        let (_, (_, sid, enc)) = parsed
            .channels
            .iter()
            .find(|(_, (topic, _, _))| topic == t)
            .unwrap_or_else(|| panic!("no channel {t}"));
        assert_eq!(enc, "json");
        let (name, encoding) = &parsed.schemas[sid];
        assert_eq!(
            (name.as_str(), encoding.as_str()),
            (schema, "jsonschema"),
            "{t}"
        );
    }
    assert!(parsed.data_end_seen);
    assert!(parsed.footer_summary_start > 0);
    let (count, per_channel) = parsed.statistics.as_ref().expect("statistics");
    assert_eq!(*count as usize, parsed.messages.len());
    for (id, n) in per_channel {
        let actual = parsed.messages.iter().filter(|m| m.channel == *id).count();
        assert_eq!(*n as usize, actual, "channel {id}");
    }
}

#[test]
fn a_short_laser_flight_reads_back_with_its_states_actions_and_world() {
    let (config, policy) = trained_forest_policy();
    let (seed, iteration, flight) = (3, 0, 0);
    let mut states = Vec::new();
    let (time_s, distance_m) =
        trace_evaluation_flight(&policy, &config, seed, iteration, flight, &mut |x| {
            states.push(*x)
        })
        .unwrap();
    let meta = BTreeMap::from([("method".to_string(), "supervised".to_string())]);
    let r: Replay =
        replay::record_evaluation_flight(&policy, &config, seed, iteration, flight, &meta).unwrap();
    assert_eq!((r.flight_time_s, r.distance_m), (time_s, distance_m));
    let dt = config.quadrotor.dt;
    assert_eq!(r.steps, (time_s / dt).round() as usize);
    assert!(r.steps >= 2, "a flight of at least two steps");

    let parsed = parse(&r.bytes);
    check_schemas_and_summary(&parsed, replay::TOPIC_LASER, "foxglove.LaserScan");
    let tf = topic(&parsed, replay::TOPIC_TF, true);
    let actions = topic(&parsed, replay::TOPIC_ACTION, true);
    let expert = topic(&parsed, replay::TOPIC_EXPERT_ACTION, true);
    let laser = topic(&parsed, replay::TOPIC_LASER, true);
    assert_eq!(actions.len(), r.steps);
    assert_eq!((expert.len(), laser.len()), (r.steps, r.steps));
    let finite = states
        .iter()
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .count();
    assert_eq!(tf.len(), finite);
    assert_eq!(topic(&parsed, replay::TOPIC_POSE, true).len(), finite);
    assert_eq!(actions[1].log_time, (dt * 1e9).round() as u64);

    // A decoded pose is the state flown at that step.
    let k = r.steps / 2;
    let p = quadrotor::position(&states[k]);
    let q = quadrotor::orientation(&states[k]);
    let m = &tf[k].data;
    assert_eq!(m["parent_frame_id"], "world");
    assert_eq!(m["child_frame_id"], "body");
    let t = &m["translation"];
    assert_eq!(
        [&t["x"], &t["y"], &t["z"]].map(|v| v.as_f64().unwrap()),
        [p.x, p.y, p.z]
    );
    let o = &m["rotation"];
    let decoded = [&o["x"], &o["y"], &o["z"], &o["w"]].map(|v| v.as_f64().unwrap());
    assert_eq!(decoded, [q.i, q.j, q.k, q.w]);
    assert_eq!(m["timestamp"]["nsec"], tf[k].log_time % 1_000_000_000);

    check_actions(&actions, &expert, &laser, k);
    check_world_and_outcome(&parsed, &r, &tf, &actions);
}

/// Step `k`'s actions: four finite rotor speeds each, the expert's gap is
/// their distance; a full laser scan.
fn check_actions(actions: &[&Message], expert: &[&Message], laser: &[&Message], k: usize) {
    // Actions: four finite rotor speeds; the expert's gap is their distance.
    let rotor = |m: &Message| -> Vec<f64> {
        let a = m.data["rotor_speeds_rad_s"].as_array().expect("array");
        a.iter().map(|v| v.as_f64().unwrap()).collect()
    };
    let (a, e) = (rotor(actions[k]), rotor(expert[k]));
    assert_eq!((a.len(), e.len()), (4, 4));
    assert!(e.iter().all(|u| *u > 0.0 && u.is_finite()));
    let gap: f64 = a
        .iter()
        .zip(&e)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let stored = expert[k].data["gap_to_learner_rad_s"].as_f64().unwrap();
    assert!((gap - stored).abs() < 1e-9);
    assert_eq!(laser[k].data["ranges"].as_array().unwrap().len(), 30);
}

/// The world (trees near the flight, once), the outcome at the end, the
/// metadata and the listed message counts.
fn check_world_and_outcome(parsed: &Parsed, r: &Replay, tf: &[&Message], actions: &[&Message]) {
    // The world: trees near the flight, once; the outcome at the end.
    assert!(r.obstacles > 0);
    let obstacles = topic(parsed, replay::TOPIC_OBSTACLES, false);
    assert_eq!(obstacles.len(), 1);
    let cylinders: usize = obstacles[0].data["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["cylinders"].as_array().unwrap().len())
        .sum();
    assert_eq!(cylinders, r.obstacles);
    let outcome = topic(parsed, replay::TOPIC_OUTCOME, false);
    assert_eq!(outcome[0].data["steps"], r.steps);
    assert_eq!(
        outcome[0].log_time,
        tf.last()
            .unwrap()
            .log_time
            .max(actions.last().unwrap().log_time)
    );
    let (name, map) = &parsed.metadata[0];
    assert_eq!(
        (name.as_str(), map["method"].as_str()),
        ("plato", "supervised")
    );
    assert_eq!(map["seed"], "3");
    let listed: u64 = r.messages.iter().map(|(_, n)| n).sum();
    assert_eq!(listed as usize, parsed.messages.len());
}

#[test]
fn a_camera_flight_records_mono8_frames() {
    let mut config = tiny();
    config.observation = TrainerConfig::forest_camera().observation;
    let dim = 4 + 3 + 3 + 100;
    let policy = GaussianMlp::<4>::new(dim, MlpConfig::default()).unwrap();
    let r = replay::record_evaluation_flight(&policy, &config, 1, 0, 0, &BTreeMap::new()).unwrap();
    let parsed = parse(&r.bytes);
    check_schemas_and_summary(&parsed, replay::TOPIC_CAMERA, "foxglove.RawImage");
    let frames = topic(&parsed, replay::TOPIC_CAMERA, true);
    assert_eq!(frames.len(), r.steps);
    let f = &frames[0].data;
    assert_eq!(
        (f["width"].as_u64(), f["height"].as_u64()),
        (Some(20), Some(5))
    );
    assert_eq!(f["encoding"], "mono8");
    // 100 bytes are 136 base64 characters (with padding).
    assert_eq!(f["data"].as_str().unwrap().len(), 136);
}

#[test]
fn a_policy_of_the_wrong_observation_length_is_an_error() {
    let policy = GaussianMlp::<4>::new(3, MlpConfig::default()).unwrap();
    let err =
        replay::record_evaluation_flight(&policy, &tiny(), 0, 0, 0, &BTreeMap::new()).unwrap_err();
    assert!(err.to_string().contains("observation_dim"), "{err}");
}
