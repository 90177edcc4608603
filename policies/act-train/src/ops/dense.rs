//! Row-wise operations: linear layers, sums, activations, dropout, layer norm, scaling.

use pfp_net::matmul::{MatRef, matmul};
use rand::Rng;

use crate::tape::{Backward, Grads, Id, Tape};

/// LayerNorm's epsilon in PyTorch and LeRobot.
pub const LN_EPS: f32 = 1e-5;

struct Linear {
    x: Id,
    w: Id,
    b: Option<Id>,
    rows: usize,
    k: usize,
    n_out: usize,
}

impl Backward for Linear {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let (rows, k, n) = (self.rows, self.k, self.n_out);
        let (x, w) = (cx.value(self.x), cx.value(self.w));
        if let Some(dx) = cx.get(self.x) {
            matmul(dx, MatRef::rows(g, rows, n), MatRef::rows(w, n, k), true);
        }
        if let Some(dw) = cx.get(self.w) {
            matmul(
                dw,
                MatRef::rows(g, rows, n).t(),
                MatRef::rows(x, rows, k),
                true,
            );
        }
        if let Some(b) = self.b
            && let Some(db) = cx.get(b)
        {
            for row in g.chunks_exact(n) {
                for (d, v) in db.iter_mut().zip(row) {
                    *d += v;
                }
            }
        }
    }
}

struct Add {
    a: Id,
    b: Id,
}

impl Backward for Add {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        cx.add(self.a, g);
        cx.add(self.b, g);
    }
}

/// `a + b` where `b` repeats along `a`.
struct AddTiled {
    a: Id,
    b: Id,
}

impl Backward for AddTiled {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        cx.add(self.a, g);
        if let Some(db) = cx.get(self.b) {
            let n = db.len();
            for part in g.chunks_exact(n) {
                for (d, v) in db.iter_mut().zip(part) {
                    *d += v;
                }
            }
        }
    }
}

struct Relu {
    x: Id,
}

impl Backward for Relu {
    fn backward(&self, out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let y = cx.value(out);
        if let Some(dx) = cx.get(self.x) {
            for ((d, g), y) in dx.iter_mut().zip(g).zip(y) {
                if *y > 0.0 {
                    *d += g;
                }
            }
        }
    }
}

/// Multiplies by a fixed per-element factor (dropout's mask, a constant scale).
struct Mask {
    x: Id,
    mask: Vec<f32>,
}

impl Backward for Mask {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        if let Some(dx) = cx.get(self.x) {
            for ((d, g), m) in dx.iter_mut().zip(g).zip(&self.mask) {
                *d += g * m;
            }
        }
    }
}

struct Scale {
    x: Id,
    s: f32,
}

impl Backward for Scale {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        if let Some(dx) = cx.get(self.x) {
            for (d, g) in dx.iter_mut().zip(g) {
                *d += g * self.s;
            }
        }
    }
}

struct LayerNorm {
    x: Id,
    gamma: Id,
    beta: Id,
    d: usize,
    /// Per row: mean and 1/σ.
    stats: Vec<(f32, f32)>,
}

impl Backward for LayerNorm {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let d = self.d;
        let (x, gamma) = (cx.value(self.x), cx.value(self.gamma));
        let xhat = |r: usize, i: usize| {
            let (m, s) = self.stats[r];
            (x[r * d + i] - m) * s
        };
        if let Some(dg) = cx.get(self.gamma) {
            for (r, row) in g.chunks_exact(d).enumerate() {
                for (i, v) in row.iter().enumerate() {
                    dg[i] += v * xhat(r, i);
                }
            }
        }
        if let Some(db) = cx.get(self.beta) {
            for row in g.chunks_exact(d) {
                for (b, v) in db.iter_mut().zip(row) {
                    *b += v;
                }
            }
        }
        if let Some(dx) = cx.get(self.x) {
            let mut dxhat = vec![0.0f32; d];
            for (r, row) in g.chunks_exact(d).enumerate() {
                let (mut mean_d, mut mean_dx) = (0.0f32, 0.0f32);
                for i in 0..d {
                    dxhat[i] = row[i] * gamma[i];
                    mean_d += dxhat[i];
                    mean_dx += dxhat[i] * xhat(r, i);
                }
                mean_d /= d as f32;
                mean_dx /= d as f32;
                let s = self.stats[r].1;
                for i in 0..d {
                    dx[r * d + i] += s * (dxhat[i] - mean_d - xhat(r, i) * mean_dx);
                }
            }
        }
    }
}

