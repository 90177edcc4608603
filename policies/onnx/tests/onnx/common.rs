//! Shared fixtures: a random-weight model with a non-trivial normaliser.

use pfp_net::{Arch, Model, Normalizer, Params};

pub fn model(seed: u64) -> Model {
    model_of(Arch::Pfp, seed)
}

pub fn model_of(arch: Arch, seed: u64) -> Model {
    let mut norm = Normalizer::identity();
    norm.image_mean = [0.45, 0.5, 0.55];
    norm.image_std = [0.2, 0.25, 0.3];
    for i in 0..norm.proprio_mean.len() {
        norm.proprio_mean[i] = 0.1 * i as f32 - 0.3;
        norm.proprio_std[i] = 0.5 + 0.1 * i as f32;
    }
    for i in 0..norm.state_mean.len() {
        norm.state_mean[i] = 0.02 * i as f32;
        norm.state_std[i] = 0.05 + 0.01 * i as f32;
    }
    for i in 0..norm.action_mean.len() {
        norm.action_mean[i] = 0.001 * i as f32;
        norm.action_std[i] = 0.01 + 0.002 * i as f32;
    }
    Model {
        params: Params::init(arch, seed),
        norm,
        info: "{\"note\":\"test model\"}".into(),
    }
}

/// Deterministic pseudo-random bytes (xorshift64).
#[allow(dead_code)]
pub fn noise(len: usize, mut seed: u64) -> Vec<u8> {
    (0..len)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 24) as u8
        })
        .collect()
}
