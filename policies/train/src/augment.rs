//! Random image augmentation of training samples.

use pfp_net::ImageAug;
use rand::Rng;

/// Strengths of the random augmentation (see [`crate::TrainConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugStrength {
    pub shift_px: f32,
    pub zoom: f32,
    pub jitter: f32,
    pub hue_mix: f32,
}

fn sym(rng: &mut impl Rng, r: f32) -> f32 {
    if r > 0.0 {
        rng.random_range(-r..=r)
    } else {
        0.0
    }
}

/// A random camera-like warp (shift, zoom) and colour transform (brightness, per-channel
/// gain and offset, cross-channel mixing).
pub fn random_aug(rng: &mut impl Rng, st: &AugStrength) -> ImageAug {
    let mut aug = ImageAug::NONE;
    aug.dx = sym(rng, st.shift_px);
    aug.dy = sym(rng, st.shift_px);
    aug.scale = 1.0 + sym(rng, st.zoom);
    let brightness = 1.0 + sym(rng, st.jitter);
    for c in 0..3 {
        for k in 0..3 {
            let base = if c == k {
                1.0 + sym(rng, st.jitter / 2.0)
            } else {
                sym(rng, st.hue_mix)
            };
            aug.mix[c][k] = brightness * base;
        }
        aug.offset[c] = sym(rng, st.jitter / 2.0);
    }
    aug
}
