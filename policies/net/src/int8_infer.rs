//! One sample through a [`QuantNet`]: conv1 on the image bytes, the other convolutions and
//! the large layers as integer products on inputs quantized to `u8`, the small layers in
//! fp32, and the output decoded.

use pfp_api::PROPRIO_DIM;

use super::{Kernel, Layer, QuantNet};
use crate::conv::im2col_u8;
use crate::forward::{IMAGE_BYTES, controller_row, decode};
use crate::qgemm::Int8Kernel;
use crate::spec::*;

/// Quantizes `y` (never negative) to bytes with scale `max / 255`; returns the scale.
fn quantize_relu(y: &[f32], u: &mut [u8]) -> f32 {
    let m = y.iter().fold(0.0f32, |m, &v| m.max(v));
    let s = if m > 0.0 { m / 255.0 } else { 1.0 };
    let inv = 1.0 / s;
    // Round half up, which for values that are never negative is `f32::round`; the cast
    // saturates.
    for (u, &v) in u.iter_mut().zip(y) {
        *u = (v * inv + 0.5) as u8;
    }
    s
}

fn float_linear(w: &[f32], bias: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
    let fan_in = x.len();
    for ((y, row), b) in y.iter_mut().zip(w.chunks_exact(fan_in)).zip(bias) {
        let v = row.iter().zip(x).map(|(a, b)| a * b).sum::<f32>() + b;
        *y = if relu { v.max(0.0) } else { v };
    }
}

impl QuantNet {
    /// One sample: `image` (`96·96·3` bytes) and raw `proprio` (11) to the decoded
    /// `(action, state)`, as [`decode`] gives them.
    ///
    /// # Panics
    /// If the image or proprioception has the wrong length (callers check user input).
    pub fn infer(&mut self, image: &[u8], proprio: &[f32]) -> ([f32; 6], Option<[f32; 15]>) {
        assert_eq!(image.len(), IMAGE_BYTES, "image size");
        assert_eq!(proprio.len(), PROPRIO_DIM, "proprioception size");
        let blind = self.norm.blind;
        self.conv1(if blind { None } else { Some(image) });
        let b = &mut self.buf;
        // conv2 and conv3 over the quantized map of the layer before.
        let n1 = CONV1.positions() * CONV1.c_out;
        let mut s_in = quantize_relu(&b.y[..n1], &mut b.u[..n1]);
        for (l, c) in [(L_CONV2, CONV2), (L_CONV3, CONV3)] {
            let (ni, no) = (c.side_in * c.side_in * c.c_in, c.positions() * c.c_out);
            let cols = &mut b.cols[..c.positions() * c.patch()];
            im2col_u8(&c, &b.u[..ni], cols);
            int8_layer(
                self.kernel,
                &self.layers[l],
                cols,
                c.positions(),
                s_in,
                &mut b.acc,
                &mut b.y[..no],
            );
            let dst = if l == L_CONV3 {
                &mut b.a3[..]
            } else {
                &mut b.u[..no]
            };
            s_in = quantize_relu(&b.y[..no], dst);
        }
        int8_layer(
            self.kernel,
            &self.layers[L_FC],
            &b.a3,
            1,
            s_in,
            &mut b.acc,
            &mut b.f,
        );

        // Proprioception, in fp32.
        let q = self.norm.proprio(proprio);
        let (p1, p2) = b.h.split_at_mut(PROPRIO_HIDDEN);
        self.layers[L_PROPRIO1].run_float(&q, &mut p1[..PROPRIO_HIDDEN], true);
        self.layers[L_PROPRIO2].run(
            self.kernel,
            &p1[..PROPRIO_HIDDEN],
            &mut p2[..PROPRIO_HIDDEN],
            &mut b.u,
            &mut b.acc,
        );
        b.z[..FEATURE].copy_from_slice(&b.f);
        b.z[FEATURE..].copy_from_slice(&p2[..PROPRIO_HIDDEN]);

        if self.arch.has_state() {
            let (h1, rest) = b.c.split_at_mut(HEAD_HIDDEN);
            self.layers[L_HEAD1].run(self.kernel, &b.z, h1, &mut b.u, &mut b.acc);
            self.layers[L_HEAD2].run(
                self.kernel,
                h1,
                &mut rest[..HEAD_HIDDEN],
                &mut b.u,
                &mut b.acc,
            );
            self.layers[L_HEAD3].run(
                self.kernel,
                &rest[..HEAD_HIDDEN],
                &mut b.s,
                &mut b.u,
                &mut b.acc,
            );
        }
        controller_row(self.arch, &b.s, &q, &b.f, &b.z, &mut b.cin);
        let hidden = self.arch.ctrl_hidden();
        let (c1, rest) = b.c.split_at_mut(hidden);
        self.layers[L_CTRL1].run(self.kernel, &b.cin, c1, &mut b.u, &mut b.acc);
        self.layers[L_CTRL2].run(self.kernel, c1, &mut rest[..hidden], &mut b.u, &mut b.acc);
        self.layers[L_CTRL3].run(self.kernel, &rest[..hidden], &mut b.a, &mut b.u, &mut b.acc);
        let s = self.arch.has_state().then_some(&b.s[..]);
        decode(&self.norm, s, &b.a)
    }

