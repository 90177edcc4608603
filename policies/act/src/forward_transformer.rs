//! The transformer of ACT's inference pass: encoder and decoder layers (post-norm or
//! pre-norm), multi-head attention, the feed-forward block with ReLU or GELU, and the
//! row-wise helpers they share (linear layers, LayerNorm, the error function).

use pfp_net::matmul::{MatRef, matmul};

use super::{ActNet, NORM_EPS};

impl ActNet {
    fn feed_forward(&self, p: &str, x: &[f32], n: usize) -> Vec<f32> {
        let (d, ff) = (self.config.dim_model, self.config.dim_feedforward);
        let mut h = self.lin(x, n, &format!("{p}.linear1"), ff);
        let gelu = self.config.feedforward_activation == "gelu";
        for v in &mut h {
            *v = if gelu { gelu_erf(*v) } else { v.max(0.0) };
        }
        self.lin(&h, n, &format!("{p}.linear2"), d)
    }

    fn norm(&self, x: &mut [f32], name: &str) {
        let d = self.config.dim_model;
        layer_norm(
            x,
            self.t(&format!("{name}.weight")),
            self.t(&format!("{name}.bias")),
            d,
        );
    }

    pub(super) fn encoder_layer(&self, p: &str, x: Vec<f32>, pos: &[f32], n: usize) -> Vec<f32> {
        let pre = self.config.pre_norm;
        let mut h = x.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm1"));
        }
        let qk = add(&h, pos);
        let a = self.attention(&format!("{p}.self_attn"), &qk, n, &qk, &h, n);
        let mut x = add(&x, &a);
        let mut h = x.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm2"));
        } else {
            self.norm(&mut x, &format!("{p}.norm1"));
            h.clone_from(&x);
        }
        let f = self.feed_forward(p, &h, n);
        let mut x = add(&x, &f);
        if !pre {
            self.norm(&mut x, &format!("{p}.norm2"));
        }
        x
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn decoder_layer(
        &self,
        p: &str,
        y: Vec<f32>,
        y_pos: &[f32],
        memory: &[f32],
        memory_pos: &[f32],
        q: usize,
        n: usize,
    ) -> Vec<f32> {
        let pre = self.config.pre_norm;
        let mut h = y.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm1"));
        }
        let qk = add(&h, y_pos);
        let a = self.attention(&format!("{p}.self_attn"), &qk, q, &qk, &h, q);
        let mut y = add(&y, &a);
        let mut h = y.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm2"));
        } else {
            self.norm(&mut y, &format!("{p}.norm1"));
            h.clone_from(&y);
        }
        let keys = add(memory, memory_pos);
        let a = self.attention(
            &format!("{p}.multihead_attn"),
            &add(&h, y_pos),
            q,
            &keys,
            memory,
            n,
        );
        let mut y = add(&y, &a);
        let mut h = y.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm3"));
        } else {
            self.norm(&mut y, &format!("{p}.norm2"));
            h.clone_from(&y);
        }
        let f = self.feed_forward(p, &h, q);
        let mut y = add(&y, &f);
        if !pre {
            self.norm(&mut y, &format!("{p}.norm3"));
        }
        y
    }

    /// `nn.MultiheadAttention(query, key, value)` on `nq` query rows and `nk` key rows.
    fn attention(
        &self,
        p: &str,
        query: &[f32],
        nq: usize,
        key: &[f32],
        value: &[f32],
        nk: usize,
    ) -> Vec<f32> {
        let d = self.config.dim_model;
        let heads = self.config.n_heads;
        let hd = d / heads;
        let b = self.t(&format!("{p}.in_proj_bias"));
        let part = |x: &str| {
            let key = format!("{p}.in_proj_weight.{x}");
            self.wt.get(&key).map_or(&[][..], Vec::as_slice)
        };
        let qp = linear(query, nq, part("q"), &b[..d], d);
        let kp = linear(key, nk, part("k"), &b[d..2 * d], d);
        let vp = linear(value, nk, part("v"), &b[2 * d..], d);
        let scale = 1.0 / (hd as f32).sqrt();
        // Per head, on contiguous blocks: S = Q·Kᵀ, softmax, O = S·V.
        let (qh, kh, vh) = (
            split_heads(&qp, nq, heads, hd, false),
            split_heads(&kp, nk, heads, hd, false),
            split_heads(&vp, nk, heads, hd, false),
        );
        let mut oh = vec![0.0f32; nq * d];
        let mut scores = vec![0.0f32; nq * nk];
        for h in 0..heads {
            let (qs, ks) = (h * nq * hd, h * nk * hd);
            matmul(
                &mut scores,
                MatRef::rows(&qh[qs..qs + nq * hd], nq, hd),
                MatRef::rows(&kh[ks..ks + nk * hd], nk, hd).t(),
                false,
            );
            for row in scores.chunks_exact_mut(nk) {
                let max = row.iter().fold(f32::NEG_INFINITY, |m, v| m.max(*v * scale));
                let mut total = 0.0;
                for v in row.iter_mut() {
                    *v = (*v * scale - max).exp();
                    total += *v;
                }
                row.iter_mut().for_each(|v| *v /= total);
            }
            matmul(
                &mut oh[qs..qs + nq * hd],
                MatRef::rows(&scores, nq, nk),
                MatRef::rows(&vh[ks..ks + nk * hd], nk, hd),
                false,
            );
        }
        let out = split_heads(&oh, nq, heads, hd, true);
        self.lin(&out, nq, &format!("{p}.out_proj"), d)
    }
}

