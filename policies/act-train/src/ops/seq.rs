//! Token sequences and the losses: sequences joined and picked per sample, the CVAE's
//! reparameterised latent, its KL divergence, and the padded L1 on an action chunk.

use crate::tape::{Backward, Grads, Id, Tape};

struct Concat {
    /// Each part and its tokens per sample.
    parts: Vec<(Id, usize)>,
    n: usize,
    d: usize,
}

impl Backward for Concat {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let total: usize = self.parts.iter().map(|p| p.1).sum();
        let mut start = 0;
        for &(id, t) in &self.parts {
            if let Some(dx) = cx.get(id) {
                for b in 0..self.n {
                    let src = &g[(b * total + start) * self.d..][..t * self.d];
                    for (d, v) in dx[b * t * self.d..][..t * self.d].iter_mut().zip(src) {
                        *d += v;
                    }
                }
            }
            start += t;
        }
    }
}

struct Take {
    x: Id,
    tokens: usize,
    index: usize,
    d: usize,
}

impl Backward for Take {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        if let Some(dx) = cx.get(self.x) {
            for (b, row) in g.chunks_exact(self.d).enumerate() {
                let at = (b * self.tokens + self.index) * self.d;
                for (d, v) in dx[at..at + self.d].iter_mut().zip(row) {
                    *d += v;
                }
            }
        }
    }
}

struct Reparam {
    params: Id,
    latent: usize,
    eps: Vec<f32>,
}

impl Backward for Reparam {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let l = self.latent;
        let p = cx.value(self.params);
        if let Some(dp) = cx.get(self.params) {
            for (b, row) in g.chunks_exact(l).enumerate() {
                for i in 0..l {
                    let log_var = p[b * 2 * l + l + i];
                    let e = self.eps[b * l + i];
                    dp[b * 2 * l + i] += row[i];
                    dp[b * 2 * l + l + i] += row[i] * e * 0.5 * (0.5 * log_var).exp();
                }
            }
        }
    }
}

struct Kl {
    params: Id,
    latent: usize,
}

impl Backward for Kl {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let l = self.latent;
        let p = cx.value(self.params);
        let n = p.len() / (2 * l);
        let s = g[0] / n as f32;
        if let Some(dp) = cx.get(self.params) {
            for b in 0..n {
                for i in 0..l {
                    let (mu, lv) = (p[b * 2 * l + i], p[b * 2 * l + l + i]);
                    dp[b * 2 * l + i] += s * mu;
                    dp[b * 2 * l + l + i] += s * 0.5 * (lv.exp() - 1.0);
                }
            }
        }
    }
}

struct L1 {
    pred: Id,
    target: Vec<f32>,
    weight: Vec<f32>,
    count: f32,
}

impl Backward for L1 {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let p = cx.value(self.pred);
        let s = g[0] / self.count;
        if let Some(dp) = cx.get(self.pred) {
            for i in 0..dp.len() {
                let diff = p[i] - self.target[i];
                if diff != 0.0 {
                    dp[i] += s * self.weight[i] * diff.signum();
                }
            }
        }
    }
}

impl Tape<'_> {
    /// Per sample, the tokens of each part in turn: part `(id, t)` holds `n · t` rows of
    /// `d`, sample-major.
    pub fn concat_tokens(&mut self, parts: &[(Id, usize)], n: usize, d: usize) -> Id {
        let total: usize = parts.iter().map(|p| p.1).sum();
        let mut y = vec![0.0f32; n * total * d];
        let mut start = 0;
        for &(id, t) in parts {
            debug_assert_eq!(self.len(id), n * t * d);
            let v = self.value(id);
            for b in 0..n {
                y[(b * total + start) * d..][..t * d].copy_from_slice(&v[b * t * d..][..t * d]);
            }
            start += t;
        }
        let ids: Vec<Id> = parts.iter().map(|p| p.0).collect();
        self.push(
            y,
            &ids,
            Concat {
                parts: parts.to_vec(),
                n,
                d,
            },
        )
    }

    /// Token `index` of each sample of `x` (`tokens` per sample, `d` wide).
    pub fn take_token(&mut self, x: Id, tokens: usize, index: usize, d: usize) -> Id {
        let n = self.len(x) / (tokens * d);
        let v = self.value(x);
        let y = (0..n)
            .flat_map(|b| v[(b * tokens + index) * d..][..d].iter().copied())
            .collect();
        self.push(
            y,
            &[x],
            Take {
                x,
                tokens,
                index,
                d,
            },
        )
    }

    /// `μ + exp(log σ² / 2) · ε` from rows `[μ (latent), log σ² (latent)]`, `eps` standard
    /// normal draws (`n × latent`).
    pub fn reparam(&mut self, params: Id, latent: usize, eps: Vec<f32>) -> Id {
        let p = self.value(params);
        let y = eps
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let (b, j) = (i / latent, i % latent);
                p[b * 2 * latent + j] + (0.5 * p[b * 2 * latent + latent + j]).exp() * e
            })
            .collect();
        self.push(
            y,
            &[params],
            Reparam {
                params,
                latent,
                eps,
            },
        )
    }

    /// The KL divergence of `N(μ, σ²)` from `N(0, 1)`, summed over the latent and averaged
    /// over the samples (LeRobot's `kld`).
    pub fn kl(&mut self, params: Id, latent: usize) -> Id {
        let p = self.value(params);
        let n = p.len() / (2 * latent);
        let mut total = 0.0f64;
        for row in p.chunks_exact(2 * latent) {
            for i in 0..latent {
                let (mu, lv) = (row[i], row[latent + i]);
                total += f64::from(-0.5 * (1.0 + lv - mu * mu - lv.exp()));
            }
        }
        let y = vec![(total / n.max(1) as f64) as f32];
        self.push(y, &[params], Kl { params, latent })
    }

    /// `Σ weight·|pred − target| / count` (LeRobot's L1 with padded actions weighted 0,
    /// averaged over every element).
    pub fn l1(&mut self, pred: Id, target: Vec<f32>, weight: Vec<f32>) -> Id {
        let count = target.len().max(1) as f32;
        let p = self.value(pred);
        let total: f64 = p
            .iter()
            .zip(&target)
            .zip(&weight)
            .map(|((p, t), w)| f64::from(w * (p - t).abs()))
            .sum();
        let y = vec![(total / f64::from(count)) as f32];
        self.push(
            y,
            &[pred],
            L1 {
                pred,
                target,
                weight,
                count,
            },
        )
    }
}
