//! Random image augmentation of training samples.

use pfp_net::ImageAug;
use rand::Rng;

/// A random shift of up to `shift_px` pixels and a photometric jitter of strength `jitter`.
pub fn random_aug(rng: &mut impl Rng, shift_px: i32, jitter: f32) -> ImageAug {
    let mut aug = ImageAug::NONE;
    if shift_px > 0 {
        aug.dx = rng.random_range(-shift_px..=shift_px);
        aug.dy = rng.random_range(-shift_px..=shift_px);
    }
    if jitter > 0.0 {
        let brightness = rng.random_range(1.0 - jitter..=1.0 + jitter);
        for c in 0..3 {
            aug.gain[c] = brightness * rng.random_range(1.0 - jitter / 2.0..=1.0 + jitter / 2.0);
            aug.offset[c] = rng.random_range(-jitter / 2.0..=jitter / 2.0);
        }
    }
    aug
}