fn add(a: &[f32], b: &[f32]) -> Vec<f32> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

/// `x (n × k) · wt + b` for `wt` row-major `k × n_out` (a PyTorch weight transposed).
pub(super) fn linear(x: &[f32], n: usize, wt: &[f32], b: &[f32], n_out: usize) -> Vec<f32> {
    let k = x.len() / n.max(1);
    let mut y: Vec<f32> = b.iter().copied().cycle().take(n * n_out).collect();
    matmul(
        &mut y,
        MatRef::rows(x, n, k),
        MatRef::rows(wt, k, n_out),
        true,
    );
    y
}

/// `rows × (heads·hd)` rows to head-major blocks `[heads][rows][hd]`, or back (`merge`).
fn split_heads(x: &[f32], rows: usize, heads: usize, hd: usize, merge: bool) -> Vec<f32> {
    let d = heads * hd;
    let mut out = vec![0.0f32; x.len()];
    for i in 0..rows {
        for h in 0..heads {
            let (row, blk) = (i * d + h * hd, (h * rows + i) * hd);
            if merge {
                out[row..row + hd].copy_from_slice(&x[blk..blk + hd]);
            } else {
                out[blk..blk + hd].copy_from_slice(&x[row..row + hd]);
            }
        }
    }
    out
}

/// Row-wise LayerNorm over the last `d` values.
pub(super) fn layer_norm(x: &mut [f32], g: &[f32], b: &[f32], d: usize) {
    for row in x.chunks_exact_mut(d) {
        let mean = row.iter().sum::<f32>() / d as f32;
        let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d as f32;
        let inv = 1.0 / (var + NORM_EPS).sqrt();
        for ((v, g), b) in row.iter_mut().zip(g).zip(b) {
            *v = (*v - mean) * inv * g + b;
        }
    }
}

/// GELU with the exact error function (PyTorch's default).
fn gelu_erf(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x / std::f32::consts::SQRT_2))
}

/// The error function in f64: its Maclaurin series below 2.5, the asymptotic series of
/// `erfc` above (both far below f32's resolution there).
fn erf(x: f32) -> f32 {
    erf_f64(f64::from(x)) as f32
}

fn erf_f64(x: f64) -> f64 {
    let ax = x.abs();
    let r = if ax < 2.5 {
        let mut sum = ax;
        let mut term = ax;
        let x2 = ax * ax;
        for n in 1..60 {
            term *= -x2 / n as f64;
            sum += term / (2 * n + 1) as f64;
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    } else {
        let x2 = ax * ax;
        let mut tail = 1.0;
        let mut term = 1.0;
        for n in 1..6 {
            term *= -((2 * n - 1) as f64) / (2.0 * x2);
            tail += term;
        }
        1.0 - (-x2).exp() / (ax * std::f64::consts::PI.sqrt()) * tail
    };
    r.copysign(x)
}
