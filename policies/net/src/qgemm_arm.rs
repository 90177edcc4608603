//! The aarch64 path of [`crate::qgemm`]: NEON with the dot-product extension. `sdot` multiplies
//! signed bytes by signed bytes, so each input byte `x` enters as `x − 128` (its top bit
//! flipped) and `128 · Σ w`, kept per output in [`Packed::sums`], is added back: the sum is
//! exact. The instruction is written as inline assembly, as Rust's intrinsic for it is not
//! stable yet.

use std::arch::aarch64::{int8x16_t, int32x4_t, vaddq_s32, vdupq_n_s32, vreinterpretq_s8_s32};

use crate::qgemm_layout::{GROUP, LANES, Packed, STEP, group};

/// Rows handled together, sharing each weight load.
const ROWS: usize = 4;

/// `acc + Σ a·b` over each 4-byte group (`sdot`).
#[inline(always)]
fn sdot(mut acc: int32x4_t, a: int8x16_t, b: int8x16_t) -> int32x4_t {
    #[allow(unsafe_code)]
    // SAFETY: callers run with the dot-product extension enabled; the instruction touches
    // only its three registers.
    unsafe {
        std::arch::asm!(
            "sdot {acc:v}.4s, {a:v}.16b, {b:v}.16b",
            acc = inout(vreg) acc,
            a = in(vreg) a,
            b = in(vreg) b,
            options(pure, nomem, nostack),
        );
    }
    acc
}

/// Quarter `q` (outputs `4q .. 4q + 4`) of a 64-byte step.
#[inline(always)]
fn quarter(step: &[i8], q: usize) -> int8x16_t {
    bytemuck::pod_read_unaligned(bytemuck::cast_slice::<i8, u8>(&step[q * 16..q * 16 + 16]))
}

#[target_feature(enable = "neon,dotprod")]
pub(crate) fn gemm(w: &Packed, x: &[u8], rows: usize, acc: &mut [i32]) {
    let mut r = 0;
    while r + ROWS <= rows {
        rows_together::<ROWS>(w, x, r, acc);
        r += ROWS;
    }
    while r < rows {
        rows_together::<1>(w, x, r, acc);
        r += 1;
    }
}

#[target_feature(enable = "neon,dotprod")]
fn rows_together<const R: usize>(w: &Packed, x: &[u8], r0: usize, acc: &mut [i32]) {
    let (part, steps, blocks) = (w.k / w.parts, w.seg / GROUP, w.blocks());
    for p in 0..w.parts {
        let xs: [&[u8]; R] = std::array::from_fn(|i| &x[(r0 + i) * w.k + p * part..][..part]);
        for b in 0..blocks {
            let wb = &w.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
            let sums: &[i32] = &w.sums[(p * blocks + b) * LANES..][..LANES];
            let mut out = [[0i32; LANES]; R];
            for q in 0..LANES / 4 {
                let mut dots = [vdupq_n_s32(0); R];
                for (s, ws) in wb.chunks_exact(STEP).enumerate() {
                    let wv = quarter(ws, q);
                    for (dot, xr) in dots.iter_mut().zip(&xs) {
                        // `x ^ 0x80` as a signed byte is `x − 128`. Padding inputs are 0
                        // (−128) against zero weights, so they add nothing.
                        let g = (group(xr, s) ^ 0x8080_8080) as i32;
                        *dot = sdot(*dot, vreinterpretq_s8_s32(vdupq_n_s32(g)), wv);
                    }
                }
                let back: [i32; 4] = std::array::from_fn(|l| 128 * sums[q * 4 + l]);
                let back: int32x4_t = bytemuck::cast(back);
                for (o, dot) in out.iter_mut().zip(&dots) {
                    let v: [i32; 4] = bytemuck::cast(vaddq_s32(*dot, back));
                    o[q * 4..q * 4 + 4].copy_from_slice(&v);
                }
            }
            for (i, o) in out.iter().enumerate() {
                w.store(o, r0 + i, p, b, acc);
            }
        }
    }
}
