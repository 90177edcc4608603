//! The x86 paths of [`crate::qgemm`]: AVX-512 VNNI, AVX-VNNI and AVX2, each over the same
//! packed layout (blocks of 16 outputs, 4 inputs per step).

/// AVX-512 F/BW/VNNI: one `vpdpbusd` does a whole 64-byte step.
pub(crate) mod vnni512 {
    use std::arch::x86_64::{
        __m512i, _mm512_add_epi32, _mm512_dpbusd_epi32, _mm512_set1_epi32, _mm512_setzero_si512,
    };

    use crate::qgemm_layout::{GROUP, Packed, STEP, group};

    /// Rows handled together, sharing each weight load.
    const ROWS: usize = 4;

    #[inline(always)]
    fn load(bytes: &[i8]) -> __m512i {
        bytemuck::pod_read_unaligned(bytemuck::cast_slice::<i8, u8>(&bytes[..STEP]))
    }

    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    pub(crate) fn gemm(w: &Packed, x: &[u8], rows: usize, acc: &mut [i32]) {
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
        for p in 0..w.parts {
            let xs: [&[u8]; ROWS] =
                std::array::from_fn(|i| &x[(r0 + i) * w.k + p * part..][..part]);
            for b in 0..blocks {
                let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                let mut sums = [_mm512_setzero_si512(); ROWS];
                for (s, ws) in wb.chunks_exact(STEP).enumerate() {
                    let wv = load(ws);
                    for (sum, xr) in sums.iter_mut().zip(&xs) {
                        let g = _mm512_set1_epi32(group(xr, s) as i32);
                        *sum = _mm512_dpbusd_epi32(*sum, g, wv);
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
        for p in 0..w.parts {
            let xr = &x[r * w.k + p * part..][..part];
            for b in 0..blocks {
                let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                let mut sums = [_mm512_setzero_si512(); ROWS];
                for (s, ws) in wb.chunks_exact(STEP).enumerate() {
                    let sum = &mut sums[s % ROWS];
                    let g = _mm512_set1_epi32(group(xr, s) as i32);
                    *sum = _mm512_dpbusd_epi32(*sum, g, load(ws));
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

/// Loads half `h` (outputs `8h .. 8h + 8`) of a 64-byte step.
#[inline(always)]
fn half(step: &[i8], h: usize) -> std::arch::x86_64::__m256i {
    bytemuck::pod_read_unaligned(bytemuck::cast_slice::<i8, u8>(&step[h * 32..h * 32 + 32]))
}

/// The outputs of a block for up to `R` rows, filled half by half.
type Lanes<const R: usize> = [[i32; crate::qgemm_layout::LANES]; R];

/// AVX-VNNI: the 256-bit `vpdpbusd`, two per 64-byte step.
pub(crate) mod vnni256 {
    use std::arch::x86_64::{_mm256_dpbusd_avx_epi32, _mm256_set1_epi32, _mm256_setzero_si256};

    use super::{Lanes, half};
    use crate::qgemm_layout::{GROUP, Packed, STEP, group};

    #[target_feature(enable = "avx2,avxvnni")]
    pub(crate) fn gemm(w: &Packed, x: &[u8], rows: usize, acc: &mut [i32]) {
        let mut r = 0;
        while r + 4 <= rows {
            rows_together::<4>(w, x, r, acc);
            r += 4;
        }
        while r < rows {
            rows_together::<1>(w, x, r, acc);
            r += 1;
        }
    }

    #[target_feature(enable = "avx2,avxvnni")]
    fn rows_together<const R: usize>(w: &Packed, x: &[u8], r0: usize, acc: &mut [i32]) {
        let (part, steps, blocks) = (w.k / w.parts, w.seg / GROUP, w.blocks());
        for p in 0..w.parts {
            let xs: [&[u8]; R] = std::array::from_fn(|i| &x[(r0 + i) * w.k + p * part..][..part]);
            for b in 0..blocks {
                let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                let mut out: Lanes<R> = [[0; crate::qgemm_layout::LANES]; R];
                for h in 0..2 {
                    let mut sums = [_mm256_setzero_si256(); R];
                    for (s, ws) in wb.chunks_exact(STEP).enumerate() {
                        let wv = half(ws, h);
                        for (sum, xr) in sums.iter_mut().zip(&xs) {
                            let g = _mm256_set1_epi32(group(xr, s) as i32);
                            *sum = _mm256_dpbusd_avx_epi32(*sum, g, wv);
                        }
                    }
                    for (o, sum) in out.iter_mut().zip(&sums) {
                        let v: [i32; 8] = bytemuck::cast(*sum);
                        o[h * 8..h * 8 + 8].copy_from_slice(&v);
                    }
                }
                for (i, o) in out.iter().enumerate() {
                    w.store(o, r0 + i, p, b, acc);
                }
            }
        }
    }
}

/// AVX2: `vpmaddubsw` multiplies unsigned by signed bytes and adds pairs into `i16`, which
/// saturates for `255 · 127 · 2`. So each input byte `x` is split into `x >> 1` (at most 127,
/// whose pair sums stay within `i16`) and `x & 1`; the first part's sums are doubled as they
/// widen. The second's pair sums are at most 254 in magnitude, so they gather in `i16` for up
/// to [`LOW_STEPS`] steps before being widened. The split is made once per call, as one word
/// of 4 bytes per group of inputs, so that the inner loop only broadcasts from memory.
pub(crate) mod avx2 {
    use std::arch::x86_64::{
        __m256i, _mm256_add_epi16, _mm256_add_epi32, _mm256_madd_epi16, _mm256_maddubs_epi16,
        _mm256_set1_epi16, _mm256_set1_epi32, _mm256_setzero_si256,
    };

    use super::half;
    use crate::qgemm_layout::{GROUP, LANES, Packed, STEP};

    /// Steps whose low-bit sums may gather in `i16`: `128 · 254 < 32 768`.
    const LOW_STEPS: usize = 128;
    /// Rows handled together, sharing each weight load.
    const ROWS: usize = 4;

    /// Each row's groups of inputs, `[row][part][step]` (zero padded), split into high seven
    /// bits and low bit: a byte-wise pass that the compiler vectorizes.
    fn split(w: &Packed, x: &[u8], rows: usize) -> (Vec<u32>, Vec<u32>) {
        let (part, steps) = (w.k / w.parts, w.seg / GROUP);
        let n = rows * w.parts * steps;
        let (mut hi, mut lo) = (vec![0u32; n], vec![0u32; n]);
        let hb: &mut [u8] = bytemuck::cast_slice_mut(&mut hi);
        let lb: &mut [u8] = bytemuck::cast_slice_mut(&mut lo);
        for (j, xs) in x.chunks_exact(part).enumerate() {
            let (h, l) = (&mut hb[j * w.seg..][..part], &mut lb[j * w.seg..][..part]);
            for ((h, l), &v) in h.iter_mut().zip(l.iter_mut()).zip(xs) {
                *h = v >> 1;
                *l = v & 1;
            }
        }
        (hi, lo)
    }

    #[target_feature(enable = "avx2")]
    pub(crate) fn gemm(w: &Packed, x: &[u8], rows: usize, acc: &mut [i32]) {
        let (hi, lo) = split(w, x, rows);
        let (steps, blocks) = (w.seg / GROUP, w.blocks());
        let stride = w.parts * steps;
        let mut r = 0;
        while r < rows {
            let n = if r + ROWS <= rows { ROWS } else { 1 };
            for p in 0..w.parts {
                for b in 0..blocks {
                    let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                    let at = |i: usize| (r + i) * stride + p * steps;
                    let mut out = [[0i32; LANES]; ROWS];
                    if n == ROWS {
                        let hs: [&[u32]; ROWS] = std::array::from_fn(|i| &hi[at(i)..][..steps]);
                        let ls: [&[u32]; ROWS] = std::array::from_fn(|i| &lo[at(i)..][..steps]);
                        for h in 0..2 {
                            let sums = block::<ROWS, 1>(wb, &hs, &ls, h);
                            for (o, s) in out.iter_mut().zip(&sums) {
                                let v: [i32; 8] = bytemuck::cast(s[0]);
                                o[h * 8..h * 8 + 8].copy_from_slice(&v);
                            }
                        }
                    } else {
                        let hs = [&hi[at(0)..][..steps]];
                        let ls = [&lo[at(0)..][..steps]];
                        let sums = block::<1, 2>(wb, &hs, &ls, 0);
                        out[0] = bytemuck::cast(sums[0]);
                    }
                    for (i, o) in out.iter().take(n).enumerate() {
                        w.store(o, r + i, p, b, acc);
                    }
                }
            }
            r += n;
        }
    }

    /// The sums of `R` rows for `H` halves of one block, from half `h0`.
    #[target_feature(enable = "avx2")]
    fn block<const R: usize, const H: usize>(
        wb: &[i8],
        hs: &[&[u32]; R],
        ls: &[&[u32]; R],
        h0: usize,
    ) -> [[__m256i; H]; R] {
        let (ones, twos) = (_mm256_set1_epi16(1), _mm256_set1_epi16(2));
        let mut sums = [[_mm256_setzero_si256(); H]; R];
        for (c, chunk) in wb.chunks(STEP * LOW_STEPS).enumerate() {
            let mut low = [[_mm256_setzero_si256(); H]; R];
            let first = c * LOW_STEPS;
            for (j, ws) in chunk.chunks_exact(STEP).enumerate() {
                let s = first + j;
                let wv: [__m256i; H] = std::array::from_fn(|k| half(ws, h0 + k));
                for i in 0..R {
                    let bh = _mm256_set1_epi32(hs[i][s] as i32);
                    let bl = _mm256_set1_epi32(ls[i][s] as i32);
                    for k in 0..H {
                        let ph = _mm256_madd_epi16(_mm256_maddubs_epi16(bh, wv[k]), twos);
                        sums[i][k] = _mm256_add_epi32(sums[i][k], ph);
                        low[i][k] = _mm256_add_epi16(low[i][k], _mm256_maddubs_epi16(bl, wv[k]));
                    }
                }
            }
            for i in 0..R {
                for k in 0..H {
                    sums[i][k] = _mm256_add_epi32(sums[i][k], _mm256_madd_epi16(low[i][k], ones));
                }
            }
        }
        sums
    }
}
