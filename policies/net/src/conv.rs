//! im2col / col2im on channels-last activations, and the image patch builder for the first
//! convolution (which reads bytes through a normalisation lookup table, so the image never
//! needs a float copy and no gradient is ever formed for it).

use pfp_api::IMAGE_SIDE;

use crate::spec::{CONV1, ConvSpec};

/// Image-space augmentation of one training sample: a zoom about the image centre and a
/// shift in pixels (nearest pixel, edges replicated), then a colour transform on [0, 1]
/// intensities, `out = mix · rgb + offset` (clamped). The zoom and shift stand in for camera
/// moves, the mixing matrix for light and colour changes. [`ImageAug::NONE`] is the identity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageAug {
    pub dx: f32,
    pub dy: f32,
    /// Magnification: above 1 the scene looks closer.
    pub scale: f32,
    /// Row `c` gives output channel `c` as a combination of the input channels.
    pub mix: [[f32; 3]; 3],
    pub offset: [f32; 3],
}

impl ImageAug {
    pub const NONE: Self = Self {
        dx: 0.0,
        dy: 0.0,
        scale: 1.0,
        mix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        offset: [0.0; 3],
    };
}

/// Writes the conv1 patch rows of one `96×96×3` image into `cols`
/// (`positions × patch`, patch ordered `(ky, kx, c)`), through `lut` (see
/// [`crate::Normalizer::image_lut`]). With an augmentation, the warped and colour-transformed
/// normalised image is first built in `warped` (`96·96·3` floats).
pub fn image_patches(
    image: &[u8],
    aug: &ImageAug,
    lut: &[[f32; 256]; 3],
    warped: &mut [f32],
    cols: &mut [f32],
) {
    let c = CONV1;
    let patch = c.patch();
    if *aug == ImageAug::NONE {
        for oy in 0..c.side_out {
            for ox in 0..c.side_out {
                let row = &mut cols[(oy * c.side_out + ox) * patch..][..patch];
                let mut k = 0;
                for ky in 0..c.kernel {
                    let y = oy * c.stride + ky;
                    let px = &image[(y * IMAGE_SIDE + ox * c.stride) * 3..][..c.kernel * 3];
                    for p in px.chunks_exact(3) {
                        row[k] = lut[0][p[0] as usize];
                        row[k + 1] = lut[1][p[1] as usize];
                        row[k + 2] = lut[2][p[2] as usize];
                        k += 3;
                    }
                }
            }
        }
        return;
    }
    warp(image, aug, lut, warped);
    let run = c.kernel * 3;
    for oy in 0..c.side_out {
        for ox in 0..c.side_out {
            let row = &mut cols[(oy * c.side_out + ox) * patch..][..patch];
            for ky in 0..c.kernel {
                let src = ((oy * c.stride + ky) * IMAGE_SIDE + ox * c.stride) * 3;
                row[ky * run..(ky + 1) * run].copy_from_slice(&warped[src..src + run]);
            }
        }
    }
}

/// The augmented image of a `96×96×3` byte image, normalised through `lut` (`96·96·3`
/// floats, channels last).
pub fn warp(image: &[u8], aug: &ImageAug, lut: &[[f32; 256]; 3], out: &mut [f32]) {
    // lut is affine in v/255: lut[v] = l0 + (l1 − l0)·v/255, so it also normalises intensities.
    let l0: [f32; 3] = std::array::from_fn(|ch| lut[ch][0]);
    let span: [f32; 3] = std::array::from_fn(|ch| lut[ch][255] - lut[ch][0]);
    let centre = (IMAGE_SIDE as f32 - 1.0) / 2.0;
    let max = IMAGE_SIDE as f32 - 1.0;
    let src = |d: usize, shift: f32| {
        ((centre + (d as f32 - centre) / aug.scale - shift).round()).clamp(0.0, max) as usize
    };
    let xs: Vec<usize> = (0..IMAGE_SIDE).map(|x| src(x, aug.dx)).collect();
    for y in 0..IMAGE_SIDE {
        let sy = src(y, aug.dy);
        for (x, &sx) in xs.iter().enumerate() {
            let p = &image[(sy * IMAGE_SIDE + sx) * 3..][..3];
            let rgb = [f32::from(p[0]), f32::from(p[1]), f32::from(p[2])].map(|v| v / 255.0);
            let o = &mut out[(y * IMAGE_SIDE + x) * 3..][..3];
            for ch in 0..3 {
                let m = aug.mix[ch];
                let v = (m[0] * rgb[0] + m[1] * rgb[1] + m[2] * rgb[2] + aug.offset[ch])
                    .clamp(0.0, 1.0);
                o[ch] = l0[ch] + span[ch] * v;
            }
        }
    }
}

/// Patch rows of a batch of `side_in² × c_in` activations: `batch·positions × patch`.
pub fn im2col<T: Copy>(spec: &ConvSpec, batch: usize, input: &[T], cols: &mut [T]) {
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

/// [`im2col`] of one sample's bytes (the int8 path's quantized activations).
pub(crate) fn im2col_u8(spec: &ConvSpec, input: &[u8], cols: &mut [u8]) {
    im2col(spec, 1, input, cols);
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
        let mut warped = vec![0.0; IMAGE_SIDE * IMAGE_SIDE * 3];
        image_patches(&image, &ImageAug::NONE, &lut, &mut warped, &mut cols);
        let plain = cols.clone();
        // The warp path with an identity-valued (but not NONE) augmentation agrees.
        let near = ImageAug {
            offset: [0.0, 0.0, 1e-9],
            ..ImageAug::NONE
        };
        image_patches(&image, &near, &lut, &mut warped, &mut cols);
        for (a, b) in plain.iter().zip(&cols) {
            assert!((a - b).abs() < 1e-5);
        }
        // Position (oy=1, ox=2), ky=3, kx=4, channel 1 → pixel (7, 12).
        let row = (CONV1.side_out + 2) * CONV1.patch();
        let k = (3 * CONV1.kernel + 4) * 3 + 1;
        let want = f32::from(image[(7 * IMAGE_SIDE + 12) * 3 + 1]) / 255.0;
        assert!((cols[row + k] - want).abs() < 1e-6);
    }
}
