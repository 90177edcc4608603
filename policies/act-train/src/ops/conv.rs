//! The image backbone's operations on `(C, N, H, W)` activations (channel-major, samples
//! inside), so that one convolution over a batch is one matrix product: padded, strided
//! convolutions over patch matrices, a fixed per-channel affine (frozen batch norm),
//! ResNet's 3×3 / 2 max pool, and the feature map to token rows.

use pfp_net::matmul::{MatRef, matmul};
use pfp_net::patches::{PatchGeom, col2im, im2col};

use crate::tape::{Backward, Grads, Id, Tape};

/// A `(C, N, H, W)` activation's sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Map {
    pub c: usize,
    pub n: usize,
    pub h: usize,
    pub w: usize,
}

impl Map {
    pub fn len(self) -> usize {
        self.c * self.n * self.h * self.w
    }

    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

/// A square convolution's kernel, stride and padding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Kernel {
    pub k: usize,
    pub stride: usize,
    pub pad: usize,
}

fn out_side(side: usize, k: Kernel) -> usize {
    (side + 2 * k.pad - k.k) / k.stride + 1
}

fn geom(m: Map, k: Kernel) -> PatchGeom {
    PatchGeom {
        c: m.c,
        n: m.n,
        h: m.h,
        w: m.w,
        k: k.k,
        stride: k.stride,
        pad: k.pad,
    }
}

struct Conv {
    x: Id,
    weight: Id,
    m: Map,
    k: Kernel,
    c_out: usize,
    /// The patch matrix, `(c_in·k·k) × positions`.
    cols: Vec<f32>,
}

impl Backward for Conv {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let patch = self.m.c * self.k.k * self.k.k;
        let positions = self.cols.len() / patch;
        let w = cx.value(self.weight);
        // g is c_out × positions.
        if let Some(dw) = cx.get(self.weight) {
            matmul(
                dw,
                MatRef::rows(g, self.c_out, positions),
                MatRef::rows(&self.cols, patch, positions).t(),
                true,
            );
        }
        if let Some(dx) = cx.get(self.x) {
            let mut dcols = vec![0.0f32; positions * patch];
            matmul(
                &mut dcols,
                MatRef::rows(w, self.c_out, patch).t(),
                MatRef::rows(g, self.c_out, positions),
                false,
            );
            col2im(&dcols, dx, &geom(self.m, self.k));
        }
    }
}

struct ChannelAffine {
    x: Id,
    plane: usize,
    scale: Vec<f32>,
}

impl Backward for ChannelAffine {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        if let Some(dx) = cx.get(self.x) {
            for ((d, g), s) in dx
                .chunks_exact_mut(self.plane)
                .zip(g.chunks_exact(self.plane))
                .zip(&self.scale)
            {
                for (d, g) in d.iter_mut().zip(g) {
                    *d += g * s;
                }
            }
        }
    }
}

struct MaxPool {
    x: Id,
    /// The input index each output took.
    arg: Vec<u32>,
}

impl Backward for MaxPool {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        if let Some(dx) = cx.get(self.x) {
            for (a, g) in self.arg.iter().zip(g) {
                dx[*a as usize] += g;
            }
        }
    }
}

struct ToRows {
    x: Id,
    m: Map,
}

impl Backward for ToRows {
    fn backward(&self, _out: Id, g: &[f32], cx: &mut Grads<'_, '_>) {
        let Map { c, n, h, w } = self.m;
        let cells = h * w;
        if let Some(dx) = cx.get(self.x) {
            for ch in 0..c {
                for b in 0..n {
                    for p in 0..cells {
                        dx[(ch * n + b) * cells + p] += g[(b * cells + p) * c + ch];
                    }
                }
            }
        }
    }
}

impl Tape<'_> {
    /// A convolution without bias of the `(C, N, H, W)` input `x` (sizes `m`) with `weight`
    /// `(c_out, c_in, k, k)`: its output and sizes.
    pub fn conv(&mut self, x: Id, m: Map, weight: Id, c_out: usize, k: Kernel) -> (Id, Map) {
        let (ho, wo) = (out_side(m.h, k), out_side(m.w, k));
        let patch = m.c * k.k * k.k;
        let positions = m.n * ho * wo;
        let mut cols = vec![0.0f32; positions * patch];
        im2col(self.value(x), &mut cols, &geom(m, k));
        let mut y = vec![0.0f32; c_out * positions];
        matmul(
            &mut y,
            MatRef::rows(self.value(weight), c_out, patch),
            MatRef::rows(&cols, patch, positions),
            false,
        );
        let out = Map {
            c: c_out,
            n: m.n,
            h: ho,
            w: wo,
        };
        let id = self.push(
            y,
            &[x, weight],
            Conv {
                x,
                weight,
                m,
                k,
                c_out,
                cols,
            },
        );
        (id, out)
    }

    /// `y = x·scale[c] + shift[c]` per channel (a frozen batch norm).
    pub fn channel_affine(&mut self, x: Id, m: Map, scale: Vec<f32>, shift: &[f32]) -> Id {
        let plane = m.n * m.h * m.w;
        let mut y = self.value(x).to_vec();
        for ((v, s), t) in y.chunks_exact_mut(plane).zip(&scale).zip(shift) {
            for v in v {
                *v = *v * s + t;
            }
        }
        self.push(y, &[x], ChannelAffine { x, plane, scale })
    }

    /// 3×3 max pooling, stride 2, padding 1.
    pub fn max_pool(&mut self, x: Id, m: Map) -> (Id, Map) {
        let k = Kernel {
            k: 3,
            stride: 2,
            pad: 1,
        };
        let (ho, wo) = (out_side(m.h, k), out_side(m.w, k));
        let xv = self.value(x);
        let planes = m.c * m.n;
        let mut y = vec![f32::NEG_INFINITY; planes * ho * wo];
        let mut arg = vec![0u32; y.len()];
        for p in 0..planes {
            for oy in 0..ho {
                for ox in 0..wo {
                    let o = (p * ho + oy) * wo + ox;
                    for ky in 0..3 {
                        let iy = (oy * 2 + ky) as isize - 1;
                        if iy < 0 || iy as usize >= m.h {
                            continue;
                        }
                        for kx in 0..3 {
                            let ix = (ox * 2 + kx) as isize - 1;
                            if ix < 0 || ix as usize >= m.w {
                                continue;
                            }
                            let at = (p * m.h + iy as usize) * m.w + ix as usize;
                            if xv[at] > y[o] {
                                y[o] = xv[at];
                                arg[o] = at as u32;
                            }
                        }
                    }
                }
            }
        }
        let out = Map {
            c: m.c,
            n: m.n,
            h: ho,
            w: wo,
        };
        (self.push(y, &[x], MaxPool { x, arg }), out)
    }

    /// The feature map as token rows: row `(n, cell)` holds the `C` channels of that cell.
    pub fn to_rows(&mut self, x: Id, m: Map) -> Id {
        let Map { c, n, h, w } = m;
        let cells = h * w;
        let xv = self.value(x);
        let mut y = vec![0.0f32; m.len()];
        for ch in 0..c {
            for b in 0..n {
                for p in 0..cells {
                    y[(b * cells + p) * c + ch] = xv[(ch * n + b) * cells + p];
                }
            }
        }
        self.push(y, &[x], ToRows { x, m })
    }
}
