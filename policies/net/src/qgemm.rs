//! The integer kernel of the int8 path: `u8` activation rows times `i8` weight rows, summed
//! exactly in `i32`.
//!
//! Weights are packed once into the layout of the x86 VNNI dot-product instruction
//! (`vpdpbusd`): blocks of 16 outputs, and for each group of 4 inputs the 16 outputs' 4
//! weights side by side (64 bytes). A step then multiplies 4 input bytes, broadcast, with 16
//! outputs' weights at once, and no horizontal sum is ever needed. On a CPU with AVX-512 VNNI
//! that instruction does it (64 multiply-adds each); elsewhere a portable loop over the same
//! layout does. Integer sums are exact, so both give the same result.

/// Outputs per block (one 512-bit register of `i32`).
const LANES: usize = 16;
/// Inputs per dot-product step.
const GROUP: usize = 4;
/// Bytes of one packed step: `LANES × GROUP`.
const STEP: usize = LANES * GROUP;

/// An `n_out × k` weight matrix in the packed layout, with `k` split into `parts` equal
/// contiguous parts whose sums are kept apart (conv1 sums each colour channel on its own).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Packed {
    n_out: usize,
    k: usize,
    parts: usize,
    /// Padded part length (a multiple of [`GROUP`]).
    seg: usize,
    /// `[part][block][step][lane][GROUP]`, zero padded.
    data: Vec<i8>,
}

impl Packed {
    /// Packs row-major `w` (`n_out × k`).
    ///
    /// # Panics
    /// If `parts` does not divide `k` or `w` is not `n_out × k`.
    pub fn new(w: &[i8], n_out: usize, k: usize, parts: usize) -> Self {
        assert!(
            parts > 0 && k.is_multiple_of(parts),
            "k must split into equal parts"
        );
        assert_eq!(w.len(), n_out * k, "weight size");
        let part = k / parts;
        let seg = part.div_ceil(GROUP) * GROUP;
        let blocks = n_out.div_ceil(LANES);
        let steps = seg / GROUP;
        let mut data = vec![0i8; parts * blocks * steps * STEP];
        for p in 0..parts {
            for o in 0..n_out {
                let (b, lane) = (o / LANES, o % LANES);
                for i in 0..part {
                    let (s, g) = (i / GROUP, i % GROUP);
                    data[((p * blocks + b) * steps + s) * STEP + lane * GROUP + g] =
                        w[o * k + p * part + i];
                }
            }
        }
        Self {
            n_out,
            k,
            parts,
            seg,
            data,
        }
    }

    fn blocks(&self) -> usize {
        self.n_out.div_ceil(LANES)
    }

    /// `acc[(r · parts + j) · n_out + o] = Σ_{i ∈ part j} x[r · k + i] · w[o · k + i]` for
    /// the `rows × k` activations `x`.
    ///
    /// # Panics
    /// If `x` or `acc` do not have the sizes `rows` gives.
    pub fn gemm(&self, x: &[u8], rows: usize, acc: &mut [i32]) {
        assert_eq!(x.len(), rows * self.k, "activation size");
        assert_eq!(
            acc.len(),
            rows * self.n_out * self.parts,
            "accumulator size"
        );
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512vnni")
            && std::arch::is_x86_feature_detected!("avx512bw")
        {
            #[allow(unsafe_code)]
            // SAFETY: `vnni::gemm` only needs the AVX-512 F/BW/VNNI instructions, and this CPU
            // has just been found to have them.
            unsafe {
                vnni::gemm(self, x, rows, acc);
            }
            return;
        }
        self.gemm_portable(x, rows, acc);
    }

    /// The same sums by a plain loop over the packed layout.
    fn gemm_portable(&self, x: &[u8], rows: usize, acc: &mut [i32]) {
        let (part, steps, blocks) = (self.k / self.parts, self.seg / GROUP, self.blocks());
        for r in 0..rows {
            for p in 0..self.parts {
                let xr = &x[r * self.k + p * part..][..part];
                for b in 0..blocks {
                    let mut lanes = [0i32; LANES];
                    let w = &self.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                    for (s, ws) in w.chunks_exact(STEP).enumerate() {
                        for (lane, wl) in ws.chunks_exact(GROUP).enumerate() {
                            for (g, &wv) in wl.iter().enumerate() {
                                let xv = xr.get(s * GROUP + g).copied().unwrap_or(0);
                                lanes[lane] += i32::from(xv) * i32::from(wv);
                            }
                        }
                    }
                    self.store(&lanes, r, p, b, acc);
                }
            }
        }
    }

