//! One shard of a training batch: images read (and augmented), states and goal chunks
//! normalised with the checkpoint's statistics.

use pfp_api::IMAGE_SIDE;
use pfp_net::conv::warp;
use pfp_train::augment::{AugStrength, random_aug};
use rand_chacha::ChaCha8Rng;

use crate::config::ActTrainConfig;
use crate::data::{ActData, JOINTS};
use crate::error::ActTrainError;
use crate::folder::{IMAGENET_MEAN, IMAGENET_STD, Stats};
use crate::model::Batch;

/// `(x − mean) / (std + 1e-8)`, as LeRobot's normaliser computes it.
fn norm(x: &[f32], mean: &[f32], std: &[f32]) -> impl Iterator<Item = f32> {
    x.iter()
        .zip(mean)
        .zip(std)
        .map(|((x, m), s)| (x - m) / (s + 1e-8))
}

/// The batch of samples `indices`.
pub(crate) fn load(
    data: &ActData,
    stats: &Stats,
    indices: &[usize],
    chunk: usize,
    cfg: &ActTrainConfig,
    rng: &mut ChaCha8Rng,
) -> Result<Batch, ActTrainError> {
    let n = indices.len();
    let px = IMAGE_SIDE * IMAGE_SIDE;
    let lut: [[f32; 256]; 3] = std::array::from_fn(|c| {
        std::array::from_fn(|v| (v as f32 / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c])
    });
    let strength = AugStrength {
        shift_px: cfg.shift_px,
        zoom: cfg.zoom,
        jitter: cfg.color_jitter,
        hue_mix: cfg.hue_mix,
    };
    let mut b = Batch {
        n,
        images: vec![0.0; 3 * n * px],
        ..Batch::default()
    };
    let mut bytes = vec![0u8; px * 3];
    let mut warped = vec![0.0f32; px * 3];
    for (s, &i) in indices.iter().enumerate() {
        data.ds.read_image(i, &mut bytes)?;
        if cfg.augments() {
            warp(&bytes, &random_aug(rng, &strength), &lut, &mut warped);
        } else {
            for (w, (k, v)) in warped.iter_mut().zip(bytes.iter().enumerate()) {
                *w = lut[k % 3][*v as usize];
            }
        }
        for (p, rgb) in warped.chunks_exact(3).enumerate() {
            for c in 0..3 {
                b.images[(c * n + s) * px + p] = rgb[c];
            }
        }
        b.state.extend(norm(
            &data.state[i * data.state_dim..(i + 1) * data.state_dim],
            &stats.state_mean,
            &stats.state_std,
        ));
        let (goals, pad) = data.chunk(i, chunk);
        for row in goals.chunks_exact(JOINTS) {
            b.actions
                .extend(norm(row, &stats.action_mean, &stats.action_std));
        }
        b.pad.extend(pad);
    }
    Ok(b)
}
