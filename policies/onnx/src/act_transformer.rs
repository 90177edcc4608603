//! The transformer in the ACT graph: multi-head attention, the feed-forward block (ReLU or
//! GELU through `Erf`), and the encoder and decoder layers, post-norm or pre-norm.

use super::G;
use crate::builder::{attr_int, attr_ints};
use crate::error::OnnxError;

impl G<'_> {
    /// `nn.MultiheadAttention(query, key, value)`: `nq` and `nk` rows of `d`.
    fn attention(
        &mut self,
        p: &str,
        (q, k, v): (&str, &str, &str),
        nq: usize,
        nk: usize,
    ) -> Result<String, OnnxError> {
        let c = self.net.config();
        let (d, heads) = (c.dim_model, c.n_heads);
        let hd = d / heads;
        let w = self.w(&format!("{p}.in_proj_weight"))?.to_vec();
        let b = self.w(&format!("{p}.in_proj_bias"))?.to_vec();
        let proj = |g: &mut Self, x: &str, i: usize| {
            g.linear_with(x, &w[i * d * d..(i + 1) * d * d], &b[i * d..(i + 1) * d], d)
        };
        let (qp, kp, vp) = (proj(self, q, 0)?, proj(self, k, 1)?, proj(self, v, 2)?);
        let split = |g: &mut Self, x: &str, n: usize, perm: &[i64]| {
            let s = g.shape(&[n as i64, heads as i64, hd as i64]);
            let r = g.op("Reshape", &[x, &s], vec![]);
            g.op("Transpose", &[&r], vec![attr_ints("perm", perm)])
        };
        let qh = split(self, &qp, nq, &[1, 0, 2]);
        let kh = split(self, &kp, nk, &[1, 2, 0]);
        let vh = split(self, &vp, nk, &[1, 0, 2]);
        let scores = self.op("MatMul", &[&qh, &kh], vec![]);
        let scale = self.constant("scale", &[], &[1.0 / (hd as f32).sqrt()]);
        let scores = self.op("Mul", &[&scores, &scale], vec![]);
        let weights = self.op("Softmax", &[&scores], vec![attr_int("axis", -1)]);
        let o = self.op("MatMul", &[&weights, &vh], vec![]);
        let o = self.op("Transpose", &[&o], vec![attr_ints("perm", &[1, 0, 2])]);
        let s = self.shape(&[nq as i64, d as i64]);
        let o = self.op("Reshape", &[&o, &s], vec![]);
        self.linear(&o, &format!("{p}.out_proj"), d)
    }

    fn feed_forward(&mut self, p: &str, x: &str) -> Result<String, OnnxError> {
        let c = self.net.config();
        let (d, ff, gelu) = (
            c.dim_model,
            c.dim_feedforward,
            c.feedforward_activation == "gelu",
        );
        let h = self.linear(x, &format!("{p}.linear1"), ff)?;
        let h = if gelu {
            let root2 = self.constant("sqrt2", &[], &[std::f32::consts::SQRT_2]);
            let (one, half) = (
                self.constant("one", &[], &[1.0]),
                self.constant("half", &[], &[0.5]),
            );
            let e = self.op("Div", &[&h, &root2], vec![]);
            let e = self.op("Erf", &[&e], vec![]);
            let e = self.op("Add", &[&e, &one], vec![]);
            let e = self.op("Mul", &[&h, &e], vec![]);
            self.op("Mul", &[&e, &half], vec![])
        } else {
            self.op("Relu", &[&h], vec![])
        };
        self.linear(&h, &format!("{p}.linear2"), d)
    }

    pub(super) fn encoder_layer(
        &mut self,
        p: &str,
        x: &str,
        pos: &str,
        n: usize,
    ) -> Result<String, OnnxError> {
        let pre = self.net.config().pre_norm;
        let h = if pre {
            self.layer_norm(x, &format!("{p}.norm1"))?
        } else {
            x.to_string()
        };
        let qk = self.op("Add", &[&h, pos], vec![]);
        let a = self.attention(&format!("{p}.self_attn"), (&qk, &qk, &h), n, n)?;
        let mut x = self.op("Add", &[x, &a], vec![]);
        let h = if pre {
            self.layer_norm(&x, &format!("{p}.norm2"))?
        } else {
            x = self.layer_norm(&x, &format!("{p}.norm1"))?;
            x.clone()
        };
        let f = self.feed_forward(p, &h)?;
        let x = self.op("Add", &[&x, &f], vec![]);
        if pre {
            Ok(x)
        } else {
            self.layer_norm(&x, &format!("{p}.norm2"))
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn decoder_layer(
        &mut self,
        p: &str,
        y: &str,
        y_pos: &str,
        memory: &str,
        keys: &str,
        (q, n): (usize, usize),
    ) -> Result<String, OnnxError> {
        let pre = self.net.config().pre_norm;
        let h = if pre {
            self.layer_norm(y, &format!("{p}.norm1"))?
        } else {
            y.to_string()
        };
        let qk = self.op("Add", &[&h, y_pos], vec![]);
        let a = self.attention(&format!("{p}.self_attn"), (&qk, &qk, &h), q, q)?;
        let mut y = self.op("Add", &[y, &a], vec![]);
        let h = if pre {
            self.layer_norm(&y, &format!("{p}.norm2"))?
        } else {
            y = self.layer_norm(&y, &format!("{p}.norm1"))?;
            y.clone()
        };
        let query = self.op("Add", &[&h, y_pos], vec![]);
        let a = self.attention(&format!("{p}.multihead_attn"), (&query, keys, memory), q, n)?;
        let mut y = self.op("Add", &[&y, &a], vec![]);
        let h = if pre {
            self.layer_norm(&y, &format!("{p}.norm3"))?
        } else {
            y = self.layer_norm(&y, &format!("{p}.norm2"))?;
            y.clone()
        };
        let f = self.feed_forward(p, &h)?;
        let y = self.op("Add", &[&y, &f], vec![]);
        if pre {
            Ok(y)
        } else {
            self.layer_norm(&y, &format!("{p}.norm3"))
        }
    }
}
