//! The batch loader: a thread that assembles the coming optimizer steps' shards (images read,
//! augmentation drawn, targets normalised) while the workers compute the current one.
//!
//! It fills exactly what the workers would have filled themselves (the same indices per
//! shard, the same per-shard generator seeds), so a run gives the same weights with it. A
//! bounded queue keeps at most [`DEPTH`] steps ready, and the images of the step
//! [`LOOKAHEAD`] ahead are announced to the kernel, so reads from a cold page cache overlap
//! with each other and with the computation.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::Scope;

use pfp_dataset::Dataset;
use pfp_net::Normalizer;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;

use crate::augment::AugStrength;
use crate::batch::Shard;
use crate::error::TrainError;

/// Steps kept filled ahead of the optimizer.
pub(crate) const DEPTH: usize = 2;
/// How many steps ahead the images are announced to the kernel.
pub(crate) const LOOKAHEAD: usize = 8;

/// What one epoch's loader works through.
pub(crate) struct LoadJob<'a> {
    pub ds: &'a Dataset,
    pub norm: Normalizer,
    /// The epoch's sample order; step `s` is `order[s × batch .. (s + 1) × batch]`.
    pub order: &'a [usize],
    pub batch: usize,
    pub shards: usize,
    pub first_step: usize,
    pub steps: usize,
    /// Global optimizer step of `first_step`.
    pub first_global_step: usize,
    pub seed: u64,
    pub aug: AugStrength,
    /// The weight of recorded samples' action terms (`TrainConfig::recorded_action_weight`).
    pub recorded_action_weight: f32,
}

impl LoadJob<'_> {
    fn batch_of(&self, step: usize) -> &[usize] {
        &self.order[step * self.batch..(step + 1) * self.batch]
    }

    fn announce(&self, step: usize) {
        if step < self.steps {
            for &i in self.batch_of(step) {
                self.ds.will_read(i);
            }
        }
    }

    fn fill(&self, step: usize, shards: &mut [Shard]) -> Result<(), TrainError> {
        let batch = self.batch_of(step);
        let global_step = self.first_global_step + (step - self.first_step);
        for (k, (shard, idx)) in shards
            .iter_mut()
            .zip(batch.chunks(shard_len(self.batch, self.shards)))
            .enumerate()
        {
            let mut rng = ChaCha8Rng::seed_from_u64(shard_seed(self.seed, global_step, k));
            shard.fill(self.ds, &self.norm, idx, Some((&mut rng, &self.aug)))?;
        }
        Ok(())
    }
}

/// Samples per shard of a batch.
pub(crate) fn shard_len(batch: usize, shards: usize) -> usize {
    batch.div_ceil(shards)
}

/// The augmentation generator's seed of shard `k` at optimizer step `global_step`.
pub(crate) fn shard_seed(seed: u64, global_step: usize, k: usize) -> u64 {
    seed ^ ((global_step as u64) << 8) ^ k as u64
}

/// The trainer's end of a running loader. Dropping it stops the thread.
pub(crate) struct Loader {
    filled: Receiver<Result<Vec<Shard>, TrainError>>,
    empty: SyncSender<Vec<Shard>>,
}

impl Loader {
    /// Starts the loader of `job` on a thread of `scope`.
    pub fn spawn<'scope>(scope: &'scope Scope<'scope, '_>, job: LoadJob<'scope>) -> Self {
        let (filled_tx, filled) = sync_channel(DEPTH);
        let (empty, empty_rx) = sync_channel::<Vec<Shard>>(DEPTH + 2);
        let per = shard_len(job.batch, job.shards);
        std::thread::Builder::new()
            .name("pfp-loader".into())
            .spawn_scoped(scope, move || {
                for step in job.first_step..job.first_step + LOOKAHEAD {
                    job.announce(step);
                }
                let mut fresh = DEPTH + 1;
                for step in job.first_step..job.steps {
                    job.announce(step + LOOKAHEAD);
                    let mut shards = if fresh > 0 {
                        fresh -= 1;
                        (0..job.shards)
                            .map(|_| Shard::new(per, job.recorded_action_weight))
                            .collect()
                    } else {
                        match empty_rx.recv() {
                            Ok(s) => s,
                            Err(_) => return,
                        }
                    };
                    let result = job.fill(step, &mut shards).map(|()| shards);
                    let failed = result.is_err();
                    if filled_tx.send(result).is_err() || failed {
                        return;
                    }
                }
            })
            .map(|_| Self { filled, empty })
            .unwrap_or_else(|e| {
                // No thread: hand the trainer an error on its first step.
                let (tx, filled) = sync_channel(1);
                let _ = tx.send(Err(TrainError::Config(format!(
                    "could not start the batch loader: {e}"
                ))));
                let (empty, _) = sync_channel(1);
                Self { filled, empty }
            })
    }

    /// The next step's shards, in order.
    pub fn next(&self) -> Result<Vec<Shard>, TrainError> {
        self.filled.recv().unwrap_or_else(|_| {
            Err(TrainError::Config(
                "the batch loader stopped before the epoch's end".into(),
            ))
        })
    }

    /// Hands used shards back for refilling.
    pub fn recycle(&self, shards: Vec<Shard>) {
        let _ = self.empty.try_send(shards);
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use pfp_dataset::{Episode, Step};
    use rand::seq::SliceRandom as _;

    use super::*;
    use crate::TrainConfig;

    fn dataset(dir: &std::path::Path) -> Dataset {
        for e in 0..3u8 {
            let mut ep = Episode::default();
            for t in 0..40u8 {
                ep.push(Step {
                    image: (0..96 * 96 * 3)
                        .map(|i| (i as u8).wrapping_mul(e + 1).wrapping_add(t))
                        .collect(),
                    proprio: [f32::from(t); 11],
                    action: [f32::from(e) * 0.01; 6],
                    state: [f32::from(t) / 100.0; 15],
                })
                .unwrap();
            }
            ep.write(dir, usize::from(e), true, false, 0, "train")
                .unwrap();
        }
        Dataset::open(&[dir.to_path_buf()]).unwrap()
    }

    #[test]
    fn the_loader_fills_exactly_what_the_workers_would_and_stops_when_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let ds = dataset(dir.path());
        let mut order: Vec<usize> = (0..ds.len()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(5));
        let cfg = TrainConfig::default();
        let norm = crate::normalizer_from(&ds, &order).unwrap();
        // Three shards of a batch of 16: 6, 6 and 4 samples.
        let (batch, shards, steps) = (16, 3, ds.len() / 16);
        std::thread::scope(|scope| {
            let loader = Loader::spawn(
                scope,
                LoadJob {
                    ds: &ds,
                    norm: norm.clone(),
                    order: &order,
                    batch,
                    shards,
                    first_step: 1,
                    steps,
                    first_global_step: 41,
                    seed: 9,
                    aug: cfg.aug_strength(),
                    recorded_action_weight: 1.0,
                },
            );
            for step in 1..steps - 2 {
                let got = loader.next().unwrap();
                let idx = &order[step * batch..(step + 1) * batch];
                for (k, part) in idx.chunks(6).enumerate() {
                    let mut want = Shard::new(6, 1.0);
                    let mut rng = ChaCha8Rng::seed_from_u64(shard_seed(9, 40 + step, k));
                    want.fill(&ds, &norm, part, Some((&mut rng, &cfg.aug_strength())))
                        .unwrap();
                    assert_eq!(got[k], want, "step {step}, shard {k}");
                }
                loader.recycle(got);
            }
            // Dropped before the epoch's end: the scope must still end.
        });
    }
}
