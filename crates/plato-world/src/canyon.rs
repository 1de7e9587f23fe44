//! Canyon: two walls of 0.5 m box segments along a random-walk heading.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::{WorldError, check_range};
use crate::geometry::{Obstacle, WallBox};
use crate::hash::{mix, unit_f64};
use crate::scene::TrackPoint;
use crate::streaming::StreamingConfig;

/// Largest number of segments of a canyon's centre line, counted from the
/// first lead-in segment (2,097,152: about 1.05e6 m at the default 0.5 m
/// segments). The canyon ends after its last segment: further along x there
/// are no walls, and the centre line keeps the last joint's y with heading 0
/// (see [`CanyonConfig`]). This bounds the time and memory of any query,
/// wherever the vehicle is.
pub const MAX_CANYON_SEGMENTS: i64 = 1 << 21;

/// Largest number of straight lead-in segments.
const MAX_LEAD_IN_SEGMENTS: i64 = 1 << 20;

/// Segments between two stored generator checkpoints.
const CHECKPOINT_EVERY: i64 = 64;

/// Canyon parameters. Lengths in metres, angles in radians.
///
/// The centre line is a polyline of `segment_length` segments starting at
/// x = -`lead_in` (straight, heading 0, up to x = 0) whose heading then does
/// a bounded random walk: `h_k = reflect(h_{k-1} + U(-max_heading_change,
/// max_heading_change))`, reflected at ±`max_heading`. The walls are the
/// mitred offsets of the centre line at ±`width / 2` (so the free width
/// measured perpendicular to every segment is exactly `width`), each
/// segment a solid box of `wall_thickness` behind the offset line.
///
/// The canyon is long but finite: its centre line has at most
/// [`MAX_CANYON_SEGMENTS`] segments including the lead-in (at the default
/// 0.5 m segments it ends beyond x = 740 km, at least
/// `MAX_CANYON_SEGMENTS · segment_length · cos(max_heading) − lead_in`).
/// Past its last segment there are no walls and
/// [`track_point`](crate::Track::track_point) returns the last joint's y
/// with heading 0, so the cost of every query is bounded wherever the
/// vehicle is (a query beyond the stored checkpoints walks at most that many
/// segments once; [`advance`](crate::Track::advance) stores checkpoints so
/// queries near the vehicle are cheap).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CanyonConfig {
    /// Free width between the walls (m), default 4, allowed (0, 100].
    pub width: f64,
    /// Wall height (m), default 10, allowed (0, 1e4].
    pub wall_height: f64,
    /// Wall thickness (m), default 0.5, allowed (0, 100].
    pub wall_thickness: f64,
    /// Segment length along the centre line (m), default 0.5, allowed (0, 100].
    pub segment_length: f64,
    /// Bound of the per-segment heading change (rad), default 0.1; allowed
    /// `[0, 2 atan(segment_length / width))` so that mitred walls keep a
    /// positive length.
    pub max_heading_change: f64,
    /// Bound of |heading| relative to +x (rad), default pi/4, allowed (0, 1.5].
    pub max_heading: f64,
    /// Straight lead-in before x = 0 (m), default 5, allowed [0, 1e3] and
    /// at most `2^20 · segment_length` (half of [`MAX_CANYON_SEGMENTS`]).
    pub lead_in: f64,
    /// Seed of the generator.
    pub seed: u64,
    /// Streaming window.
    pub streaming: StreamingConfig,
}

impl Default for CanyonConfig {
    fn default() -> Self {
        Self {
            width: 4.0,
            wall_height: 10.0,
            wall_thickness: 0.5,
            segment_length: 0.5,
            max_heading_change: 0.1,
            max_heading: std::f64::consts::FRAC_PI_4,
            lead_in: 5.0,
            seed: 0,
            streaming: StreamingConfig::default(),
        }
    }
}

