//! Pictures: top-down SVG of a scene section and enlarged PGM camera frames.

use std::fmt::Write as _;

use nalgebra::Vector3;

use crate::geometry::Obstacle;
use crate::scene::{ObstacleListing, Track};

/// Top-down SVG drawings.
pub mod svg {
    use super::*;

    /// Pixels per metre of [`top_down`].
    pub const PIXELS_PER_METRE: f64 = 10.0;

    /// Draws the obstacles of `scene` whose x extent meets `x_range` (m),
    /// seen from above (x to the right, y up), with the track's centre line
    /// (dashed, [`Track::track_point`]), an optional `trajectory` (blue
    /// polyline) and crash markers (red crosses). Obstacles are regenerated
    /// from the seed ([`ObstacleListing::obstacles_in`]), so the picture
    /// does not depend on streaming. Any `&dyn Scene` qualifies. Returns a
    /// standalone SVG document.
    pub fn top_down<S: Track + ObstacleListing + ?Sized>(
        scene: &S,
        x_range: (f64, f64),
        trajectory: &[Vector3<f64>],
        crashes: &[Vector3<f64>],
    ) -> String {
        let (x0, x1) = drawn_range(x_range);
        let obstacles = scene.obstacles_in(x0, x1);
        let n_line = ((x1 - x0).ceil() as usize).clamp(2, 100_000);
        let centre: Vec<(f64, f64)> = (0..=n_line)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / n_line as f64;
                (x, scene.track_point(x).y)
            })
            .collect();
        let ys = obstacles
            .iter()
            .flat_map(|o| {
                let (lo, hi) = o.aabb();
                [lo[1], hi[1]]
            })
            .chain(trajectory.iter().chain(crashes).map(|p| p.y))
            .chain(centre.iter().map(|&(_, y)| y));
        let frame = Frame::fit(x0, x1, ys);
        let mut out = frame.header();
        for o in &obstacles {
            frame.obstacle(&mut out, o);
        }
        let _ = writeln!(
            out,
            r##"<polyline points="{}" fill="none" stroke="#999999" stroke-width="1" stroke-dasharray="4 4"/>"##,
            frame.points(centre.iter().copied())
        );
        let drawable = |p: &&Vector3<f64>| p.x.is_finite() && p.y.is_finite();
        if trajectory.iter().filter(drawable).count() >= 2 {
            let traj = trajectory.iter().filter(drawable).map(|p| (p.x, p.y));
            let _ = writeln!(
                out,
                r##"<polyline points="{}" fill="none" stroke="#1f5fbf" stroke-width="1.5"/>"##,
                frame.points(traj)
            );
        }
        for p in crashes.iter().filter(drawable) {
            frame.cross(&mut out, p);
        }
        out.push_str("</svg>\n");
        out
    }

    /// The x range drawn for a requested one: finite (0..10 m otherwise),
    /// ordered, at least 1 mm and at most 1e5 m long.
    fn drawn_range((mut x0, mut x1): (f64, f64)) -> (f64, f64) {
        if !(x0.is_finite() && x1.is_finite()) {
            x0 = 0.0;
            x1 = 10.0;
        }
        if x1 < x0 {
            std::mem::swap(&mut x0, &mut x1);
        }
        (x0, x1.min(x0 + 1e5).max(x0 + 1e-3))
    }

    /// The drawn region (m) and its mapping to pixels.
    struct Frame {
        x0: f64,
        x1: f64,
        y0: f64,
        y1: f64,
    }

    impl Frame {
        /// `[x0, x1]` and the finite `ys` (-5..5 m if none) with a 2 m
        /// margin in y.
        fn fit(x0: f64, x1: f64, ys: impl Iterator<Item = f64>) -> Self {
            let (mut y0, mut y1) = ys
                .filter(|y| y.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                    (lo.min(y), hi.max(y))
                });
            if !(y0.is_finite() && y1.is_finite()) {
                y0 = -5.0;
                y1 = 5.0;
            }
            Self {
                x0,
                x1,
                y0: y0 - 2.0,
                y1: y1 + 2.0,
            }
        }

        fn px(&self, x: f64) -> f64 {
            (x - self.x0) * PIXELS_PER_METRE
        }

        fn py(&self, y: f64) -> f64 {
            (self.y1 - y) * PIXELS_PER_METRE
        }

        /// The document's opening tag and background.
        fn header(&self) -> String {
            let w = (self.x1 - self.x0) * PIXELS_PER_METRE;
            let h = (self.y1 - self.y0) * PIXELS_PER_METRE;
            let mut out = String::new();
            let _ = writeln!(
                out,
                r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}" height="{h:.1}" viewBox="0 0 {w:.1} {h:.1}">"#
            );
            let _ = writeln!(
                out,
                r##"<rect x="0" y="0" width="{w:.1}" height="{h:.1}" fill="#f4f1e8"/>"##
            );
            out
        }

        /// SVG `points` of a polyline through `(x, y)` (m).
        fn points(&self, xy: impl Iterator<Item = (f64, f64)>) -> String {
            xy.map(|(x, y)| format!("{:.2},{:.2}", self.px(x), self.py(y)))
                .collect::<Vec<_>>()
                .join(" ")
        }

        /// A trunk (green disc) or a wall box (brown polygon).
        fn obstacle(&self, out: &mut String, o: &Obstacle) {
            match o {
                Obstacle::Cylinder(c) => {
                    let _ = writeln!(
                        out,
                        r##"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="#3d6b35"/>"##,
                        self.px(c.x),
                        self.py(c.y),
                        c.radius * PIXELS_PER_METRE
                    );
                }
                Obstacle::Wall(b) => {
                    let corners = b.corners().map(|p| (p.x, p.y));
                    let _ = writeln!(
                        out,
                        r##"<polygon points="{}" fill="#8a6d4b"/>"##,
                        self.points(corners.into_iter())
                    );
                }
            }
        }

        /// A red cross at `p`.
        fn cross(&self, out: &mut String, p: &Vector3<f64>) {
            let (cx, cy) = (self.px(p.x), self.py(p.y));
            let d = 4.0;
            let _ = writeln!(
                out,
                r##"<path d="M{:.2},{:.2}L{:.2},{:.2}M{:.2},{:.2}L{:.2},{:.2}" stroke="#d62728" stroke-width="2"/>"##,
                cx - d,
                cy - d,
                cx + d,
                cy + d,
                cx - d,
                cy + d,
                cx + d,
                cy - d
            );
        }
    }
}

/// Encodes a grayscale frame (row-major `rows x cols`, luminance in [0, 1])
/// as a binary PGM (P5, maxval 255), each pixel enlarged to a
/// `scale x scale` block. Missing values read 0, non-finite values 0,
/// values are clamped to [0, 1]; `scale = 0` is treated as 1. Images of
/// more than 2^28 pixels are not encoded (an empty vector is returned).
pub fn camera_frame_pgm(frame: &[f64], rows: usize, cols: usize, scale: usize) -> Vec<u8> {
    let scale = scale.max(1);
    let size = cols
        .checked_mul(scale)
        .zip(rows.checked_mul(scale))
        .filter(|&(w, h)| w.checked_mul(h).is_some_and(|n| n <= 1 << 28));
    let Some((w, h)) = size else {
        return Vec::new();
    };
    let mut out = format!("P5\n{w} {h}\n255\n").into_bytes();
    out.reserve(w * h);
    for r in 0..h {
        for c in 0..w {
            let v = frame
                .get((r / scale) * cols + c / scale)
                .copied()
                .filter(|v| v.is_finite())
                .unwrap_or(0.0);
            out.push((v.clamp(0.0, 1.0) * 255.0).round() as u8);
        }
    }
    out
}
