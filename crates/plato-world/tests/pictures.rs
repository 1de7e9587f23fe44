//! SVG and PGM output.

use nalgebra::Vector3;
use plato_world::prelude::*;
use plato_world::{CanyonConfig, ForestConfig, World, camera_frame_pgm, svg};

#[test]
fn top_down_draws_every_obstacle_trajectory_and_crash() {
    let f = World::new(ForestConfig::default()).unwrap();
    let traj: Vec<_> = (0..50)
        .map(|i| Vector3::new(i as f64, 0.1 * i as f64, 1.5))
        .collect();
    let crashes = [Vector3::new(20.0, 2.0, 1.5), Vector3::new(35.0, -1.0, 1.0)];
    let s = svg::top_down(&f, (0.0, 60.0), &traj, &crashes);
    assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
    assert_eq!(
        s.matches("<circle").count(),
        f.obstacles_in(0.0, 60.0).len()
    );
    assert_eq!(s.matches("stroke=\"#1f5fbf\"").count(), 1);
    assert_eq!(s.matches("stroke=\"#d62728\"").count(), 2);
    let c = World::new(CanyonConfig::default()).unwrap();
    let s = svg::top_down(&c, (0.0, 30.0), &[], &[]);
    assert_eq!(
        s.matches("<polygon").count(),
        c.obstacles_in(0.0, 30.0).len()
    );
    // Bad input does not panic.
    let s = svg::top_down(
        &c,
        (f64::NAN, 30.0),
        &[Vector3::new(f64::NAN, 0.0, 0.0)],
        &[],
    );
    assert!(s.starts_with("<svg"));
}

#[test]
fn pgm_is_an_enlarged_binary_image() {
    let mut frame = vec![0.5; 100];
    frame[0] = 1.0;
    frame[99] = -3.0;
    frame[50] = f64::NAN;
    let pgm = camera_frame_pgm(&frame, 5, 20, 3);
    let header = b"P5\n60 15\n255\n";
    assert_eq!(&pgm[..header.len()], header);
    let px = &pgm[header.len()..];
    assert_eq!(px.len(), 60 * 15);
    // Pixel (0, 0) covers a 3 x 3 block.
    for (r, c) in [(0, 0), (0, 2), (2, 0), (2, 2)] {
        assert_eq!(px[r * 60 + c], 255);
    }
    assert_eq!(px[3], 128);
    assert_eq!(px[14 * 60 + 59], 0, "clamped below");
    assert_eq!(px[2 * 3 * 60 + 10 * 3], 0, "NaN reads 0");
    // Short frames and zero scale do not panic.
    assert_eq!(
        camera_frame_pgm(&[], 2, 2, 0).len(),
        b"P5\n2 2\n255\n".len() + 4
    );
}
