//! The ResNet backbone of ACT's inference pass: the stem, the residual stages up to the
//! last feature map, frozen batch norm, and the convolution and max pooling they run on.

use pfp_net::matmul::{MatRef, matmul};
use pfp_net::patches::{PatchGeom, im2col_rows};

use super::{ActNet, NORM_EPS};

impl ActNet {
    /// The ResNet up to its last stage: `(features (C, h, w), h, w, C)`.
    pub(super) fn backbone(
        &self,
        x: Vec<f32>,
        h: usize,
        w: usize,
    ) -> (Vec<f32>, usize, usize, usize) {
        let b = "model.backbone";
        let (mut x, mut h, mut w) = conv(
            &x,
            3,
            h,
            w,
            self.t(&format!("{b}.conv1.weight")),
            64,
            7,
            2,
            3,
        );
        self.batch_norm(&mut x, &format!("{b}.bn1"), 64, true);
        (x, h, w) = max_pool(&x, 64, h, w);
        let mut c = 64;
        for (stage, blocks) in self.config.backbone_blocks().into_iter().enumerate() {
            let out = 64 << stage;
            for k in 0..blocks {
                let p = format!("{b}.layer{}.{k}", stage + 1);
                let stride = if k == 0 && stage > 0 { 2 } else { 1 };
                let (mut y, oh, ow) = conv(
                    &x,
                    c,
                    h,
                    w,
                    self.t(&format!("{p}.conv1.weight")),
                    out,
                    3,
                    stride,
                    1,
                );
                self.batch_norm(&mut y, &format!("{p}.bn1"), out, true);
                let (mut y, _, _) = conv(
                    &y,
                    out,
                    oh,
                    ow,
                    self.t(&format!("{p}.conv2.weight")),
                    out,
                    3,
                    1,
                    1,
                );
                self.batch_norm(&mut y, &format!("{p}.bn2"), out, false);
                let skip = if k == 0 && stage > 0 {
                    let (mut s, _, _) = conv(
                        &x,
                        c,
                        h,
                        w,
                        self.t(&format!("{p}.downsample.0.weight")),
                        out,
                        1,
                        2,
                        0,
                    );
                    self.batch_norm(&mut s, &format!("{p}.downsample.1"), out, false);
                    s
                } else {
                    x
                };
                for (v, s) in y.iter_mut().zip(&skip) {
                    *v = (*v + s).max(0.0);
                }
                (x, h, w, c) = (y, oh, ow, out);
            }
        }
        (x, h, w, c)
    }

    /// A frozen batch norm over `(c, …)` planes, then ReLU where asked.
    fn batch_norm(&self, x: &mut [f32], name: &str, c: usize, relu: bool) {
        let (g, b) = (
            self.t(&format!("{name}.weight")),
            self.t(&format!("{name}.bias")),
        );
        let (m, v) = (
            self.t(&format!("{name}.running_mean")),
            self.t(&format!("{name}.running_var")),
        );
        let plane = x.len() / c;
        for (ch, values) in x.chunks_exact_mut(plane).enumerate() {
            let scale = g[ch] / (v[ch] + NORM_EPS).sqrt();
            let shift = b[ch] - m[ch] * scale;
            for value in values {
                let y = *value * scale + shift;
                *value = if relu { y.max(0.0) } else { y };
            }
        }
    }
}

/// A convolution without bias, NCHW, square kernel: `(y, h_out, w_out)`.
#[allow(clippy::too_many_arguments)]
fn conv(
    x: &[f32],
    c_in: usize,
    h: usize,
    w: usize,
    weight: &[f32],
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
) -> (Vec<f32>, usize, usize) {
    let g = PatchGeom {
        c: c_in,
        n: 1,
        h,
        w,
        k,
        stride,
        pad,
    };
    let (ho, wo) = g.out();
    let patch = g.patch();
    // Output rows in blocks whose patch matrix stays small (about 1 MB), each block's
    // product copied into its columns of y (c_out × positions).
    let block = (256 * 1024 / (patch * wo).max(1)).clamp(1, ho.max(1));
    let mut cols = vec![0.0f32; patch * block * wo];
    let mut part = vec![0.0f32; c_out * block * wo];
    let mut y = vec![0.0f32; c_out * ho * wo];
    for oy in (0..ho).step_by(block) {
        let rows = oy..(oy + block).min(ho);
        let cells = rows.len() * wo;
        im2col_rows(x, &mut cols[..patch * cells], &g, rows);
        matmul(
            &mut part[..c_out * cells],
            MatRef::rows(weight, c_out, patch),
            MatRef::rows(&cols[..patch * cells], patch, cells),
            false,
        );
        for ch in 0..c_out {
            y[ch * ho * wo + oy * wo..][..cells].copy_from_slice(&part[ch * cells..][..cells]);
        }
    }
    (y, ho, wo)
}

/// 3×3 max pooling, stride 2, padding 1 (ResNet's stem).
fn max_pool(x: &[f32], c: usize, h: usize, w: usize) -> (Vec<f32>, usize, usize) {
    let (ho, wo) = ((h + 2 - 3) / 2 + 1, (w + 2 - 3) / 2 + 1);
    let mut y = vec![f32::NEG_INFINITY; c * ho * wo];
    for ch in 0..c {
        for oy in 0..ho {
            for ox in 0..wo {
                let mut m = f32::NEG_INFINITY;
                for ky in 0..3 {
                    for kx in 0..3 {
                        let (iy, ix) = ((oy * 2 + ky) as isize - 1, (ox * 2 + kx) as isize - 1);
                        if iy >= 0 && ix >= 0 && (iy as usize) < h && (ix as usize) < w {
                            m = m.max(x[(ch * h + iy as usize) * w + ix as usize]);
                        }
                    }
                }
                y[(ch * ho + oy) * wo + ox] = m;
            }
        }
    }
    (y, ho, wo)
}
