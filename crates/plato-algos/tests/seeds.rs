//! Seeded streams.

use plato_algos::{Stream, derive_seed};

#[test]
fn streams_differ_and_repeat() {
    let mut seen = std::collections::HashSet::new();
    for s in 0..4u64 {
        for tag in [
            Stream::WORLD,
            Stream::ACTION,
            Stream::EVAL_WORLD,
            Stream(100),
        ] {
            for a in 0..5 {
                for b in 0..5 {
                    assert!(seen.insert(derive_seed(s, tag, a, b)));
                }
            }
        }
    }
    assert_eq!(
        derive_seed(3, Stream::MIXTURE, 1, 2),
        derive_seed(3, Stream::MIXTURE, 1, 2)
    );
}
