//! AdamW (decoupled weight decay on weights, not biases) in one fused pass over the flat
//! parameter vector.

use crate::params::Params;
use crate::spec::Arch;

#[derive(Debug, Clone, PartialEq)]
pub struct AdamW {
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    pub weight_decay: f32,
    /// Updates taken so far.
    pub step: u64,
    pub m: Params,
    pub v: Params,
}

impl AdamW {
    pub fn new(arch: Arch, weight_decay: f32) -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
            step: 0,
            m: Params::zeros(arch),
            v: Params::zeros(arch),
        }
    }

    /// One update of `p` with gradient `g` at learning rate `lr`.
    pub fn update(&mut self, p: &mut Params, g: &Params, lr: f32) {
        self.step += 1;
        let t = self.step as i32;
        let c1 = 1.0 / (1.0 - self.beta1.powi(t));
        let c2 = 1.0 / (1.0 - self.beta2.powi(t));
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let arch = p.arch;
        for (l, spec) in arch.layers().iter().enumerate() {
            let off = arch.layer_offset(l);
            for (range, decay) in [
                (off..off + spec.weights(), self.weight_decay),
                (off + spec.weights()..off + spec.params(), 0.0),
            ] {
                let shrink = 1.0 - lr * decay;
                let (p, g) = (&mut p.data[range.clone()], &g.data[range.clone()]);
                let (m, v) = (&mut self.m.data[range.clone()], &mut self.v.data[range]);
                for i in 0..p.len() {
                    let gi = g[i];
                    m[i] = b1 * m[i] + (1.0 - b1) * gi;
                    v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                    let step = (m[i] * c1) / ((v[i] * c2).sqrt() + eps);
                    p[i] = p[i] * shrink - lr * step;
                }
            }
        }
    }
}
