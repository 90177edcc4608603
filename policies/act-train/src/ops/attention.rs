//! Scaled dot-product attention over projected queries, keys and values, per sample and
//! head, with an optional key padding mask and dropout on the attention weights (as
//! `nn.MultiheadAttention` applies them in training).

use rand::Rng;

use crate::tape::{Backward, Grads, Id, Tape};

/// The shapes of one attention call: `n` samples of `nq` query rows and `nk` key rows,
/// `d` wide, in `heads` heads.
#[derive(Debug, Clone, Copy)]
pub struct AttnShape {
    pub n: usize,
    pub nq: usize,
    pub nk: usize,
    pub d: usize,
    pub heads: usize,
}

struct Attention {
    q: Id,
    k: Id,
    v: Id,
    s: AttnShape,
    /// Softmax weights, `[n][heads][nq][nk]`.
    p: Vec<f32>,
    /// Dropout's factors on the weights (empty: no dropout).
    drop: Vec<f32>,
}

impl Attention {
    fn weight(&self, i: usize) -> f32 {
        if self.drop.is_empty() {
            self.p[i]
        } else {
            self.p[i] * self.drop[i]
        }
    }
}

impl Backward for Attention {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let AttnShape {
            n,
            nq,
            nk,
            d,
            heads,
        } = self.s;
        let hd = d / heads;
        let scale = 1.0 / (hd as f32).sqrt();
        let (q, k, v) = (cx.value(self.q), cx.value(self.k), cx.value(self.v));
        let mut dq = vec![0.0f32; q.len()];
        let mut dk = vec![0.0f32; k.len()];
        let mut dv = vec![0.0f32; v.len()];
        let mut ds = vec![0.0f32; nk];
        for b in 0..n {
            for h in 0..heads {
                let o = h * hd;
                for i in 0..nq {
                    let base = ((b * heads + h) * nq + i) * nk;
                    let gi = &g[(b * nq + i) * d + o..][..hd];
                    // dP = dO·Vᵀ (through dropout), dV += Pᵀ·dO.
                    let mut dot = 0.0f32;
                    for j in 0..nk {
                        let row = (b * nk + j) * d + o;
                        let vj = &v[row..][..hd];
                        let mut dp: f32 = gi.iter().zip(vj).map(|(a, b)| a * b).sum();
                        if !self.drop.is_empty() {
                            dp *= self.drop[base + j];
                        }
                        ds[j] = dp;
                        dot += dp * self.p[base + j];
                        let w = self.weight(base + j);
                        for (d, g) in dv[row..][..hd].iter_mut().zip(gi) {
                            *d += w * g;
                        }
                    }
                    // dS = P ∘ (dP − Σ dP·P), then dQ += dS·K·scale, dK += dSᵀ·Q·scale.
                    let qi = &q[(b * nq + i) * d + o..][..hd];
                    let dqi_at = (b * nq + i) * d + o;
                    for j in 0..nk {
                        let s = self.p[base + j] * (ds[j] - dot) * scale;
                        if s == 0.0 {
                            continue;
                        }
                        let row = (b * nk + j) * d + o;
                        for t in 0..hd {
                            dq[dqi_at + t] += s * k[row + t];
                            dk[row + t] += s * qi[t];
                        }
                    }
                }
            }
        }
        cx.add(self.q, &dq);
        cx.add(self.k, &dk);
        cx.add(self.v, &dv);
    }
}

impl Tape<'_> {
    /// `softmax(Q·Kᵀ/√(d/heads))·V` per sample and head. `key_pad[b·nk + j]` excludes key
    /// `j` of sample `b`; `dropout` zeroes weights with that probability (0: none).
    pub fn attention(
        &mut self,
        (q, k, v): (Id, Id, Id),
        s: AttnShape,
        key_pad: Option<&[bool]>,
        dropout: f32,
        rng: &mut impl Rng,
    ) -> Id {
        let AttnShape {
            n,
            nq,
            nk,
            d,
            heads,
        } = s;
        let hd = d / heads;
        let scale = 1.0 / (hd as f32).sqrt();
        let (qv, kv, vv) = (self.value(q), self.value(k), self.value(v));
        let mut p = vec![0.0f32; n * heads * nq * nk];
        let mut drop = Vec::new();
        if dropout > 0.0 {
            let keep = 1.0 / (1.0 - dropout);
            drop = (0..p.len())
                .map(|_| {
                    if rng.random::<f32>() < dropout {
                        0.0
                    } else {
                        keep
                    }
                })
                .collect();
        }
        let mut y = vec![0.0f32; n * nq * d];
        for b in 0..n {
            for h in 0..heads {
                let o = h * hd;
                for i in 0..nq {
                    let base = ((b * heads + h) * nq + i) * nk;
                    let qi = &qv[(b * nq + i) * d + o..][..hd];
                    let row = &mut p[base..base + nk];
                    let mut max = f32::NEG_INFINITY;
                    for (j, s) in row.iter_mut().enumerate() {
                        if key_pad.is_some_and(|m| m[b * nk + j]) {
                            *s = f32::NEG_INFINITY;
                            continue;
                        }
                        let kj = &kv[(b * nk + j) * d + o..][..hd];
                        *s = qi.iter().zip(kj).map(|(a, b)| a * b).sum::<f32>() * scale;
                        max = max.max(*s);
                    }
                    let mut total = 0.0f32;
                    for s in row.iter_mut() {
                        *s = if *s == f32::NEG_INFINITY {
                            0.0
                        } else {
                            (*s - max).exp()
                        };
                        total += *s;
                    }
                    for s in row.iter_mut() {
                        *s /= total;
                    }
                    let out = &mut y[(b * nq + i) * d + o..][..hd];
                    for j in 0..nk {
                        let w = if drop.is_empty() {
                            row[j]
                        } else {
                            row[j] * drop[base + j]
                        };
                        if w == 0.0 {
                            continue;
                        }
                        let vj = &vv[(b * nk + j) * d + o..][..hd];
                        for (r, v) in out.iter_mut().zip(vj) {
                            *r += w * v;
                        }
                    }
                }
            }
        }
        self.push(
            y,
            &[q, k, v],
            Attention {
                q,
                k,
                v,
                s,
                p,
                drop,
            },
        )
    }
}
