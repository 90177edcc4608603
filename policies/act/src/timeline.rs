//! Chunks that arrive late: when a chunk takes longer than a control period, inference runs
//! off the control thread, and each chunk comes back some steps after the observation it was
//! predicted from. The timeline places every chunk at the step of its observation, so that
//! step `t` takes entry `t − start` of a chunk that started at `start`.
//!
//! * Temporal ensembling: step `t`'s action is the weighted mean over every chunk that covers
//!   `t`, weight `exp(−coeff · k)` with `k = 0` the oldest, as in [`crate::TemporalEnsembler`]
//!   (fed a chunk every step, the two agree).
//! * Queue (`n_action_steps`): the newest chunk's entries `0 .. n_action_steps`; a new chunk
//!   is asked for `lead` steps before they run out, so that it arrives in time.
//!
//! Where no chunk covers a step, there is no action: the caller holds the arm.

use std::collections::VecDeque;

/// How the timeline turns chunks into steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Blend {
    Ensemble { coeff: f64 },
    Queue { n_action_steps: usize },
}

/// The chunks that still cover a coming step, oldest first, each with its start step.
#[derive(Debug, Clone)]
pub struct ChunkTimeline {
    blend: Blend,
    chunks: VecDeque<(u64, Vec<Vec<f32>>)>,
}

impl ChunkTimeline {
    pub fn new(blend: Blend) -> Self {
        Self {
            blend,
            chunks: VecDeque::new(),
        }
    }

    /// Forgets every chunk (a new episode).
    pub fn reset(&mut self) {
        self.chunks.clear();
    }

    /// A chunk predicted from the observation of step `start`. Chunks must come in order of
    /// their start; an older one than the newest is dropped.
    pub fn add(&mut self, start: u64, chunk: Vec<Vec<f32>>) {
        if self.chunks.back().is_some_and(|(s, _)| *s >= start) {
            return;
        }
        self.chunks.push_back((start, chunk));
    }

    /// Steps a chunk starting at `start` is used for.
    fn span(&self, start: u64, len: usize) -> std::ops::Range<u64> {
        let n = match self.blend {
            Blend::Ensemble { .. } => len,
            Blend::Queue { n_action_steps } => n_action_steps.min(len),
        };
        start..start + n as u64
    }

    /// Step `step`'s action, where a chunk covers it. Chunks that end before `step` are
    /// dropped.
    pub fn action(&mut self, step: u64) -> Option<Vec<f32>> {
        while let Some((s, c)) = self.chunks.front() {
            if self.span(*s, c.len()).end <= step {
                self.chunks.pop_front();
            } else {
                break;
            }
        }
        match self.blend {
            Blend::Queue { .. } => {
                let (s, c) = self.chunks.back()?;
                let i = usize::try_from(step.checked_sub(*s)?).ok()?;
                self.span(*s, c.len()).contains(&step).then(|| c[i].clone())
            }
            Blend::Ensemble { coeff } => {
                let mut sum: Vec<f64> = Vec::new();
                let (mut den, mut k) = (0.0f64, 0i32);
                for (s, c) in &self.chunks {
                    let Some(i) = step.checked_sub(*s).and_then(|i| usize::try_from(i).ok()) else {
                        continue;
                    };
                    let Some(row) = c.get(i) else { continue };
                    let w = (-coeff * f64::from(k)).exp();
                    sum.resize(row.len(), 0.0);
                    for (acc, v) in sum.iter_mut().zip(row) {
                        *acc += w * f64::from(*v);
                    }
                    den += w;
                    k += 1;
                }
                (k > 0).then(|| sum.iter().map(|v| (v / den) as f32).collect())
            }
        }
    }

    /// Whether a new chunk should be asked for at `step`, given that one takes about `lead`
    /// steps to come back. Ensembling wants one every step.
    pub fn wants_chunk(&self, step: u64, lead: u64) -> bool {
        match self.blend {
            Blend::Ensemble { .. } => true,
            Blend::Queue { .. } => match self.chunks.back() {
                None => true,
                Some((s, c)) => step + lead >= self.span(*s, c.len()).end,
            },
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::TemporalEnsembler;

    fn chunk(t: u64, len: usize) -> Vec<Vec<f32>> {
        (0..len)
            .map(|i| {
                vec![
                    (t * 10 + i as u64) as f32,
                    ((t * 7 + 3 * i as u64) % 5) as f32,
                ]
            })
            .collect()
    }

    #[test]
    fn a_chunk_every_step_ensembles_as_lerobot_does() {
        let (len, coeff) = (4, 0.3);
        let mut online = TemporalEnsembler::new(coeff, len);
        let mut timeline = ChunkTimeline::new(Blend::Ensemble { coeff });
        for t in 0..12u64 {
            let c = chunk(t, len);
            let want = online.update(&c);
            timeline.add(t, c);
            let got = timeline.action(t).unwrap();
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-4, "step {t}: {got:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn late_chunks_are_placed_at_their_observations_step() {
        let mut timeline = ChunkTimeline::new(Blend::Queue { n_action_steps: 3 });
        assert!(timeline.wants_chunk(0, 2));
        assert_eq!(timeline.action(0), None, "nothing yet: hold");
        // The chunk of step 0 comes back at step 2: its entry 2 is step 2's action.
        timeline.add(0, chunk(0, 5));
        assert_eq!(timeline.action(2).unwrap(), chunk(0, 5)[2]);
        // Two steps before the queue runs out (step 3), the next chunk is due.
        assert!(timeline.wants_chunk(1, 2));
        assert!(!timeline.wants_chunk(0, 2));
        assert_eq!(timeline.action(3), None, "n_action_steps used up");
        timeline.add(2, chunk(2, 5));
        assert_eq!(timeline.action(3).unwrap(), chunk(2, 5)[1]);
        // An older chunk arriving later is not used.
        timeline.add(1, chunk(1, 5));
        assert_eq!(timeline.action(4).unwrap(), chunk(2, 5)[2]);
    }

    #[test]
    fn ensembling_late_chunks_weighs_the_oldest_most() {
        let coeff = 0.5;
        let mut timeline = ChunkTimeline::new(Blend::Ensemble { coeff });
        timeline.add(0, chunk(0, 4));
        timeline.add(2, chunk(2, 4));
        let got = timeline.action(3).unwrap();
        let (a, b) = (chunk(0, 4)[3][0], chunk(2, 4)[1][0]);
        let w = (-coeff).exp();
        let want = (f64::from(a) + w * f64::from(b)) / (1.0 + w);
        assert!((f64::from(got[0]) - want).abs() < 1e-4);
        assert_eq!(timeline.action(5).unwrap(), chunk(2, 4)[3]);
        assert_eq!(timeline.action(6), None);
    }
}
