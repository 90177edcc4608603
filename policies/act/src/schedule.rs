//! One action per control step from action chunks, as LeRobot's `ACTPolicy.select_action`
//! does: either the first `n_action_steps` of a chunk, queued, and a new chunk when the queue
//! is empty, or temporal ensembling: a chunk every step, and each step's action the weighted
//! mean of every chunk's prediction for it, weight `exp(−coeff · i)` with `i = 0` the oldest.

use std::collections::VecDeque;

use crate::error::ActError;
use crate::forward::{ActInput, ChunkModel};

/// Temporal ensembling, computed online (Algorithm 2 of the ACT paper).
#[derive(Debug, Clone)]
pub struct TemporalEnsembler {
    weights: Vec<f64>,
    cumsum: Vec<f64>,
    /// The running mean for each coming step, and how many chunks it holds.
    actions: VecDeque<(Vec<f64>, usize)>,
}

impl TemporalEnsembler {
    pub fn new(coeff: f64, chunk_size: usize) -> Self {
        let weights: Vec<f64> = (0..chunk_size).map(|i| (-coeff * i as f64).exp()).collect();
        let cumsum = weights
            .iter()
            .scan(0.0, |s, w| {
                *s += w;
                Some(*s)
            })
            .collect();
        Self {
            weights,
            cumsum,
            actions: VecDeque::new(),
        }
    }

    /// Forgets the episode so far.
    pub fn reset(&mut self) {
        self.actions.clear();
    }

    /// Adds this step's chunk (`chunk_size` actions from now on) and returns this step's action.
    pub fn update(&mut self, chunk: &[Vec<f32>]) -> Vec<f32> {
        let wide = |a: &[f32]| a.iter().map(|&v| f64::from(v)).collect::<Vec<f64>>();
        if self.actions.is_empty() {
            self.actions = chunk.iter().map(|a| (wide(a), 1)).collect();
        } else {
            for ((mean, n), new) in self.actions.iter_mut().zip(chunk) {
                let (before, w, after) = (self.cumsum[*n - 1], self.weights[*n], self.cumsum[*n]);
                for (m, v) in mean.iter_mut().zip(new) {
                    *m = (*m * before + f64::from(*v) * w) / after;
                }
                *n = (*n + 1).min(self.weights.len());
            }
            if let Some(last) = chunk.last() {
                self.actions.push_back((wide(last), 1));
            }
        }
        self.actions
            .pop_front()
            .map(|(m, _)| m.iter().map(|&v| v as f32).collect())
            .unwrap_or_default()
    }
}

/// How chunks become steps.
#[derive(Debug, Clone)]
enum Schedule {
    Queue(VecDeque<Vec<f32>>),
    Ensemble(TemporalEnsembler),
}

/// ACT stepped one action at a time, with the checkpoint's chunking.
pub struct ActRunner {
    net: Box<dyn ChunkModel>,
    schedule: Schedule,
    /// Chunks predicted since the last reset.
    pub chunks: u64,
}

impl std::fmt::Debug for ActRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ActRunner")
            .field("chunks", &self.chunks)
            .finish_non_exhaustive()
    }
}

impl ActRunner {
    pub fn new(net: Box<dyn ChunkModel>) -> Self {
        let c = net.config();
        let schedule = match c.temporal_ensemble_coeff {
            Some(coeff) => Schedule::Ensemble(TemporalEnsembler::new(coeff, c.chunk_size)),
            None => Schedule::Queue(VecDeque::new()),
        };
        Self {
            net,
            schedule,
            chunks: 0,
        }
    }

    /// A new episode: queued or ensembled actions are dropped.
    pub fn reset(&mut self) {
        match &mut self.schedule {
            Schedule::Queue(q) => q.clear(),
            Schedule::Ensemble(e) => e.reset(),
        }
    }

    /// Whether the next [`Self::step`] predicts a chunk (and so reads its input): every step
    /// when ensembling, else when the queue is empty.
    pub fn needs_chunk(&self) -> bool {
        match &self.schedule {
            Schedule::Ensemble(_) => true,
            Schedule::Queue(q) => q.is_empty(),
        }
    }

