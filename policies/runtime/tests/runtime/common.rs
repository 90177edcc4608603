//! Shared fixtures: the repository root, a random-weight model with a non-trivial normaliser,
//! model files in the target's scratch folder, and real observations from the simulator.

#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use pfp_api::Observation;
use pfp_net::{Model, Normalizer, Params};
use pfp_runtime::RuntimeConfig;
use pfp_sim::{Env, Oracle, SimPaths};

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn config() -> RuntimeConfig {
    RuntimeConfig::under(&repo_root())
}

/// Random weights, and a normaliser far from the identity on every input and output.
pub fn model(seed: u64) -> Model {
    let mut norm = Normalizer::identity();
    norm.image_mean = [0.45, 0.5, 0.4];
    norm.image_std = [0.22, 0.25, 0.3];
    for i in 0..norm.proprio_mean.len() {
        norm.proprio_mean[i] = 0.1 * i as f32 - 0.4;
        norm.proprio_std[i] = 0.3 + 0.15 * i as f32;
    }
    for i in 0..norm.state_mean.len() {
        norm.state_mean[i] = 0.03 * i as f32 - 0.1;
        norm.state_std[i] = 0.05 + 0.02 * i as f32;
    }
    for i in 0..norm.action_mean.len() {
        norm.action_mean[i] = 0.002 * i as f32 - 0.004;
        norm.action_std[i] = 0.02 + 0.005 * i as f32;
    }
    Model {
        params: Params::init(pfp_net::Arch::Pfp, seed),
        norm,
        info: "{\"note\":\"pfp-runtime test model\"}".into(),
    }
}

/// Writes `bytes` to a file named `name` in the target's scratch folder.
pub fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// `per_episode` observations from each of `episodes` episodes, taken every few oracle steps.
pub fn observations(episodes: u64, per_episode: usize) -> Vec<Observation> {
    let mut env = Env::new(&SimPaths::under(&repo_root())).expect("run scripts/setup.sh first");
    let mut out = Vec::new();
    for seed in 0..episodes {
        env.reset(100 + seed, "train").unwrap();
        for _ in 0..per_episode {
            out.push(env.observation().unwrap());
            for _ in 0..5 {
                let a = Oracle.act(&env).0;
                env.step(a);
            }
        }
    }
    out
}

/// Deterministic pseudo-random bytes (xorshift64).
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

/// Largest element-wise |a − b| over paired outputs.
pub fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
