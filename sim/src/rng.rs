use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

/// The benchmark's one random source: a seeded ChaCha stream, so that a seed gives the same
/// episode on every machine and with any number of workers.
#[derive(Debug, Clone)]
pub(crate) struct EpisodeRng(ChaCha8Rng);

impl EpisodeRng {
    pub(crate) fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }

    /// Uniform in `[lo, hi]` (exactly `lo` when the range is empty).
    pub(crate) fn uniform(&mut self, [lo, hi]: [f64; 2]) -> f64 {
        if hi > lo {
            self.0.random_range(lo..=hi)
        } else {
            lo
        }
    }

    /// Uniform in `[-half_width, half_width]`.
    pub(crate) fn jitter(&mut self, half_width: f64) -> f64 {
        self.uniform([-half_width, half_width])
    }
}