    #[inline(always)]
    fn store(&self, lanes: &[i32; LANES], r: usize, p: usize, b: usize, acc: &mut [i32]) {
        let first = b * LANES;
        let start = (r * self.parts + p) * self.n_out + first;
        if first + LANES <= self.n_out {
            let dst: &mut [i32; LANES] = (&mut acc[start..start + LANES])
                .try_into()
                .unwrap_or_else(|_| unreachable!("a slice of LANES values"));
            *dst = *lanes;
        } else {
            let n = self.n_out - first;
            acc[start..start + n].copy_from_slice(&lanes[..n]);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod vnni {
    use std::arch::x86_64::{
        __m512i, _mm512_add_epi32, _mm512_dpbusd_epi32, _mm512_set1_epi32, _mm512_setzero_si512,
    };

    use super::{GROUP, Packed, STEP};

    /// Rows handled together, sharing each weight load.
    const ROWS: usize = 4;

    #[inline(always)]
    fn load(bytes: &[i8]) -> __m512i {
        bytemuck::pod_read_unaligned(bytemuck::cast_slice::<i8, u8>(&bytes[..STEP]))
    }

    /// The last, incomplete group of inputs as one `i32`, zero padded.
    fn tail(x: &[u8]) -> i32 {
        let rest = x.as_chunks::<GROUP>().1;
        let mut g = [0u8; GROUP];
        g[..rest.len()].copy_from_slice(rest);
        i32::from_le_bytes(g)
    }

    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    pub(super) fn gemm(w: &Packed, x: &[u8], rows: usize, acc: &mut [i32]) {
        let mut r = 0;
        while r + ROWS <= rows {
            rows_together(w, x, r, acc);
            r += ROWS;
        }
        while r < rows {
            one_row(w, x, r, acc);
            r += 1;
        }
    }

    /// Rows `r0 .. r0 + ROWS`, each weight load shared by all of them.
    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    fn rows_together(w: &Packed, x: &[u8], r0: usize, acc: &mut [i32]) {
        let (part, steps, blocks) = (w.k / w.parts, w.seg / GROUP, w.blocks());
        let full = part / GROUP;
        for p in 0..w.parts {
            let xs: [&[u8]; ROWS] =
                std::array::from_fn(|i| &x[(r0 + i) * w.k + p * part..][..part]);
            let groups: [&[[u8; GROUP]]; ROWS] = std::array::from_fn(|i| xs[i].as_chunks().0);
            for b in 0..blocks {
                let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                let mut sums = [_mm512_setzero_si512(); ROWS];
                for (s, ws) in wb.chunks_exact(STEP).take(full).enumerate() {
                    let wv = load(ws);
                    for (sum, xr) in sums.iter_mut().zip(&groups) {
                        let g = i32::from_le_bytes(xr[s]);
                        *sum = _mm512_dpbusd_epi32(*sum, _mm512_set1_epi32(g), wv);
                    }
                }
                if full < steps {
                    let wv = load(&wb[full * STEP..]);
                    for (sum, xr) in sums.iter_mut().zip(&xs) {
                        *sum = _mm512_dpbusd_epi32(*sum, _mm512_set1_epi32(tail(xr)), wv);
                    }
                }
                for (i, sum) in sums.iter().enumerate() {
                    w.store(&bytemuck::cast(*sum), r0 + i, p, b, acc);
                }
            }
        }
    }

    /// Row `r` alone, with independent sums over interleaved steps so that consecutive
    /// dot-product instructions do not wait on each other.
    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    fn one_row(w: &Packed, x: &[u8], r: usize, acc: &mut [i32]) {
        let (part, steps, blocks) = (w.k / w.parts, w.seg / GROUP, w.blocks());
        let full = part / GROUP;
        for p in 0..w.parts {
            let xr = &x[r * w.k + p * part..][..part];
            let groups: &[[u8; GROUP]] = xr.as_chunks().0;
            for b in 0..blocks {
                let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                let mut sums = [_mm512_setzero_si512(); ROWS];
                for (s, (ws, g)) in wb.chunks_exact(STEP).zip(groups).enumerate() {
                    let sum = &mut sums[s % ROWS];
                    let g = _mm512_set1_epi32(i32::from_le_bytes(*g));
                    *sum = _mm512_dpbusd_epi32(*sum, g, load(ws));
                }
                if full < steps {
                    let g = _mm512_set1_epi32(tail(xr));
                    sums[0] = _mm512_dpbusd_epi32(sums[0], g, load(&wb[full * STEP..]));
                }
                let total = _mm512_add_epi32(
                    _mm512_add_epi32(sums[0], sums[1]),
                    _mm512_add_epi32(sums[2], sums[3]),
                );
                w.store(&bytemuck::cast(total), r, p, b, acc);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(x: &[u8], rows: usize, k: usize, w: &[i8], n_out: usize, parts: usize) -> Vec<i32> {
        let part = k / parts;
        let mut out = vec![0; rows * n_out * parts];
        for r in 0..rows {
            for o in 0..n_out {
                for j in 0..parts {
                    out[(r * parts + j) * n_out + o] = (j * part..(j + 1) * part)
                        .map(|i| i32::from(x[r * k + i]) * i32::from(w[o * k + i]))
                        .sum();
                }
            }
        }
        out
    }

    #[test]
    fn packed_products_match_a_naive_loop_on_both_paths() {
        // Sizes that are and are not multiples of the block and group widths.
        for (rows, k, n_out, parts) in [
            (5, 576, 64, 1),
            (3, 192, 32, 3),
            (6, 30, 21, 2),
            (1, 7, 3, 1),
        ] {
            let x: Vec<u8> = (0..rows * k).map(|i| (i * 7919 % 256) as u8).collect();
            let mut w: Vec<i8> = (0..n_out * k)
                .map(|i| (i as i64 * 104_729 % 255 - 127) as i8)
                .collect();
            w[0] = -128;
            let packed = Packed::new(&w, n_out, k, parts);
            let want = naive(&x, rows, k, &w, n_out, parts);
            let mut acc = vec![0; want.len()];
            packed.gemm(&x, rows, &mut acc);
            assert_eq!(acc, want, "{rows}×{k}·{n_out} in {parts}");
            let mut acc = vec![0; want.len()];
            packed.gemm_portable(&x, rows, &mut acc);
            assert_eq!(acc, want, "portable {rows}×{k}·{n_out} in {parts}");
        }
    }
}