impl CanyonConfig {
    /// Validates every field (see the field docs for the ranges).
    pub fn validate(&self) -> Result<(), WorldError> {
        check_range(
            "CanyonConfig::width",
            self.width,
            0.0,
            100.0,
            true,
            "(0, 100] m",
        )?;
        check_range(
            "CanyonConfig::wall_height",
            self.wall_height,
            0.0,
            1e4,
            true,
            "(0, 1e4] m",
        )?;
        check_range(
            "CanyonConfig::wall_thickness",
            self.wall_thickness,
            0.0,
            100.0,
            true,
            "(0, 100] m",
        )?;
        check_range(
            "CanyonConfig::segment_length",
            self.segment_length,
            0.0,
            100.0,
            true,
            "(0, 100] m",
        )?;
        let hi = 2.0 * (self.segment_length / self.width).atan();
        if !(self.max_heading_change.is_finite()
            && self.max_heading_change >= 0.0
            && self.max_heading_change < hi)
        {
            return Err(WorldError::InvalidParameter {
                field: "CanyonConfig::max_heading_change",
                value: self.max_heading_change,
                allowed: format!("[0, 2 atan(segment_length / width) = {hi}) rad"),
            });
        }
        check_range(
            "CanyonConfig::max_heading",
            self.max_heading,
            0.0,
            1.5,
            true,
            "(0, 1.5] rad",
        )?;
        check_range(
            "CanyonConfig::lead_in",
            self.lead_in,
            0.0,
            1e3,
            false,
            "[0, 1e3] m",
        )?;
        if self.lead_in / self.segment_length > MAX_LEAD_IN_SEGMENTS as f64 {
            return Err(WorldError::InvalidParameter {
                field: "CanyonConfig::segment_length",
                value: self.segment_length,
                allowed: format!(
                    "[lead_in / {MAX_LEAD_IN_SEGMENTS} = {}, 100] m (at most {MAX_LEAD_IN_SEGMENTS} lead-in segments)",
                    self.lead_in / MAX_LEAD_IN_SEGMENTS as f64
                ),
            });
        }
        self.streaming.validate()
    }
}

