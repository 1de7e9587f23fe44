//! Forest statistics and layout.

use plato_world::prelude::*;
use plato_world::{ForestConfig, Obstacle, World};

/// Tree centres whose x extent meets `[x0, x1]`.
pub fn centres(forest: &World, x0: f64, x1: f64) -> Vec<[f64; 2]> {
    forest
        .obstacles_in(x0, x1)
        .iter()
        .map(|o| match o {
            Obstacle::Cylinder(c) => [c.x, c.y],
            Obstacle::Wall(_) => panic!("a forest has no walls"),
        })
        .collect()
}

/// Mean nearest-neighbour distance of the trees in the interior region
/// `x in [x0 + m, x1 - m]`, `|y| <= half_width - m` (neighbours searched
/// among all trees), and the minimum over all pairs.
pub fn nn_stats(pts: &[[f64; 2]], x0: f64, x1: f64, half_width: f64, m: f64) -> (f64, f64, usize) {
    let mut sorted = pts.to_vec();
    sorted.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut sum = 0.0;
    let mut n = 0;
    let mut global_min = f64::INFINITY;
    for (i, p) in sorted.iter().enumerate() {
        let mut best = f64::INFINITY;
        for q in sorted[i + 1..].iter() {
            if q[0] - p[0] > best {
                break;
            }
            best = best.min(((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt());
        }
        for q in sorted[..i].iter().rev() {
            if p[0] - q[0] > best {
                break;
            }
            best = best.min(((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt());
        }
        global_min = global_min.min(best);
        if p[0] >= x0 + m && p[0] <= x1 - m && p[1].abs() <= half_width - m {
            sum += best;
            n += 1;
        }
    }
    (sum / n as f64, global_min, n)
}

#[test]
fn mean_nearest_neighbour_spacing_is_2_5_m() {
    let cfg = ForestConfig::default();
    let mut all = 0.0;
    let mut count = 0;
    for seed in 0..3 {
        let forest = World::new(ForestConfig { seed, ..cfg }).unwrap();
        let pts = centres(&forest, 0.0, 1000.0);
        let (mean, min, n) = nn_stats(&pts, 0.0, 1000.0, cfg.half_width, 5.0);
        println!("seed {seed}: mean NN {mean:.4} m over {n} interior trees, min {min:.4}");
        assert!((mean - 2.5).abs() < 0.1, "seed {seed}: mean NN {mean}");
        assert!(
            min >= cfg.min_spacing() - 1e-12,
            "min spacing violated: {min}"
        );
        all += mean * n as f64;
        count += n;
    }
    println!("pooled mean NN {:.4} over {count}", all / count as f64);
}

/// Pooled over 10 seeds x 4 km the calibration of `SPACING_RATIO` is tight.
#[test]
fn pooled_spacing_matches_calibration_and_scales() {
    for spacing in [2.5, 4.0] {
        let cfg = ForestConfig {
            mean_spacing: spacing,
            ..Default::default()
        };
        let (mut s, mut c) = (0.0, 0);
        let mut all = 0.0;
        let mut all_n = 0;
        for seed in 100..110 {
            let forest = World::new(ForestConfig { seed, ..cfg }).unwrap();
            let pts = centres(&forest, 0.0, 4000.0);
            let (mean, _, n) = nn_stats(&pts, 0.0, 4000.0, cfg.half_width, 5.0);
            s += mean * n as f64;
            c += n;
            let (mean_all, _, n_all) = nn_stats(&pts, 0.0, 4000.0, f64::INFINITY, 0.0);
            all += mean_all * n_all as f64;
            all_n += n_all;
        }
        let mean = s / c as f64;
        println!(
            "spacing {spacing}: interior mean NN {mean:.4} (ratio to min spacing {:.4}), all trees {:.4}",
            mean / cfg.min_spacing(),
            all / all_n as f64
        );
        assert!(
            (mean - spacing).abs() < 0.01 * spacing,
            "interior mean NN {mean}"
        );
    }
}