    /// This step's action (real units), predicting a chunk when the schedule needs one (the
    /// input is read only then, see [`Self::needs_chunk`]).
    pub fn step(&mut self, input: &ActInput<'_>) -> Result<Vec<f32>, ActError> {
        let n = self.net.config().n_action_steps;
        match &mut self.schedule {
            Schedule::Ensemble(e) => {
                let chunk = self.net.predict_chunk(input)?;
                self.chunks += 1;
                Ok(e.update(&chunk))
            }
            Schedule::Queue(q) => {
                if q.is_empty() {
                    let chunk = self.net.predict_chunk(input)?;
                    self.chunks += 1;
                    q.extend(chunk.into_iter().take(n));
                }
                Ok(q.pop_front().unwrap_or_default())
            }
        }
    }
}

/// A model run with temporal ensembling whatever its `config.json` says (`n_action_steps`
/// 1, weight `exp(−coeff · i)`), as LeRobot's `--policy.temporal_ensemble_coeff` override
/// does. The chunks are the model's own.
pub struct Ensembled {
    net: Box<dyn ChunkModel>,
    config: crate::ActConfig,
}

impl Ensembled {
    /// `net` with ensembling at `coeff`; a coefficient that is not a finite number is an
    /// error.
    pub fn new(net: Box<dyn ChunkModel>, coeff: f64) -> Result<Self, ActError> {
        if !coeff.is_finite() {
            return Err(ActError::Setting(format!(
                "the temporal ensembling coefficient must be a finite number, not {coeff}"
            )));
        }
        let mut config = net.config().clone();
        config.temporal_ensemble_coeff = Some(coeff);
        config.n_action_steps = 1;
        Ok(Self { net, config })
    }
}

impl ChunkModel for Ensembled {
    fn config(&self) -> &crate::ActConfig {
        &self.config
    }

    fn predict_chunk(&mut self, input: &ActInput<'_>) -> Result<Vec<Vec<f32>>, ActError> {
        self.net.predict_chunk(input)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The online ensemble equals the offline weighted mean over every chunk that predicted
    /// each step, the oldest weighted `exp(0)`.
    #[test]
    fn online_ensembling_equals_the_offline_weighted_mean() {
        let (chunk_size, steps, coeff) = (4usize, 9usize, 0.3f64);
        // chunks[t][i]: the prediction made at step t for step t + i.
        let chunks: Vec<Vec<Vec<f32>>> = (0..steps)
            .map(|t| {
                (0..chunk_size)
                    .map(|i| vec![(t * 10 + i) as f32, ((t * 7 + 3 * i) % 5) as f32])
                    .collect()
            })
            .collect();
        let mut e = TemporalEnsembler::new(coeff, chunk_size);
        for (t, chunk) in chunks.iter().enumerate() {
            let got = e.update(chunk);
            let first = t.saturating_sub(chunk_size - 1);
            let (mut num, mut den) = (vec![0.0f64; 2], 0.0f64);
            for (k, made_at) in (first..=t).enumerate() {
                let w = (-coeff * k as f64).exp();
                for (n, v) in num.iter_mut().zip(&chunks[made_at][t - made_at]) {
                    *n += w * f64::from(*v);
                }
                den += w;
            }
            for (g, n) in got.iter().zip(&num) {
                assert!(
                    (f64::from(*g) - n / den).abs() < 1e-4,
                    "step {t}: {got:?} vs {num:?}/{den}"
                );
            }
        }
        e.reset();
        assert_eq!(e.update(&chunks[5]), chunks[5][0]);
    }

    /// The override turns a queueing checkpoint into an ensembling one: a chunk every step.
    #[test]
    fn the_ensembling_override_predicts_a_chunk_every_step() {
        let f = crate::fixture::Fixture::tiny();
        assert!(f.temporal_ensemble_coeff.is_none() && f.n_action_steps > 1);
        let dir = tempfile::tempdir().unwrap();
        f.write(dir.path()).unwrap();
        let ck = crate::Checkpoint::open(dir.path()).unwrap();
        let net = crate::ActNet::load(&ck).unwrap();
        let mut runner = ActRunner::new(Box::new(Ensembled::new(Box::new(net), 0.01).unwrap()));
        let image = vec![128u8; 3 * 32 * 32];
        let state = [0.0f32; 6];
        for _ in 0..3 {
            assert!(runner.needs_chunk());
            let input = ActInput {
                images: vec![&image[..]],
                state: Some(&state[..]),
                env_state: None,
            };
            runner.step(&input).unwrap();
        }
        assert_eq!(runner.chunks, 3);
        let net = crate::ActNet::load(&ck).unwrap();
        let e = Ensembled::new(Box::new(net), f64::NAN).err().unwrap();
        assert!(e.to_string().contains("finite"), "{e}");
    }
}
