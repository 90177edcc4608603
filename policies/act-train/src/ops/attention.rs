//! Scaled dot-product attention over projected queries, keys and values, per sample and
//! head, with an optional key padding mask and dropout on the attention weights (as
//! `nn.MultiheadAttention` applies them in training).

use pfp_net::matmul::{MatRef, matmul};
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

/// `[n][nq][heads·hd]` rows to head-major blocks `[n][heads][nq][hd]`, or back (`merge`).
fn heads(x: &[f32], n: usize, rows: usize, heads: usize, hd: usize, merge: bool) -> Vec<f32> {
    let d = heads * hd;
    let mut out = vec![0.0f32; x.len()];
    for b in 0..n {
        for i in 0..rows {
            for h in 0..heads {
                let row = (b * rows + i) * d + h * hd;
                let blk = ((b * heads + h) * rows + i) * hd;
                if merge {
                    out[row..row + hd].copy_from_slice(&x[blk..blk + hd]);
                } else {
                    out[blk..blk + hd].copy_from_slice(&x[row..row + hd]);
                }
            }
        }
    }
    out
}

impl Backward for Attention {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let AttnShape {
            n,
            nq,
            nk,
            d,
            heads: nh,
        } = self.s;
        let hd = d / nh;
        let scale = 1.0 / (hd as f32).sqrt();
        let (q, k, v) = (
            heads(cx.value(self.q), n, nq, nh, hd, false),
            heads(cx.value(self.k), n, nk, nh, hd, false),
            heads(cx.value(self.v), n, nk, nh, hd, false),
        );
        let go = heads(g, n, nq, nh, hd, false);
        let (mut dq, mut dk, mut dv) = (
            vec![0.0f32; q.len()],
            vec![0.0f32; k.len()],
            vec![0.0f32; v.len()],
        );
        let (mut dp, mut w) = (vec![0.0f32; nq * nk], vec![0.0f32; nq * nk]);
        for bh in 0..n * nh {
            let (qs, ks) = (bh * nq * hd, bh * nk * hd);
            let ps = bh * nq * nk;
            let p = &self.p[ps..ps + nq * nk];
            for (i, wi) in w.iter_mut().enumerate() {
                *wi = self.weight(ps + i);
            }
            let gob = &go[qs..qs + nq * hd];
            // dW = dO·Vᵀ, dV = Wᵀ·dO (W the weights after dropout).
            matmul(
                &mut dp,
                MatRef::rows(gob, nq, hd),
                MatRef::rows(&v[ks..ks + nk * hd], nk, hd).t(),
                false,
            );
            matmul(
                &mut dv[ks..ks + nk * hd],
                MatRef::rows(&w, nq, nk).t(),
                MatRef::rows(gob, nq, hd),
                false,
            );
            // Through dropout, then the softmax: dS = P ∘ (dP − Σ dP·P), scaled.
            for i in 0..nq {
                let row = &mut dp[i * nk..(i + 1) * nk];
                if !self.drop.is_empty() {
                    for (j, r) in row.iter_mut().enumerate() {
                        *r *= self.drop[ps + i * nk + j];
                    }
                }
                let pi = &p[i * nk..(i + 1) * nk];
                let dot: f32 = row.iter().zip(pi).map(|(a, b)| a * b).sum();
                for (r, pj) in row.iter_mut().zip(pi) {
                    *r = pj * (*r - dot) * scale;
                }
            }
            matmul(
                &mut dq[qs..qs + nq * hd],
                MatRef::rows(&dp, nq, nk),
                MatRef::rows(&k[ks..ks + nk * hd], nk, hd),
                false,
            );
            matmul(
                &mut dk[ks..ks + nk * hd],
                MatRef::rows(&dp, nq, nk).t(),
                MatRef::rows(&q[qs..qs + nq * hd], nq, hd),
                false,
            );
        }
        cx.add(self.q, &heads(&dq, n, nq, nh, hd, true));
        cx.add(self.k, &heads(&dk, n, nk, nh, hd, true));
        cx.add(self.v, &heads(&dv, n, nk, nh, hd, true));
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
            heads: nh,
        } = s;
        let hd = d / nh;
        let scale = 1.0 / (hd as f32).sqrt();
        let (qh, kh, vh) = (
            heads(self.value(q), n, nq, nh, hd, false),
            heads(self.value(k), n, nk, nh, hd, false),
            heads(self.value(v), n, nk, nh, hd, false),
        );
        let mut p = vec![0.0f32; n * nh * nq * nk];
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
        let mut out = vec![0.0f32; n * nq * d];
        let mut w = vec![0.0f32; nq * nk];
        for bh in 0..n * nh {
            let (b, qs, ks, ps) = (bh / nh, bh * nq * hd, bh * nk * hd, bh * nq * nk);
            let scores = &mut p[ps..ps + nq * nk];
            matmul(
                scores,
                MatRef::rows(&qh[qs..qs + nq * hd], nq, hd),
                MatRef::rows(&kh[ks..ks + nk * hd], nk, hd).t(),
                false,
            );
            for row in scores.chunks_exact_mut(nk) {
                let mut max = f32::NEG_INFINITY;
                for (j, s) in row.iter_mut().enumerate() {
                    if key_pad.is_some_and(|m| m[b * nk + j]) {
                        *s = f32::NEG_INFINITY;
                    } else {
                        *s *= scale;
                        max = max.max(*s);
                    }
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
            }
            for (i, wi) in w.iter_mut().enumerate() {
                *wi = if drop.is_empty() {
                    scores[i]
                } else {
                    scores[i] * drop[ps + i]
                };
            }
            matmul(
                &mut out[qs..qs + nq * hd],
                MatRef::rows(&w, nq, nk),
                MatRef::rows(&vh[ks..ks + nk * hd], nk, hd),
                false,
            );
        }
        let y = heads(&out, n, nq, nh, hd, true);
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
