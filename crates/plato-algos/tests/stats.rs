//! Student-t intervals against hand computations and tables.

use plato_algos::{mean_interval, student_t_quantile};

#[test]
fn t_quantiles_match_the_table() {
    // Two-sided 95 % critical values (t_{0.975, df}), standard tables.
    for (df, t) in [
        (1.0, 12.706_204_7),
        (2.0, 4.302_652_7),
        (4.0, 2.776_445_1),
        (9.0, 2.262_157_2),
        (19.0, 2.093_024_1),
        (29.0, 2.045_229_6),
        (1000.0, 1.962_339_2),
    ] {
        let q = student_t_quantile(0.975, df);
        assert!((q - t).abs() < 1e-6, "df {df}: {q} vs {t}");
    }
    assert!((student_t_quantile(0.995, 9.0) - 3.249_835_5).abs() < 1e-6);
    assert!((student_t_quantile(0.025, 9.0) + 2.262_157_2).abs() < 1e-6);
    assert!(student_t_quantile(1.5, 3.0).is_nan());
    assert!(student_t_quantile(0.9, 0.0).is_nan());
}

#[test]
fn interval_matches_a_hand_computation() {
    // x = 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, s² = 32/7,
    // s = 2.138090, s/√8 = 0.755929, t_{0.975,7} = 2.364624,
    // half-width = 1.787488.
    let xs = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
    let i = mean_interval(&xs, 0.95);
    assert_eq!(i.n, 8);
    assert!((i.mean - 5.0).abs() < 1e-12);
    assert!((i.std - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
    let h = i.half_width.expect("n >= 2");
    assert!((h - 1.787_488).abs() < 1e-5, "{h}");
    assert!((i.lower() - (5.0 - h)).abs() < 1e-12 && (i.upper() - (5.0 + h)).abs() < 1e-12);
}

#[test]
fn degenerate_samples_have_no_interval_and_no_nan() {
    let one = mean_interval(&[3.0], 0.95);
    assert_eq!((one.n, one.mean, one.half_width), (1, 3.0, None));
    let none = mean_interval(&[], 0.95);
    assert_eq!((none.n, none.mean, none.half_width), (0, 0.0, None));
    let same = mean_interval(&[2.0, 2.0, 2.0], 0.95);
    assert_eq!(same.half_width, Some(0.0));
    let with_nan = mean_interval(&[1.0, f64::NAN, 3.0], 0.95);
    assert_eq!(with_nan.n, 2);
    assert!((with_nan.mean - 2.0).abs() < 1e-12);
}