#[cfg(test)]
thread_local! {
    /// Centre-line segments walked by the generators of this thread (the
    /// work of a canyon query, counted by the tests).
    pub(crate) static SEGMENTS_WALKED: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Generator state at joint `k` (start of segment `k`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Joint {
    k: i64,
    c: Vector2<f64>,
    /// Heading of segment k-1.
    prev_heading: f64,
}

/// Deterministic sequential wall generator for one canyon section.
#[derive(Debug, Clone)]
pub(crate) struct CanyonGen {
    half_width: f64,
    thickness: f64,
    height: f64,
    seg: f64,
    max_change: f64,
    max_heading: f64,
    seed: u64,
    /// Section end: segments start at joints with x < end_x.
    end_x: f64,
    /// Segments start at joints with index k < k_end (so that there are at
    /// most [`MAX_CANYON_SEGMENTS`] including the lead-in).
    k_end: i64,
    checkpoints: Vec<Joint>,
}

/// One centre-line segment with the headings around it.
struct SegmentView {
    joint: Joint,
    heading: f64,
    next_heading: f64,
    end: Vector2<f64>,
}

impl CanyonGen {
    /// The endless canyon of `cfg` (seed `cfg.seed`), its first random
    /// segment at the origin.
    pub fn endless(cfg: &CanyonConfig) -> Self {
        Self::new(cfg, cfg.seed, Vector2::zeros(), cfg.lead_in, f64::INFINITY)
    }

    /// `start` is the joint of segment 0 (the first random one);
    /// `lead_in` metres of straight segments precede it.
    pub fn new(
        cfg: &CanyonConfig,
        seed: u64,
        start: Vector2<f64>,
        lead_in: f64,
        end_x: f64,
    ) -> Self {
        let n_lead = (lead_in / cfg.segment_length).ceil() as i64;
        let first = Joint {
            k: -n_lead,
            c: start - Vector2::new(n_lead as f64 * cfg.segment_length, 0.0),
            prev_heading: 0.0,
        };
        Self {
            half_width: 0.5 * cfg.width,
            thickness: cfg.wall_thickness,
            height: cfg.wall_height,
            seg: cfg.segment_length,
            max_change: cfg.max_heading_change,
            max_heading: cfg.max_heading,
            seed,
            end_x,
            k_end: MAX_CANYON_SEGMENTS - n_lead,
            checkpoints: vec![first],
        }
    }

    pub fn half_width(&self) -> f64 {
        self.half_width
    }

    /// Heading of segment `k` given the heading of segment `k - 1`.
    fn heading(&self, k: i64, prev: f64) -> f64 {
        if k < 0 {
            return 0.0;
        }
        let u = unit_f64(mix(self.seed, k as u64));
        let b = self.max_heading;
        let mut h = prev + (2.0 * u - 1.0) * self.max_change;
        if h > b {
            h = 2.0 * b - h;
        } else if h < -b {
            h = -2.0 * b - h;
        }
        h.clamp(-b, b)
    }

    fn next_joint(&self, j: &Joint, heading: f64) -> Joint {
        #[cfg(test)]
        SEGMENTS_WALKED.with(|n| n.set(n.get() + 1));
        let (s, c) = heading.sin_cos();
        Joint {
            k: j.k + 1,
            c: j.c + Vector2::new(c, s) * self.seg,
            prev_heading: heading,
        }
    }

    /// Whether a segment starts at joint `j`.
    fn has_segment(&self, j: &Joint) -> bool {
        j.c.x < self.end_x && j.k < self.k_end
    }

    /// Extends the stored checkpoints until they pass `x` (m) or reach the
    /// last joint (never beyond joint `k_end`).
    pub fn extend_checkpoints(&mut self, x: f64) {
        loop {
            let mut j = *self.checkpoints.last().expect("first checkpoint");
            if j.c.x >= x || !self.has_segment(&j) {
                return;
            }
            for _ in 0..CHECKPOINT_EVERY {
                if j.k >= self.k_end {
                    break;
                }
                let h = self.heading(j.k, j.prev_heading);
                j = self.next_joint(&j, h);
            }
            self.checkpoints.push(j);
        }
    }

    /// Walks segments starting from the last checkpoint before `x_from`,
    /// calling `f` for each existing segment until it returns false. Returns
    /// the joint where the walk stopped (the last joint if `f` never
    /// returned false).
    fn walk(&self, x_from: f64, mut f: impl FnMut(&SegmentView) -> bool) -> Joint {
        let i = self.checkpoints.partition_point(|j| j.c.x < x_from);
        let mut j = self.checkpoints[i.saturating_sub(1)];
        let mut h = self.heading(j.k, j.prev_heading);
        while self.has_segment(&j) {
            let next = self.next_joint(&j, h);
            let next_h = if self.has_segment(&next) {
                self.heading(next.k, h)
            } else {
                h
            };
            let view = SegmentView {
                joint: j,
                heading: h,
                next_heading: next_h,
                end: next.c,
            };
            if !f(&view) {
                return j;
            }
            j = next;
            h = next_h;
        }
        j
    }

    /// Mitred wall points at a joint between headings `a` and `b`:
    /// (left, right).
    fn miter(&self, c: Vector2<f64>, a: f64, b: f64) -> (Vector2<f64>, Vector2<f64>) {
        let m = 0.5 * (a + b);
        let scale = self.half_width / (0.5 * (b - a)).cos();
        let n = Vector2::new(-m.sin(), m.cos()) * scale;
        (c + n, c - n)
    }

    fn walls(&self, s: &SegmentView) -> [WallBox; 2] {
        let h = s.heading;
        let (l0, r0) = self.miter(s.joint.c, s.joint.prev_heading, h);
        let (l1, r1) = self.miter(s.end, h, s.next_heading);
        let u = Vector2::new(h.cos(), h.sin());
        let n = Vector2::new(-h.sin(), h.cos());
        let t = self.thickness;
        let make = |p0: Vector2<f64>, p1: Vector2<f64>, out: f64| WallBox {
            centre: (p0 + p1) * 0.5 + n * (out * 0.5 * t),
            yaw: h,
            half_length: 0.5 * (p1 - p0).dot(&u),
            half_thickness: 0.5 * t,
            height: self.height,
        };
        [make(l0, l1, 1.0), make(r0, r1, -1.0)]
    }

    /// How far (m, along x) a wall box can reach beyond its segment's joints.
    fn reach(&self) -> f64 {
        self.half_width * 1.5 + self.thickness + self.seg + 1.0
    }

    /// Walls whose x extent meets `[x_min, x_max]`, in segment order (left
    /// wall first).
    pub fn obstacles_in(&self, x_min: f64, x_max: f64, out: &mut Vec<Obstacle>) {
        let reach = self.reach();
        let _ = self.walk(x_min - reach, |s| {
            if s.joint.c.x > x_max + reach {
                return false;
            }
            for w in self.walls(s) {
                let (lo, hi) = w.aabb();
                if hi[0] >= x_min && lo[0] <= x_max {
                    out.push(Obstacle::Wall(w));
                }
            }
            true
        });
    }

    /// Centre line at `x` (before the first joint: its y, heading 0; after
    /// the section end: the last joint's y, heading 0).
    pub fn track_point(&self, x: f64) -> TrackPoint {
        let first = self.checkpoints[0];
        if x < first.c.x {
            return TrackPoint {
                y: first.c.y,
                heading: 0.0,
            };
        }
        let mut result = None;
        let last = self.walk(x, |s| {
            if s.end.x > x {
                let frac = (x - s.joint.c.x) / (s.end.x - s.joint.c.x);
                let y = s.joint.c.y + frac.clamp(0.0, 1.0) * (s.end.y - s.joint.c.y);
                result = Some(TrackPoint {
                    y,
                    heading: s.heading,
                });
                false
            } else {
                true
            }
        });
        result.unwrap_or(TrackPoint {
            y: last.c.y,
            heading: 0.0,
        })
    }
}
