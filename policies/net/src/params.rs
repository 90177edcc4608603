//! The flat parameter vector and its per-layer views.

use rand::{Rng as _, SeedableRng as _};

use crate::spec::Arch;

/// All weights and biases of one architecture in one flat vector, layer after layer (see
/// [`crate::spec`]). Gradients and optimizer moments use the same layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub arch: Arch,
    pub data: Vec<f32>,
}

impl Params {
    /// All zeros (the shape of a gradient buffer).
    pub fn zeros(arch: Arch) -> Self {
        Self {
            arch,
            data: vec![0.0; arch.param_count()],
        }
    }

    /// PyTorch's default initialisation: weights and biases uniform in ±1/√fan_in.
    pub fn init(arch: Arch, seed: u64) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = Self::zeros(arch);
        for (l, spec) in arch.layers().iter().enumerate() {
            if spec.params() == 0 {
                continue;
            }
            let bound = 1.0 / (spec.fan_in as f32).sqrt();
            let off = arch.layer_offset(l);
            for v in &mut p.data[off..off + spec.params()] {
                *v = rng.random_range(-bound..bound);
            }
        }
        p
    }

    /// Layer `l`'s weights, `out × fan_in` row-major.
    pub fn weight(&self, l: usize) -> &[f32] {
        let off = self.arch.layer_offset(l);
        &self.data[off..off + self.arch.layers()[l].weights()]
    }

    /// Layer `l`'s biases.
    pub fn bias(&self, l: usize) -> &[f32] {
        let spec = self.arch.layers()[l];
        let off = self.arch.layer_offset(l) + spec.weights();
        &self.data[off..off + spec.out]
    }

    /// Layer `l`'s weights and biases, mutable.
    pub fn layer_mut(&mut self, l: usize) -> (&mut [f32], &mut [f32]) {
        let off = self.arch.layer_offset(l);
        let spec = self.arch.layers()[l];
        self.data[off..off + spec.params()].split_at_mut(spec.weights())
    }

    /// Adds `other` element-wise.
    pub fn add_assign(&mut self, other: &Params) {
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a += b;
        }
    }

    pub fn fill_zero(&mut self) {
        self.data.fill(0.0);
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.data.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_is_deterministic_and_bounded() {
        let a = Params::init(Arch::Pfp, 7);
        assert_eq!(a, Params::init(Arch::Pfp, 7));
        assert_ne!(a, Params::init(Arch::Pfp, 8));
        let bound = 1.0 / (Arch::Pfp.layers()[3].fan_in as f32).sqrt();
        assert!(a.weight(3).iter().all(|v| v.abs() <= bound));
        assert!(a.bias(11).iter().all(|v| v.abs() <= 1.0 / 16.0));
    }
}
