//! What a real camera does to an image that the renderer does not: radial lens distortion,
//! blur, an exposure, gamma and white-balance shift, and per-pixel sensor noise. Applied to
//! the rendered frames of a domain with `realism` (the stand-in for a real camera), in that
//! order, at any frame size (the blur is given in pixels of the policy's 96-pixel image).

use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

/// One episode's camera effects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraEffects {
    /// Standard deviation of the Gaussian noise added to each channel of each pixel, grey
    /// levels (of 255).
    pub noise_std: f64,
    /// Standard deviation of the Gaussian blur, pixels of a 96-pixel image.
    pub blur_px: f64,
    /// Linear gain before the gamma curve.
    pub exposure: f64,
    /// `out = (gain · in)^(1 / gamma)`, on values in `[0, 1]`.
    pub gamma: f64,
    /// Per-channel gains (red, green, blue).
    pub white_balance: [f64; 3],
    /// Radial distortion `r_d = r (1 + k1 r²)`, `r` relative to the half diagonal; negative is
    /// barrel distortion, as in most wide webcam lenses.
    pub k1: f64,
    /// Seeds the noise together with the frame's number.
    pub noise_seed: u64,
}

impl CameraEffects {
    /// Applies the effects to a `side × side` RGB8 image in place; `frame` numbers the frames
    /// of an episode, so that each has its own noise (the same on every run).
    pub fn apply(&self, rgb: &mut [u8], side: u32, frame: u64) {
        let side = side as usize;
        if rgb.len() != side * side * 3 || side == 0 {
            return;
        }
        let mut img: Vec<f32> = rgb.iter().map(|&v| f32::from(v)).collect();
        if self.k1 != 0.0 {
            img = distort(&img, side, self.k1);
        }
        let sigma = self.blur_px * side as f64 / pfp_api::IMAGE_SIDE as f64;
        if sigma > 0.05 {
            blur(&mut img, side, sigma);
        }
        let lut: [[f32; 256]; 3] = std::array::from_fn(|c| {
            std::array::from_fn(|v| {
                let x = (v as f64 / 255.0 * self.exposure * self.white_balance[c]).clamp(0.0, 1.0);
                (x.powf(1.0 / self.gamma) * 255.0) as f32
            })
        });
        let mut rng =
            ChaCha8Rng::seed_from_u64(self.noise_seed ^ frame.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        for (k, (out, v)) in rgb.iter_mut().zip(&img).enumerate() {
            let level = v.round().clamp(0.0, 255.0) as usize;
            let noise = gaussian(&mut rng) * self.noise_std;
            *out = (f64::from(lut[k % 3][level]) + noise)
                .round()
                .clamp(0.0, 255.0) as u8;
        }
    }
}

/// A standard normal sample (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Each output pixel samples the undistorted image (bilinear) where the lens maps it from.
fn distort(img: &[f32], side: usize, k1: f64) -> Vec<f32> {
    let c = (side as f64 - 1.0) / 2.0;
    let half_diag = c * std::f64::consts::SQRT_2;
    let mut out = vec![0.0f32; img.len()];
    let at = |x: usize, y: usize, ch: usize| img[(y * side + x) * 3 + ch];
    for y in 0..side {
        for x in 0..side {
            let (dx, dy) = ((x as f64 - c) / half_diag, (y as f64 - c) / half_diag);
            let s = 1.0 + k1 * (dx * dx + dy * dy);
            let (sx, sy) = (c + dx * s * half_diag, c + dy * s * half_diag);
            let (sx, sy) = (
                sx.clamp(0.0, side as f64 - 1.0),
                sy.clamp(0.0, side as f64 - 1.0),
            );
            let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(side - 1), (y0 + 1).min(side - 1));
            let (fx, fy) = ((sx - x0 as f64) as f32, (sy - y0 as f64) as f32);
            for ch in 0..3 {
                let top = at(x0, y0, ch) * (1.0 - fx) + at(x1, y0, ch) * fx;
                let bottom = at(x0, y1, ch) * (1.0 - fx) + at(x1, y1, ch) * fx;
                out[(y * side + x) * 3 + ch] = top * (1.0 - fy) + bottom * fy;
            }
        }
    }
    out
}

