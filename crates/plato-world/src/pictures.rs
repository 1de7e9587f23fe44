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
        let (mut x0, mut x1) = x_range;
        if !(x0.is_finite() && x1.is_finite()) {
            x0 = 0.0;
            x1 = 10.0;
        }
        if x1 < x0 {
            std::mem::swap(&mut x0, &mut x1);
        }
        x1 = x1.min(x0 + 1e5).max(x0 + 1e-3);
        let obstacles = scene.obstacles_in(x0, x1);
        let mut y0 = f64::INFINITY;
        let mut y1 = f64::NEG_INFINITY;
        for o in &obstacles {
            let (lo, hi) = o.aabb();
            y0 = y0.min(lo[1]);
            y1 = y1.max(hi[1]);
        }
        for p in trajectory.iter().chain(crashes) {
            if p.y.is_finite() {
                y0 = y0.min(p.y);
                y1 = y1.max(p.y);
            }
        }
        let n_line = ((x1 - x0).ceil() as usize).clamp(2, 100_000);
        let centre: Vec<(f64, f64)> = (0..=n_line)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / n_line as f64;
                (x, scene.track_point(x).y)
            })
            .collect();
        for &(_, y) in &centre {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !(y0.is_finite() && y1.is_finite()) {
            y0 = -5.0;
            y1 = 5.0;
        }
        y0 -= 2.0;
        y1 += 2.0;
        let s = PIXELS_PER_METRE;
        let w = (x1 - x0) * s;
        let h = (y1 - y0) * s;
        let px = |x: f64| (x - x0) * s;
        let py = |y: f64| (y1 - y) * s;
        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}" height="{h:.1}" viewBox="0 0 {w:.1} {h:.1}">"#
        );
        let _ = writeln!(
            out,
            r##"<rect x="0" y="0" width="{w:.1}" height="{h:.1}" fill="#f4f1e8"/>"##
        );
        for o in &obstacles {
            match o {
                Obstacle::Cylinder(c) => {
                    let _ = writeln!(
                        out,
                        r##"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="#3d6b35"/>"##,
                        px(c.x),
                        py(c.y),
                        c.radius * s
                    );
                }
                Obstacle::Wall(b) => {
                    let pts: Vec<String> = b
                        .corners()
                        .iter()
                        .map(|p| format!("{:.2},{:.2}", px(p.x), py(p.y)))
                        .collect();
                    let _ = writeln!(
                        out,
                        r##"<polygon points="{}" fill="#8a6d4b"/>"##,
                        pts.join(" ")
                    );
                }
            }
        }
        let line: Vec<String> = centre
            .iter()
            .map(|&(x, y)| format!("{:.2},{:.2}", px(x), py(y)))
            .collect();
        let _ = writeln!(
            out,
            r##"<polyline points="{}" fill="none" stroke="#999999" stroke-width="1" stroke-dasharray="4 4"/>"##,
            line.join(" ")
        );
        let traj: Vec<String> = trajectory
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .map(|p| format!("{:.2},{:.2}", px(p.x), py(p.y)))
            .collect();
        if traj.len() >= 2 {
            let _ = writeln!(
                out,
                r##"<polyline points="{}" fill="none" stroke="#1f5fbf" stroke-width="1.5"/>"##,
                traj.join(" ")
            );
        }
        for p in crashes
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
        {
            let (cx, cy) = (px(p.x), py(p.y));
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
        out.push_str("</svg>\n");
        out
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
