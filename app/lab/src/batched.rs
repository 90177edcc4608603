//! Batched evaluation: each worker keeps `batch` episodes in flight, each in its own
//! simulator, and steps them in lockstep with one batched inference per step; a finished
//! episode's slot takes the next episode at once. Every episode runs exactly as
//! [`crate::rollout::run_one`] runs it (reset with its own seed, observe, act, tally, step),
//! so the outcomes equal unbatched ones wherever the policy's batched rows equal its single
//! calls (a test checks it for the shipped model).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use pfp_api::Observation;
use pfp_sim::{Env, EpisodeStatus, SimPaths};

use pfp_deploy::policy::AnyPolicy;

use crate::tally::{EpisodeResult, StepTimes, Tally};

/// An episode in flight.
struct Slot {
    index: usize,
    seed: u64,
    status: EpisodeStatus,
    tally: Tally,
}

/// What every worker shares.
pub struct Batch<'a> {
    pub paths: &'a SimPaths,
    pub domain: &'a str,
    /// Each episode's seed, in episode order.
    pub seeds: &'a [u64],
    pub batch: usize,
    /// Called with each finished episode's result; an error stops the evaluation.
    pub progress: &'a (dyn Fn(&EpisodeResult) -> anyhow::Result<()> + Sync),
    /// Where the steps' time goes (summed over workers).
    pub times: &'a StepTimes,
}

impl Batch<'_> {
    /// Runs every episode on `workers` threads, each with its own policy from `load`; results
    /// in episode order.
    pub fn run(
        &self,
        workers: usize,
        load: &(dyn Fn() -> anyhow::Result<Box<dyn AnyPolicy>> + Sync),
    ) -> anyhow::Result<Vec<Option<EpisodeResult>>> {
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<EpisodeResult>>> = Mutex::new(vec![None; self.seeds.len()]);
        crate::parallel::on_workers(workers.clamp(1, self.seeds.len().max(1)), &|_| {
            self.worker(&next, &results, load()?)
        })?;
        results
            .into_inner()
            .map_err(|_| anyhow::anyhow!("a worker panicked"))
    }

    fn worker(
        &self,
        next: &AtomicUsize,
        results: &Mutex<Vec<Option<EpisodeResult>>>,
        mut policy: Box<dyn AnyPolicy>,
    ) -> anyhow::Result<()> {
        let mut envs: Vec<Env> = Vec::new();
        let mut slots: Vec<Option<Slot>> = Vec::new();
        loop {
            // Fill the free slots (a simulator per slot, made on first use).
            for k in 0..self.batch {
                if slots.get(k).is_some_and(Option::is_some) {
                    continue;
                }
                let index = next.fetch_add(1, Ordering::Relaxed);
                let Some(&seed) = self.seeds.get(index) else {
                    break;
                };
                if envs.len() <= k {
                    envs.push(Env::new(self.paths)?);
                    slots.push(None);
                }
                let status = envs[k].reset(seed, self.domain)?;
                policy.reset();
                slots[k] = Some(Slot {
                    index,
                    seed,
                    status,
                    tally: Tally::default(),
                });
            }
            let active: Vec<usize> = (0..slots.len())
                .filter(|&k| slots[k].as_ref().is_some_and(|s| !s.status.done))
                .collect();
            // Episodes that ended at reset (none do today) finish without a step.
            for k in 0..slots.len() {
                if slots[k].as_ref().is_some_and(|s| s.status.done) {
                    self.finish(slots[k].take(), results)?;
                }
            }
            if active.is_empty() {
                if slots.iter().all(Option::is_none) {
                    return Ok(());
                }
                continue;
            }
            let t = Instant::now();
            let observations: Vec<Observation> = active
                .iter()
                .map(|&k| envs[k].observation())
                .collect::<Result<_, _>>()?;
            let rendered = Instant::now();
            let outputs = policy.act_batch(&observations)?;
            let inferred = Instant::now();
            anyhow::ensure!(
                outputs.len() == active.len(),
                "the policy returned {} outputs for {} observations",
                outputs.len(),
                active.len()
            );
            for (&k, (action, predicted)) in active.iter().zip(outputs) {
                let env = &mut envs[k];
                if let Some(slot) = slots[k].as_mut() {
                    slot.tally.add(env, predicted);
                    slot.status = env.step(action);
                }
                if slots[k].as_ref().is_some_and(|s| s.status.done) {
                    self.finish(slots[k].take(), results)?;
                }
            }
            self.times.add(
                rendered - t,
                inferred - rendered,
                inferred.elapsed(),
                active.len() as u64,
            );
        }
    }

    fn finish(
        &self,
        slot: Option<Slot>,
        results: &Mutex<Vec<Option<EpisodeResult>>>,
    ) -> anyhow::Result<()> {
        let Some(slot) = slot else {
            return Ok(());
        };
        let result = slot.tally.result(slot.seed, &slot.status);
        (self.progress)(&result)?;
        results
            .lock()
            .map_err(|_| anyhow::anyhow!("a worker panicked"))?[slot.index] = Some(result);
        Ok(())
    }
}