/// A separable Gaussian blur with clamped edges.
fn blur(img: &mut [f32], side: usize, sigma: f64) {
    let radius = (3.0 * sigma).ceil() as isize;
    let mut kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    let n = side as isize;
    let mut tmp = vec![0.0f32; img.len()];
    let idx = |x: isize, y: isize, ch: usize| ((y * n + x) * 3) as usize + ch;
    for y in 0..n {
        for x in 0..n {
            for ch in 0..3 {
                let mut acc = 0.0;
                for (k, w) in kernel.iter().enumerate() {
                    let xx = (x + k as isize - radius).clamp(0, n - 1);
                    acc += w * img[idx(xx, y, ch)];
                }
                tmp[idx(x, y, ch)] = acc;
            }
        }
    }
    for y in 0..n {
        for x in 0..n {
            for ch in 0..3 {
                let mut acc = 0.0;
                for (k, w) in kernel.iter().enumerate() {
                    let yy = (y + k as isize - radius).clamp(0, n - 1);
                    acc += w * tmp[idx(x, yy, ch)];
                }
                img[idx(x, y, ch)] = acc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NONE: CameraEffects = CameraEffects {
        noise_std: 0.0,
        blur_px: 0.0,
        exposure: 1.0,
        gamma: 1.0,
        white_balance: [1.0; 3],
        k1: 0.0,
        noise_seed: 1,
    };

    fn checker(side: usize) -> Vec<u8> {
        (0..side * side * 3)
            .map(|i| {
                if ((i / 3) % side / 4 + (i / 3) / side / 4).is_multiple_of(2) {
                    200
                } else {
                    40
                }
            })
            .collect()
    }

    #[test]
    fn no_effect_is_the_identity_and_each_effect_changes_the_image() {
        let img = checker(32);
        let mut same = img.clone();
        NONE.apply(&mut same, 32, 0);
        assert_eq!(same, img);
        for e in [
            CameraEffects {
                noise_std: 4.0,
                ..NONE
            },
            CameraEffects {
                blur_px: 1.0,
                ..NONE
            },
            CameraEffects {
                exposure: 1.2,
                ..NONE
            },
            CameraEffects { gamma: 1.3, ..NONE },
            CameraEffects {
                white_balance: [1.1, 1.0, 0.9],
                ..NONE
            },
            CameraEffects { k1: -0.2, ..NONE },
        ] {
            let mut out = img.clone();
            e.apply(&mut out, 32, 0);
            assert_ne!(out, img, "{e:?}");
        }
    }

    #[test]
    fn noise_is_per_frame_and_reproducible() {
        let e = CameraEffects {
            noise_std: 3.0,
            ..NONE
        };
        let (mut a, mut b, mut c) = (vec![100u8; 48], vec![100u8; 48], vec![100u8; 48]);
        e.apply(&mut a, 4, 7);
        e.apply(&mut b, 4, 7);
        e.apply(&mut c, 4, 8);
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mean = a.iter().map(|&v| f64::from(v)).sum::<f64>() / 48.0;
        assert!((mean - 100.0).abs() < 2.0, "{mean}");
    }

    #[test]
    fn barrel_distortion_pulls_the_corners_in_and_keeps_the_centre() {
        // A white frame with a black border: barrel distortion shows more border at the corners.
        let side = 33;
        let mut img = vec![255u8; side * side * 3];
        for y in 0..side {
            for x in 0..side {
                if x < 2 || y < 2 || x >= side - 2 || y >= side - 2 {
                    img[(y * side + x) * 3..(y * side + x) * 3 + 3].fill(0);
                }
            }
        }
        let mut out = img.clone();
        CameraEffects { k1: 0.3, ..NONE }.apply(&mut out, side as u32, 0);
        let centre = (16 * side + 16) * 3;
        assert_eq!(out[centre], 255);
        // Pincushion (k1 > 0) samples from further out: the corner pixel's neighbour turns
        // black where it was white.
        let near_corner = (4 * side + 4) * 3;
        assert!(out[near_corner] < img[near_corner], "{}", out[near_corner]);
    }
}
