//! Patch matrices of `(C, N, H, W)` activations (channel-major, samples inside; `N = 1` is a
//! plain `CHW` image) for square, padded, strided convolutions as one matrix product per
//! layer: row `(c, ky, kx)`, column `(n, oy, ox)`, zero in the padding. ACT's inference pass
//! and its trainer share them.

/// A convolution's input sizes and kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PatchGeom {
    pub c: usize,
    pub n: usize,
    pub h: usize,
    pub w: usize,
    pub k: usize,
    pub stride: usize,
    pub pad: usize,
}

impl PatchGeom {
    /// The output's `(height, width)`.
    pub fn out(&self) -> (usize, usize) {
        let side = |s: usize| (s + 2 * self.pad - self.k) / self.stride + 1;
        (side(self.h), side(self.w))
    }

    /// Rows of the patch matrix.
    pub fn patch(&self) -> usize {
        self.c * self.k * self.k
    }

    /// Columns of the patch matrix.
    pub fn positions(&self) -> usize {
        let (ho, wo) = self.out();
        self.n * ho * wo
    }

    /// Calls `f(at, src, count)` for each run of `count` columns from `at` in the matrix of
    /// output rows `rows` that read the input from `src` on, `stride` apart (the padding is
    /// skipped).
    fn for_each_run(&self, rows: std::ops::Range<usize>, mut f: impl FnMut(usize, usize, usize)) {
        let (_, wo) = self.out();
        let r = rows.len();
        let positions = self.n * r * wo;
        let (pad, stride) = (self.pad as isize, self.stride);
        let inside = |ox: usize, kx: usize| {
            let ix = (ox * stride + kx) as isize - pad;
            ix >= 0 && ix < self.w as isize
        };
        // The output columns whose input column lies inside, per kx.
        let spans: Vec<(usize, usize)> = (0..self.k)
            .map(|kx| {
                let first = (0..wo).find(|&ox| inside(ox, kx)).unwrap_or(wo);
                let last = (first..wo)
                    .take_while(|&ox| inside(ox, kx))
                    .last()
                    .map_or(first, |o| o + 1);
                (first, last)
            })
            .collect();
        for c in 0..self.c {
            for ky in 0..self.k {
                for (kx, &(first, last)) in spans.iter().enumerate() {
                    let row = (c * self.k + ky) * self.k + kx;
                    for b in 0..self.n {
                        let plane = (c * self.n + b) * self.h * self.w;
                        for oy in rows.clone() {
                            let iy = (oy * stride + ky) as isize - pad;
                            if iy < 0 || iy as usize >= self.h || first == last {
                                continue;
                            }
                            let x0 = ((first * stride + kx) as isize - pad) as usize;
                            let at = row * positions + (b * r + oy - rows.start) * wo + first;
                            f(at, plane + iy as usize * self.w + x0, last - first);
                        }
                    }
                }
            }
        }
    }
}

/// im2col: the patch matrix of `x` into `cols` (`patch × positions`; it must start zeroed,
/// the padding is left as it is).
pub fn im2col(x: &[f32], cols: &mut [f32], g: &PatchGeom) {
    fill(x, cols, g, 0..g.out().0);
}

/// im2col of the output rows `rows` only: `cols` is `patch × (n · rows · w_out)`, columns
/// `(n, oy − rows.start, ox)`; it is zeroed first.
pub fn im2col_rows(x: &[f32], cols: &mut [f32], g: &PatchGeom, rows: std::ops::Range<usize>) {
    cols.fill(0.0);
    fill(x, cols, g, rows);
}

fn fill(x: &[f32], cols: &mut [f32], g: &PatchGeom, rows: std::ops::Range<usize>) {
    let s = g.stride;
    g.for_each_run(rows, |at, src, count| {
        let dst = &mut cols[at..at + count];
        if s == 1 {
            dst.copy_from_slice(&x[src..src + count]);
        } else {
            for (j, d) in dst.iter_mut().enumerate() {
                *d = x[src + j * s];
            }
        }
    });
}

/// col2im: adds each entry of the patch matrix back into `x`.
pub fn col2im(cols: &[f32], x: &mut [f32], g: &PatchGeom) {
    let s = g.stride;
    g.for_each_run(0..g.out().0, |at, src, count| {
        for (j, v) in cols[at..at + count].iter().enumerate() {
            x[src + j * s] += v;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blocks of output rows give the full matrix's columns, and col2im adds back what a
    /// naive per-entry loop adds.
    #[test]
    fn row_blocks_and_col2im_agree_with_the_full_matrix() {
        let g = PatchGeom {
            c: 2,
            n: 1,
            h: 9,
            w: 7,
            k: 3,
            stride: 2,
            pad: 1,
        };
        let x: Vec<f32> = (0..g.c * g.h * g.w)
            .map(|i| (i * 7 % 13) as f32 - 6.0)
            .collect();
        let (ho, wo) = g.out();
        let mut full = vec![0.0f32; g.patch() * g.positions()];
        im2col(&x, &mut full, &g);
        for start in (0..ho).step_by(2) {
            let rows = start..(start + 2).min(ho);
            let cells = rows.len() * wo;
            let mut part = vec![7.0f32; g.patch() * cells];
            im2col_rows(&x, &mut part, &g, rows);
            for p in 0..g.patch() {
                let want = &full[p * g.positions() + start * wo..][..cells];
                assert_eq!(
                    &part[p * cells..][..cells],
                    want,
                    "patch row {p}, block {start}"
                );
            }
        }
        // A naive reference: entry (c, ky, kx) × (oy, ox) reads x[c][oy·s + ky − p][ox·s + kx − p].
        let mut naive = vec![0.0f32; x.len()];
        for c in 0..g.c {
            for ky in 0..g.k {
                for kx in 0..g.k {
                    for oy in 0..ho {
                        for ox in 0..wo {
                            let (iy, ix) = ((oy * 2 + ky) as isize - 1, (ox * 2 + kx) as isize - 1);
                            if iy < 0 || ix < 0 || iy as usize >= g.h || ix as usize >= g.w {
                                continue;
                            }
                            let row = (c * g.k + ky) * g.k + kx;
                            let v = full[row * g.positions() + oy * wo + ox];
                            assert_eq!(v, x[(c * g.h + iy as usize) * g.w + ix as usize]);
                            naive[(c * g.h + iy as usize) * g.w + ix as usize] += v;
                        }
                    }
                }
            }
        }
        let mut back = vec![0.0f32; x.len()];
        col2im(&full, &mut back, &g);
        assert_eq!(back, naive);
    }
}
