//! Every tensor of ACT's state dict in one flat vector, by LeRobot's names: the trained
//! parameters, and the buffers that stay fixed (frozen batch norm, the CVAE encoder's
//! position table).

use std::collections::HashMap;
use std::ops::Range;

use pfp_net::adamw::{Coefficients, update_flat};

use crate::tape::{Id, Tape};

/// A named tensor of the flat vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub name: String,
    pub shape: Vec<usize>,
    pub range: Range<usize>,
    /// Trained (`false`: a buffer).
    pub trained: bool,
}

/// The flat vector and where each tensor lies in it.
#[derive(Debug, Clone, Default)]
pub struct ParamSet {
    pub entries: Vec<Entry>,
    pub data: Vec<f32>,
    index: HashMap<String, usize>,
}

impl ParamSet {
    /// Appends a zero tensor.
    pub fn add(&mut self, name: impl Into<String>, shape: &[usize], trained: bool) {
        let name = name.into();
        let start = self.data.len();
        let len: usize = shape.iter().product();
        self.data.resize(start + len, 0.0);
        self.index.insert(name.clone(), self.entries.len());
        self.entries.push(Entry {
            name,
            shape: shape.to_vec(),
            range: start..start + len,
            trained,
        });
    }

    pub fn entry(&self, name: &str) -> Option<&Entry> {
        self.index.get(name).map(|&i| &self.entries[i])
    }

    /// The range of `name`.
    ///
    /// # Panics
    /// If there is no such tensor: the model code asks only for names it added.
    pub fn range(&self, name: &str) -> Range<usize> {
        match self.entry(name) {
            Some(e) => e.range.clone(),
            None => panic!("no tensor `{name}`"),
        }
    }

    pub fn get(&self, name: &str) -> &[f32] {
        &self.data[self.range(name)]
    }

    pub fn get_mut(&mut self, name: &str) -> &mut [f32] {
        let r = self.range(name);
        &mut self.data[r]
    }

    /// Trained values in the set.
    pub fn trained_count(&self) -> usize {
        self.entries
            .iter()
            .filter(|e| e.trained)
            .map(|e| e.range.len())
            .sum()
    }

    /// The ranges of the trained tensors, in order.
    pub fn trained_ranges(&self) -> Vec<Range<usize>> {
        self.entries
            .iter()
            .filter(|e| e.trained)
            .map(|e| e.range.clone())
            .collect()
    }

    /// `name` on the tape: a parameter node for a trained tensor, a constant for a buffer.
    pub fn node<'a>(&'a self, tape: &mut Tape<'a>, name: &str) -> Id {
        self.node_part(tape, name, 0..self.range(name).len())
    }

    /// Values `part` of `name` on the tape (a packed projection's slice).
    pub fn node_part<'a>(&'a self, tape: &mut Tape<'a>, name: &str, part: Range<usize>) -> Id {
        let (start, trained) = match self.entry(name) {
            Some(e) => (e.range.start, e.trained),
            None => panic!("no tensor `{name}`"),
        };
        let r = start + part.start..start + part.end;
        if trained {
            tape.param(&self.data[r.clone()], r.start)
        } else {
            tape.constant_ref(&self.data[r])
        }
    }
}

/// Values per block of the gradient's norm.
const NORM_BLOCK: usize = 4096;

/// `Σ (Σ weight·grad)²` over `range`, in 16 f32 lanes (so the loop vectorises), the lanes
/// and the tail added in f64.
fn squares(grads: &[(&[f32], f32)], range: Range<usize>) -> f64 {
    const LANES: usize = 16;
    let mut lanes = [0.0f32; LANES];
    let whole = range.start + (range.len() / LANES) * LANES;
    let at = |i: usize| grads.iter().map(|(g, w)| g[i] * w).sum::<f32>();
    match grads {
        [(g0, w0), (g1, w1)] => {
            let (g0, g1) = (&g0[range.start..whole], &g1[range.start..whole]);
            for (a, b) in g0.chunks_exact(LANES).zip(g1.chunks_exact(LANES)) {
                for l in 0..LANES {
                    let g = a[l] * w0 + b[l] * w1;
                    lanes[l] += g * g;
                }
            }
        }
        _ => {
            for start in (range.start..whole).step_by(LANES) {
                for (l, lane) in lanes.iter_mut().enumerate() {
                    let g = at(start + l);
                    *lane += g * g;
                }
            }
        }
    }
    let tail: f64 = (whole..range.end).map(|i| f64::from(at(i)).powi(2)).sum();
    lanes.iter().map(|&x| f64::from(x)).sum::<f64>() + tail
}

