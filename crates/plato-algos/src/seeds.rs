//! Derivation of independent random streams from a run's seed.

/// Tags of the random streams of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub(crate) enum Stream {
    /// The training world.
    World = 1,
    /// The learner's weight initialisation.
    NetworkInit = 2,
    /// Minibatch shuffling of the fit at an iteration.
    Shuffle = 3,
    /// Controller samples and control noise during training.
    Action = 4,
    /// Observation noise during training.
    ObservationNoise = 5,
    /// DAgger's per-step mixture draws.
    Mixture = 6,
    /// Velocity commands during training.
    Command = 7,
    /// Evaluation worlds.
    EvalWorld = 8,
    /// Evaluation noise and commands.
    EvalNoise = 9,
    /// MPC-GPS condition worlds.
    GpsWorld = 10,
}

/// SplitMix64 finaliser.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A 64-bit seed for stream `stream` and indices `(a, b)` of the run seeded
/// with `seed`; distinct inputs give (with overwhelming probability)
/// unrelated outputs.
pub(crate) fn derive(seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    mix(mix(mix(mix(seed) ^ stream as u64) ^ a) ^ b.wrapping_mul(0xD6E8_FEB8_6659_FD93))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ() {
        let mut seen = std::collections::HashSet::new();
        for s in 0..4u64 {
            for tag in [Stream::World, Stream::Action, Stream::EvalWorld] {
                for a in 0..5 {
                    for b in 0..5 {
                        assert!(seen.insert(derive(s, tag, a, b)));
                    }
                }
            }
        }
        assert_eq!(
            derive(3, Stream::Mixture, 1, 2),
            derive(3, Stream::Mixture, 1, 2)
        );
    }
}