    /// conv1 on the image bytes (`None`: the learned-blind control's black image) into
    /// `buf.y` (after ReLU).
    fn conv1(&mut self, image: Option<&[u8]>) {
        let c = CONV1;
        let (k, ci, kk) = (c.kernel, c.c_in, c.kernel * c.kernel);
        let patch = c.patch();
        let b = &mut self.buf;
        let cols = &mut b.cols[..c.positions() * patch];
        match image {
            None => cols.fill(0),
            Some(image) => {
                // The image as one plane per channel, then each patch part is `k` runs of
                // `k` bytes from one plane.
                let side = pfp_api::IMAGE_SIDE;
                let planes = &mut b.planes;
                for (i, px) in image.chunks_exact(ci).enumerate() {
                    for ch in 0..ci {
                        planes[ch * side * side + i] = px[ch];
                    }
                }
                for oy in 0..c.side_out {
                    for ox in 0..c.side_out {
                        let row = &mut cols[(oy * c.side_out + ox) * patch..][..patch];
                        for ch in 0..ci {
                            let plane = &planes[ch * side * side..][..side * side];
                            for ky in 0..k {
                                let src = (oy * c.stride + ky) * side + ox * c.stride;
                                row[ch * kk + ky * k..][..k].copy_from_slice(&plane[src..src + k]);
                            }
                        }
                    }
                }
            }
        }
        let layer = &self.layers[L_CONV1];
        let Kernel::Int8 { q, scale } = &layer.kernel else {
            return;
        };
        let acc = &mut b.acc[..c.positions() * c.c_out * ci];
        q.gemm(self.kernel, cols, c.positions(), acc);
        let unit: [f32; 3] = std::array::from_fn(|ch| 1.0 / (255.0 * self.norm.image_std[ch]));
        let n = c.c_out;
        for (pos, y) in b.y[..c.positions() * n].chunks_exact_mut(n).enumerate() {
            let a = &acc[pos * ci * n..][..ci * n];
            let (a0, rest) = a.split_at(n);
            let (a1, a2) = rest.split_at(n);
            for o in 0..n {
                let sum = a0[o] as f32 * unit[0] + a1[o] as f32 * unit[1] + a2[o] as f32 * unit[2];
                y[o] = (sum * scale[o] + self.conv1_offset[o] + layer.bias[o]).max(0.0);
            }
        }
    }
}

/// An int8 layer over `rows` quantized input rows of scale `s_in` (the convolutions and the
/// layers [`QuantNet::new`] made int8; it leaves `y` alone for any other).
fn int8_layer(
    kernel: Int8Kernel,
    layer: &Layer,
    x: &[u8],
    rows: usize,
    s_in: f32,
    acc: &mut [i32],
    y: &mut [f32],
) {
    let Kernel::Int8 { q, scale } = &layer.kernel else {
        return;
    };
    let (n, relu) = (layer.spec.out, layer.relu());
    let acc = &mut acc[..rows * n];
    q.gemm(kernel, x, rows, acc);
    for (yr, ar) in y.chunks_exact_mut(n).zip(acc.chunks_exact(n)) {
        for o in 0..n {
            let v = ar[o] as f32 * (s_in * scale[o]) + layer.bias[o];
            yr[o] = if relu { v.max(0.0) } else { v };
        }
    }
}

impl Layer {
    /// ReLU after every layer but the head's and the controller's last.
    fn relu(&self) -> bool {
        !matches!(self.spec.name, "head3" | "ctrl3")
    }

    fn run_float(&self, x: &[f32], y: &mut [f32], relu: bool) {
        if let Kernel::Float { w } = &self.kernel {
            float_linear(w, &self.bias, x, y, relu);
        }
    }

    /// One sample through this layer, whichever kernel it has.
    fn run(&self, k: Int8Kernel, x: &[f32], y: &mut [f32], u: &mut [u8], acc: &mut [i32]) {
        match &self.kernel {
            Kernel::Float { .. } => self.run_float(x, y, self.relu()),
            Kernel::Int8 { .. } => {
                let u = &mut u[..x.len()];
                let s = quantize_relu(x, u);
                int8_layer(k, self, u, 1, s, acc, y);
            }
        }
    }
}
