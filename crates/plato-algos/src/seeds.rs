//! Seeded random streams: the generator every run draws from
//! ([`TaskRng`]), independent streams derived from a run's seed
//! ([`derive_seed`], [`Stream`]) and Gaussian draws ([`standard_normal`]).
//!
//! ```
//! use plato_algos::{Stream, TaskRng, derive_seed, standard_normal};
//! use rand::SeedableRng;
//!
//! // Evaluation flight 3 of run 7 gets its own world and noise streams.
//! let world = derive_seed(7, Stream::EVAL_WORLD, 0, 3);
//! assert_ne!(world, derive_seed(7, Stream::EVAL_NOISE, 0, 3));
//! // A user's own stream: any tag not used by the library.
//! let mine = derive_seed(7, Stream(100), 0, 0);
//! let mut rng = TaskRng::seed_from_u64(mine);
//! let z = standard_normal::<2>(&mut rng);
//! assert!(z.iter().all(|v| v.is_finite()));
//! ```

use nalgebra::SVector;
use rand_chacha::ChaCha8Rng;

/// The random generator of every stream (ChaCha8, so runs reproduce from a
/// seed on every platform). The trainer passes the observation-noise stream
/// to [`Task::observe`](crate::Task::observe) and the task's own stream to
/// [`Task::start`](crate::Task::start), [`Task::respawn`](crate::Task::respawn)
/// and [`Task::after_step`](crate::Task::after_step).
pub type TaskRng = ChaCha8Rng;

/// The tag of a random stream derived from a run's seed. The library's
/// streams are the associated constants (tags 1 to 10); a user's own code
/// can use any other tag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Stream(pub u64);

impl Stream {
    /// The training world.
    pub const WORLD: Stream = Stream(1);
    /// The learner's weight initialisation.
    pub const NETWORK_INIT: Stream = Stream(2);
    /// Minibatch shuffling of the fit at an iteration.
    pub const SHUFFLE: Stream = Stream(3);
    /// Controller samples and control noise during training.
    pub const ACTION: Stream = Stream(4);
    /// Observation noise during training.
    pub const OBSERVATION_NOISE: Stream = Stream(5);
    /// DAgger's per-step mixture draws.
    pub const MIXTURE: Stream = Stream(6);
    /// The task's own stream during training (starts, respawns, commands).
    pub const TASK: Stream = Stream(7);
    /// Evaluation worlds.
    pub const EVAL_WORLD: Stream = Stream(8);
    /// Evaluation noise and commands.
    pub const EVAL_NOISE: Stream = Stream(9);
    /// Worlds of the fixed start conditions of episodic training.
    pub const CONDITION_WORLD: Stream = Stream(10);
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
pub fn derive_seed(seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    mix(mix(mix(mix(seed) ^ stream.0) ^ a) ^ b.wrapping_mul(0xD6E8_FEB8_6659_FD93))
}

/// `N` independent standard normal draws.
pub fn standard_normal<const N: usize>(rng: &mut TaskRng) -> SVector<f64, N> {
    use rand_distr::{Distribution, StandardNormal};
    SVector::<f64, N>::from_fn(|_, _| StandardNormal.sample(rng))
}