impl Tape<'_> {
    /// `x (rows × k) · wᵀ + b`, `w` row-major `n_out × k` (PyTorch's layout).
    pub fn linear(&mut self, x: Id, rows: usize, w: Id, b: Option<Id>, n_out: usize) -> Id {
        let k = self.len(x) / rows.max(1);
        debug_assert_eq!(self.len(w), n_out * k);
        let mut y = match b {
            Some(b) => self.value(b).repeat(rows),
            None => vec![0.0; rows * n_out],
        };
        matmul(
            &mut y,
            MatRef::rows(self.value(x), rows, k),
            MatRef::rows(self.value(w), n_out, k).t(),
            true,
        );
        let inputs: Vec<Id> = [x, w].into_iter().chain(b).collect();
        self.push(
            y,
            &inputs,
            Linear {
                x,
                w,
                b,
                rows,
                k,
                n_out,
            },
        )
    }

    pub fn add(&mut self, a: Id, b: Id) -> Id {
        debug_assert_eq!(self.len(a), self.len(b));
        let y = self
            .value(a)
            .iter()
            .zip(self.value(b))
            .map(|(a, b)| a + b)
            .collect();
        self.push(y, &[a, b], Add { a, b })
    }

    /// `a + b`, `b` repeated along `a` (`a`'s length a multiple of `b`'s).
    pub fn add_tiled(&mut self, a: Id, b: Id) -> Id {
        let n = self.len(b);
        debug_assert_eq!(self.len(a) % n.max(1), 0);
        let bv = self.value(b);
        let y = self
            .value(a)
            .iter()
            .enumerate()
            .map(|(i, a)| a + bv[i % n])
            .collect();
        self.push(y, &[a, b], AddTiled { a, b })
    }

    pub fn relu(&mut self, x: Id) -> Id {
        let y = self.value(x).iter().map(|v| v.max(0.0)).collect();
        self.push(y, &[x], Relu { x })
    }

    pub fn scale(&mut self, x: Id, s: f32) -> Id {
        let y = self.value(x).iter().map(|v| v * s).collect();
        self.push(y, &[x], Scale { x, s })
    }

    /// Inverted dropout with probability `p` (`x` itself where `p` is 0).
    pub fn dropout(&mut self, x: Id, p: f32, rng: &mut impl Rng) -> Id {
        if p <= 0.0 {
            return x;
        }
        let keep = 1.0 / (1.0 - p);
        let mask: Vec<f32> = (0..self.len(x))
            .map(|_| if rng.random::<f32>() < p { 0.0 } else { keep })
            .collect();
        let y = self
            .value(x)
            .iter()
            .zip(&mask)
            .map(|(v, m)| v * m)
            .collect();
        self.push(y, &[x], Mask { x, mask })
    }

    /// Row-wise LayerNorm over `d` values with weight `gamma` and bias `beta`.
    pub fn layer_norm(&mut self, x: Id, gamma: Id, beta: Id, d: usize) -> Id {
        let (xv, g, b) = (self.value(x), self.value(gamma), self.value(beta));
        let mut y = vec![0.0f32; xv.len()];
        let mut stats = Vec::with_capacity(xv.len() / d);
        for (row, out) in xv.chunks_exact(d).zip(y.chunks_exact_mut(d)) {
            let mean = row.iter().sum::<f32>() / d as f32;
            let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d as f32;
            let inv = 1.0 / (var + LN_EPS).sqrt();
            for (i, o) in out.iter_mut().enumerate() {
                *o = (row[i] - mean) * inv * g[i] + b[i];
            }
            stats.push((mean, inv));
        }
        self.push(
            y,
            &[x, gamma, beta],
            LayerNorm {
                x,
                gamma,
                beta,
                d,
                stats,
            },
        )
    }
}