/// AdamW over the trained values of the flat vector (pfp-net's update, with weight decay on
/// every trained value, as LeRobot's optimiser applies it), after clipping the gradient's
/// global norm.
#[derive(Debug, Clone, PartialEq)]
pub struct AdamW {
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    pub weight_decay: f32,
    pub step: u64,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

impl AdamW {
    pub fn new(len: usize, weight_decay: f32) -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
            step: 0,
            m: vec![0.0; len],
            v: vec![0.0; len],
        }
    }

    /// One update at learning rate `lr` of the values in `trained`, with the gradient
    /// `Σ weight·grad` over `grads`, scaled down to the global norm `clip_norm` where it is
    /// larger; `threads` parts, the result independent of their number. Returns the
    /// gradient's norm before clipping.
    pub fn update(
        &mut self,
        p: &mut [f32],
        grads: &[(&[f32], f32)],
        clip_norm: f32,
        trained: &[Range<usize>],
        lr: f32,
        threads: usize,
    ) -> f64 {
        let n = p.len();
        let blocks = n.div_ceil(NORM_BLOCK);
        let per_thread = blocks.div_ceil(threads.max(1)).max(1);
        // Fixed blocks, each summed in f32 lanes and added in f64 in order: the norm does not
        // depend on the number of threads.
        let norm = std::thread::scope(|s| {
            let hs: Vec<_> = (0..blocks)
                .step_by(per_thread)
                .map(|first| {
                    s.spawn(move || {
                        (first..(first + per_thread).min(blocks))
                            .map(|b| squares(grads, b * NORM_BLOCK..((b + 1) * NORM_BLOCK).min(n)))
                            .collect::<Vec<f64>>()
                    })
                })
                .collect();
            hs.into_iter()
                .flat_map(|h| h.join().unwrap_or_else(|_| vec![f64::NAN]))
                .sum::<f64>()
        })
        .sqrt();
        let scale = if norm > f64::from(clip_norm) {
            (f64::from(clip_norm) / norm) as f32
        } else {
            1.0
        };
        self.step += 1;
        let k = Coefficients::new(self.beta1, self.beta2, self.eps, lr, self.step);
        let shrink = 1.0 - lr * self.weight_decay;
        let segments: Vec<(Range<usize>, f32)> =
            trained.iter().map(|r| (r.clone(), shrink)).collect();
        let moments = (self.m.as_mut_slice(), self.v.as_mut_slice());
        update_flat(&k, p, moments, &segments, grads, scale, threads);
        norm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gradient_norm_matches_f64_and_not_the_thread_count() {
        let n = 3 * NORM_BLOCK + 37;
        let g0: Vec<f32> = (0..n)
            .map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5)
            .collect();
        let g1: Vec<f32> = (0..n)
            .map(|i| ((i * 104_729) % 997) as f32 * 2e-3 - 1.0)
            .collect();
        let grads: [(&[f32], f32); 2] = [(&g0, 0.5), (&g1, 0.5)];
        let exact = (0..n)
            .map(|i| (f64::from(g0[i]) * 0.5 + f64::from(g1[i]) * 0.5).powi(2))
            .sum::<f64>()
            .sqrt();
        let all: Vec<Range<usize>> = std::iter::once(0..n).collect();
        let mut norms = Vec::new();
        for threads in [1, 2, 3] {
            let mut adam = AdamW::new(n, 0.0);
            let mut p = vec![0.0f32; n];
            norms.push(adam.update(&mut p, &grads, 1e9, &all, 1e-3, threads));
        }
        assert!(
            (norms[0] - exact).abs() < 1e-5 * exact,
            "{} against {exact}",
            norms[0]
        );
        assert!(
            norms.iter().all(|x| x.to_bits() == norms[0].to_bits()),
            "{norms:?}"
        );
        // Three gradients take the general path, to the same norm.
        let half: Vec<f32> = g1.iter().map(|x| x * 0.5).collect();
        let three: [(&[f32], f32); 3] = [(&g0, 0.5), (&half, 0.5), (&half, 0.5)];
        let mut adam = AdamW::new(n, 0.0);
        let norm = adam.update(&mut vec![0.0; n], &three, 1e9, &all, 1e-3, 2);
        assert!(
            (norm - exact).abs() < 1e-5 * exact,
            "{norm} against {exact}"
        );
    }
}
