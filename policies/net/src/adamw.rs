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
        self.update_layers(p, grads, lr, threads, |_| true);
    }

    /// [`AdamW::update_summed`] of the layers `l` for which `trains(l)`; the others (weights,
    /// biases and moments) are left as they are: frozen.
    pub fn update_layers(
        &mut self,
        p: &mut Params,
        grads: &[&Params],
        lr: f32,
        threads: usize,
        trains: impl Fn(usize) -> bool,
    ) {
        self.step += 1;
        let k = Coefficients::new(self.beta1, self.beta2, self.eps, lr, self.step);
        // (range, shrink) of every weight and bias block, in order.
        let arch = p.arch;
        let mut segments = Vec::with_capacity(2 * arch.layers().len());
        for (l, spec) in arch.layers().iter().enumerate() {
            if !trains(l) {
                continue;
            }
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
            if a >= b {
                continue;
            }
            let local = a - self.start..b - self.start;
            let values = self.p[local.clone()]
                .iter_mut()
                .zip(&mut self.m[local.clone()])
                .zip(&mut self.v[local]);
            // The usual one or two gradients get loops the compiler can vectorise.
            match grads {
                [(g0, w0)] => {
                    for (((p, m), v), g0) in values.zip(&g0[a..b]) {
                        k.apply(p, m, v, g0 * w0 * scale, *shrink);
                    }
                }
                [(g0, w0), (g1, w1)] => {
                    for (((p, m), v), (g0, g1)) in values.zip(g0[a..b].iter().zip(&g1[a..b])) {
                        k.apply(p, m, v, (g0 * w0 + g1 * w1) * scale, *shrink);
                    }
                }
                _ => {
                    for (i, ((p, m), v)) in (a..b).zip(values) {
                        let (g0, w0) = grads[0];
                        let mut gi = g0[i] * w0;
                        for (g, w) in &grads[1..] {
                            gi += g[i] * w;
                        }
                        k.apply(p, m, v, gi * scale, *shrink);
                    }
                }
            }
        }
    }
}

/// Below these magnitudes a gradient, a first moment and a second moment count as zero. Their
/// contribution to a step is below 1e-21 of the learning rate (the second moment's root is far
/// below ε = 1e-8), invisible in any weight above 1e-13, and it keeps every intermediate out of
/// the subnormal range, which x86 computes several times slower: a long run's idle weights
/// would otherwise make AdamW several times slower (`benches/adamw.rs`).
const GRAD_FLOOR: f32 = 1e-17;
const M_FLOOR: f32 = 1e-30;
const V_FLOOR: f32 = 1e-36;

impl Coefficients {
    /// One value's update with its gradient `g` and weight-decay factor `shrink`.
    #[inline(always)]
    fn apply(&self, p: &mut f32, m: &mut f32, v: &mut f32, g: f32, shrink: f32) {
        let g = if g.abs() < GRAD_FLOOR { 0.0 } else { g };
        let m1 = self.b1 * *m + (1.0 - self.b1) * g;
        let v1 = self.b2 * *v + (1.0 - self.b2) * g * g;
        *m = if m1.abs() < M_FLOOR { 0.0 } else { m1 };
        *v = if v1 < V_FLOOR { 0.0 } else { v1 };
        let step = (*m * self.c1) / ((*v * self.c2).sqrt() + self.eps);
        *p = *p * shrink - self.lr * step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idle_moments_reach_zero_without_passing_through_subnormals() {
        // One value with a gradient, then none for 1 000 steps; one value whose gradient is
        // always tiny; one with an ordinary gradient, checked against the textbook update.
        let (mut p, mut m, mut v) = ([0.5f32, 0.5, 0.5], [0.0f32; 3], [0.0f32; 3]);
        let segments = [(0..3, 1.0)];
        let mut expect = (0.5f32, 0.0f32, 0.0f32);
        for step in 1..=1000u64 {
            let g = [if step == 1 { 1e-3 } else { 0.0 }, 1e-20, 2e-3];
            let k = Coefficients::new(0.9, 0.999, 1e-8, 1e-3, step);
            update_flat(
                &k,
                &mut p,
                (&mut m, &mut v),
                &segments,
                &[(&g, 1.0)],
                1.0,
                1,
            );
            assert!(m.iter().chain(&v).chain(&p).all(|x| !x.is_subnormal()));
            let (ep, em, ev) = &mut expect;
            *em = 0.9 * *em + (1.0 - 0.9) * g[2];
            *ev = 0.999 * *ev + (1.0 - 0.999) * g[2] * g[2];
            let step = (*em * k.c1) / ((*ev * k.c2).sqrt() + k.eps);
            *ep -= 1e-3 * step;
        }
        assert_eq!(m[0], 0.0, "the idle first moment decayed to zero");
        assert!(
            v[0] > 0.0,
            "the second moment remembers the gradient longer"
        );
        assert_eq!((m[1], v[1]), (0.0, 0.0), "a 1e-20 gradient counts as none");
        assert_eq!(p[1], 0.5);
        assert_eq!(
            (p[2], m[2], v[2]),
            expect,
            "ordinary values: the textbook update"
        );
    }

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
