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
        self.update_summed(p, &[g], lr, 1);
    }

    /// One update of `p` with the gradient `grads[0] + grads[1] + …` (summed in that order)
    /// at learning rate `lr`, the flat vector split into `threads` contiguous parts. Every
    /// element is computed exactly as by a single thread, so the weights do not depend on
    /// `threads`.
    pub fn update_summed(&mut self, p: &mut Params, grads: &[&Params], lr: f32, threads: usize) {
        self.step += 1;
        let k = Coefficients::new(self.beta1, self.beta2, self.eps, lr, self.step);
        // (range, shrink) of every weight and bias block, in order.
        let arch = p.arch;
        let mut segments = Vec::with_capacity(2 * arch.layers().len());
        for (l, spec) in arch.layers().iter().enumerate() {
            let off = arch.layer_offset(l);
            segments.push((off..off + spec.weights(), 1.0 - lr * self.weight_decay));
            segments.push((off + spec.weights()..off + spec.params(), 1.0));
        }
        let weighted: Vec<(&[f32], f32)> = grads.iter().map(|g| (g.data.as_slice(), 1.0)).collect();
        let moments = (self.m.data.as_mut_slice(), self.v.data.as_mut_slice());
        update_flat(&k, &mut p.data, moments, &segments, &weighted, 1.0, threads);
    }
}

/// AdamW's constants for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    c1: f32,
    c2: f32,
    b1: f32,
    b2: f32,
    eps: f32,
    lr: f32,
}

impl Coefficients {
    /// For update number `step` (from 1) at learning rate `lr`.
    pub fn new(beta1: f32, beta2: f32, eps: f32, lr: f32, step: u64) -> Self {
        let t = step.min(i32::MAX as u64) as i32;
        Self {
            c1: 1.0 / (1.0 - beta1.powi(t)),
            c2: 1.0 / (1.0 - beta2.powi(t)),
            b1: beta1,
            b2: beta2,
            eps,
            lr,
        }
    }
}

/// One AdamW update of the flat vector `p` and its moments `(m, v)` with the gradient
/// `scale · Σ weight·g` over `grads` (summed in that order). Each `(range, shrink)` segment
/// decays by `shrink` (`1 − lr·weight_decay`, or 1 for none); values outside every segment are
/// left alone (frozen). The vector is split into `threads` contiguous parts; each value is
/// computed as one thread would, so the result does not depend on `threads`.
pub fn update_flat(
    k: &Coefficients,
    p: &mut [f32],
    (m, v): (&mut [f32], &mut [f32]),
    segments: &[(std::ops::Range<usize>, f32)],
    grads: &[(&[f32], f32)],
    scale: f32,
    threads: usize,
) {
    let chunk = p.len().div_ceil(threads.max(1)).max(1);
    let parts = p
        .chunks_mut(chunk)
        .zip(m.chunks_mut(chunk))
        .zip(v.chunks_mut(chunk))
        .enumerate()
        .map(|(n, ((p, m), v))| Part {
            start: n * chunk,
            p,
            m,
            v,
        });
    if threads <= 1 {
        for part in parts {
            part.update(segments, grads, scale, k);
        }
    } else {
        std::thread::scope(|s| {
            for part in parts {
                s.spawn(move || part.update(segments, grads, scale, k));
            }
        });
    }
}

/// A contiguous part of the flat parameter, first- and second-moment vectors.
struct Part<'a> {
    start: usize,
    p: &'a mut [f32],
    m: &'a mut [f32],
    v: &'a mut [f32],
}

impl Part<'_> {
    fn update(
        self,
        segments: &[(std::ops::Range<usize>, f32)],
        grads: &[(&[f32], f32)],
        scale: f32,
        k: &Coefficients,
    ) {
        let end = self.start + self.p.len();
        for (range, shrink) in segments {
            let (a, b) = (range.start.max(self.start), range.end.min(end));
            for i in a..b {
                let (g0, w0) = grads[0];
                let mut gi = g0[i] * w0;
                for (g, w) in &grads[1..] {
                    gi += g[i] * w;
                }
                let gi = gi * scale;
                let j = i - self.start;
                self.m[j] = k.b1 * self.m[j] + (1.0 - k.b1) * gi;
                self.v[j] = k.b2 * self.v[j] + (1.0 - k.b2) * gi * gi;
                let step = (self.m[j] * k.c1) / ((self.v[j] * k.c2).sqrt() + k.eps);
                self.p[j] = self.p[j] * shrink - k.lr * step;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_threaded_update_of_summed_gradients_equals_the_serial_one_bit_for_bit() {
        let arch = Arch::Bypass;
        let (g0, g1) = (Params::init(arch, 1), Params::init(arch, 2));
        let mut sum = g0.clone();
        sum.add_assign(&g1);
        let (mut serial, mut threaded) = (AdamW::new(arch, 1e-2), AdamW::new(arch, 1e-2));
        let (mut p_serial, mut p_threaded) = (Params::init(arch, 3), Params::init(arch, 3));
        for step in 0..3 {
            let lr = 1e-3 * (step + 1) as f32;
            serial.update(&mut p_serial, &sum, lr);
            threaded.update_summed(&mut p_threaded, &[&g0, &g1], lr, 3);
        }
        assert!(
            p_serial
                .data
                .iter()
                .zip(&p_threaded.data)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert_eq!(serial, threaded);
        assert_ne!(
            p_serial,
            Params::init(arch, 3),
            "the update moved the weights"
        );
    }
}
