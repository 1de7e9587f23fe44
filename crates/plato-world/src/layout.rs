//! What generates a streamed world's obstacles: one of the three layouts
//! (forest, canyon, their alternation), dispatched statically.

use crate::canyon::CanyonGen;
use crate::forest::ForestGen;
use crate::geometry::Obstacle;
use crate::scene::TrackPoint;
use crate::switching::SwitchingLayout;

/// The generator of a [`crate::World`].
#[derive(Debug, Clone)]
pub(crate) enum Layout {
    Forest(ForestGen),
    Canyon(Box<CanyonGen>),
    Switching(Box<SwitchingLayout>),
}

impl Layout {
    /// Stores what makes later queries up to `x_max` (m) cheap (canyon
    /// checkpoints, switching sections); the forest needs nothing.
    pub fn prepare(&mut self, x_max: f64) {
        match self {
            Layout::Forest(_) => {}
            Layout::Canyon(g) => g.extend_checkpoints(x_max),
            Layout::Switching(s) => s.prepare(x_max),
        }
    }

    /// Appends the obstacles whose x extent meets `[x_min, x_max]` (m), in
    /// the canonical order.
    pub fn obstacles_in(&self, x_min: f64, x_max: f64, out: &mut Vec<Obstacle>) {
        match self {
            Layout::Forest(g) => g.obstacles_in(x_min, x_max, out),
            Layout::Canyon(g) => g.obstacles_in(x_min, x_max, out),
            Layout::Switching(s) => s.obstacles_in(x_min, x_max, out),
        }
    }

    /// The centre line at `x` (m, finite).
    pub fn track_point(&self, x: f64) -> TrackPoint {
        match self {
            Layout::Forest(g) => TrackPoint {
                y: g.y_offset,
                heading: 0.0,
            },
            Layout::Canyon(g) => g.track_point(x),
            Layout::Switching(s) => s.track_point(x),
        }
    }

    /// Half-width (m, perpendicular to the track) of the free-position
    /// search at `x`.
    pub fn lateral_limit(&self, x: f64) -> f64 {
        match self {
            Layout::Forest(g) => g.half_width,
            Layout::Canyon(g) => g.half_width(),
            Layout::Switching(s) => s.lateral_limit(x),
        }
    }
}
