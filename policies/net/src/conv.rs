//! im2col / col2im on channels-last activations, and the image patch builder for the first
//! convolution (which reads bytes through a normalisation lookup table, so the image never
//! needs a float copy and no gradient is ever formed for it).

use pfp_api::IMAGE_SIDE;

use crate::spec::{CONV1, ConvSpec};

/// Image-space augmentation of one training sample: a shift in pixels (edges replicated) and a
/// per-channel gain and offset on [0, 1] intensities. [`ImageAug::NONE`] is the identity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageAug {
    pub dx: i32,
    pub dy: i32,
    pub gain: [f32; 3],
    pub offset: [f32; 3],
}

impl ImageAug {
    pub const NONE: Self = Self {
        dx: 0,
        dy: 0,
        gain: [1.0; 3],
        offset: [0.0; 3],
    };
}

/// Writes the conv1 patch rows of one `96×96×3` image into `cols`
/// (`positions × patch`, patch ordered `(ky, kx, c)`), through `lut` (see
/// [`crate::Normalizer::image_lut`]) after `aug`.
pub fn image_patches(image: &[u8], aug: &ImageAug, lut: &[[f32; 256]; 3], cols: &mut [f32]) {
    let c = CONV1;
    let lut: [[f32; 256]; 3] = if *aug == ImageAug::NONE {
        *lut
    } else {
        // Fold the photometric jitter into the table: value(v) = lut⁻¹ applied after jitter.
        std::array::from_fn(|ch| {
            std::array::from_fn(|v| {
                let x = (v as f32 / 255.0 * aug.gain[ch] + aug.offset[ch]).clamp(0.0, 1.0);
                // lut is affine in v/255: lut[v] = (v/255 − mean)/std.
                let (l0, l1) = (lut[ch][0], lut[ch][255]);
                l0 + (l1 - l0) * x
            })
        })
    };
    let max = IMAGE_SIDE as i32 - 1;
    let patch = c.patch();
    for oy in 0..c.side_out {
        for ox in 0..c.side_out {
            let row = &mut cols[(oy * c.side_out + ox) * patch..][..patch];
            let mut k = 0;
            for ky in 0..c.kernel {
                let y = ((oy * c.stride + ky) as i32 + aug.dy).clamp(0, max) as usize;
                for kx in 0..c.kernel {
                    let x = ((ox * c.stride + kx) as i32 + aug.dx).clamp(0, max) as usize;
                    let px = &image[(y * IMAGE_SIDE + x) * 3..][..3];
                    row[k] = lut[0][px[0] as usize];
                    row[k + 1] = lut[1][px[1] as usize];
                    row[k + 2] = lut[2][px[2] as usize];
                    k += 3;
                }
            }
        }
    }
}

/// Patch rows of a batch of `side_in² × c_in` activations: `batch·positions × patch`.
pub fn im2col(spec: &ConvSpec, batch: usize, input: &[f32], cols: &mut [f32]) {
    let (si, so, k, s, ci) = (
        spec.side_in,
        spec.side_out,
        spec.kernel,
        spec.stride,
        spec.c_in,
    );
    let run = k * ci;
    let patch = spec.patch();
    for n in 0..batch {
        for oy in 0..so {
            for ox in 0..so {
                let row = ((n * so + oy) * so + ox) * patch;
                for ky in 0..k {
                    let src = ((n * si + oy * s + ky) * si + ox * s) * ci;
                    cols[row + ky * run..row + (ky + 1) * run]
                        .copy_from_slice(&input[src..src + run]);
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: sums patch-row gradients back onto the input (`grad_in` is
/// overwritten).
pub fn col2im(spec: &ConvSpec, batch: usize, cols: &[f32], grad_in: &mut [f32]) {
    let (si, so, k, s, ci) = (
        spec.side_in,
        spec.side_out,
        spec.kernel,
        spec.stride,
        spec.c_in,
    );
    let run = k * ci;
    let patch = spec.patch();
    grad_in[..batch * si * si * ci].fill(0.0);
    for n in 0..batch {
        for oy in 0..so {
            for ox in 0..so {
                let row = ((n * so + oy) * so + ox) * patch;
                for ky in 0..k {
                    let dst = ((n * si + oy * s + ky) * si + ox * s) * ci;
                    let src = &cols[row + ky * run..row + (ky + 1) * run];
                    for (d, v) in grad_in[dst..dst + run].iter_mut().zip(src) {
                        *d += v;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::CONV2;

    #[test]
    fn col2im_is_the_adjoint_of_im2col() {
        // <im2col(x), y> == <x, col2im(y)> for any x, y.
        let s = CONV2;
        let n_in = 2 * s.side_in * s.side_in * s.c_in;
        let n_cols = 2 * s.positions() * s.patch();
        let x: Vec<f32> = (0..n_in).map(|i| ((i * 7919) % 97) as f32 / 97.0).collect();
        let y: Vec<f32> = (0..n_cols)
            .map(|i| ((i * 104_729) % 89) as f32 / 89.0)
            .collect();
        let mut cols = vec![0.0; n_cols];
        im2col(&s, 2, &x, &mut cols);
        let mut back = vec![0.0; n_in];
        col2im(&s, 2, &y, &mut back);
        let lhs: f64 = cols.iter().zip(&y).map(|(a, b)| f64::from(a * b)).sum();
        let rhs: f64 = x.iter().zip(&back).map(|(a, b)| f64::from(a * b)).sum();
        assert!(
            (lhs - rhs).abs() < 1e-6 * lhs.abs().max(1.0),
            "{lhs} vs {rhs}"
        );
    }

    #[test]
    fn identity_augmentation_reads_the_image_through_the_table() {
        let image: Vec<u8> = (0..IMAGE_SIDE * IMAGE_SIDE * 3)
            .map(|i| (i % 251) as u8)
            .collect();
        let lut = crate::Normalizer::identity().image_lut();
        let mut cols = vec![0.0; CONV1.positions() * CONV1.patch()];
        image_patches(&image, &ImageAug::NONE, &lut, &mut cols);
        // Position (oy=1, ox=2), ky=3, kx=4, channel 1 → pixel (7, 12).
        let row = (CONV1.side_out + 2) * CONV1.patch();
        let k = (3 * CONV1.kernel + 4) * 3 + 1;
        let want = f32::from(image[(7 * IMAGE_SIDE + 12) * 3 + 1]) / 255.0;
        assert!((cols[row + k] - want).abs() < 1e-6);
    }
}
