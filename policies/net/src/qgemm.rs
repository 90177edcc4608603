//! The integer kernel of the int8 path: `u8` activation rows times `i8` weight rows, summed
//! exactly in `i32`.
//!
//! Weights are packed once into the layout of the x86 VNNI dot-product instruction
//! (`vpdpbusd`): blocks of 16 outputs, and for each group of 4 inputs the 16 outputs' 4
//! weights side by side (64 bytes). A step then multiplies 4 input bytes, broadcast, with 16
//! outputs' weights at once, and no horizontal sum is ever needed. Every SIMD path reads this
//! one layout (`qgemm_layout.rs`; [`Int8Kernel`] lists the paths: the x86 ones are in
//! `qgemm_x86.rs`, the aarch64 one in `qgemm_arm.rs`), and a portable loop over it is the
//! reference. Integer sums are exact, so all of them give the same result.

use std::sync::OnceLock;

pub(crate) use crate::qgemm_layout::Packed;

pub use crate::qgemm_kernel::{Int8Kernel, UnknownKernel, cpu_features};

impl Int8Kernel {
    /// Whether this CPU can run the kernel and the kernel's sums on a fixed product with
    /// extreme values equal the portable loop's (checked once per process). A SIMD path that
    /// has never met this CPU model is thus never used if it is wrong on it.
    pub fn usable(self) -> bool {
        static CHECKED: OnceLock<Vec<(Int8Kernel, bool)>> = OnceLock::new();
        let checked = CHECKED.get_or_init(|| {
            Self::ALL
                .into_iter()
                .map(|k| {
                    let ok = k.supported() && agrees_with_portable(k);
                    if k.supported() && !ok {
                        tracing::warn!(
                            "the {k} int8 kernel disagrees with the portable loop on this CPU; \
                             it is not used"
                        );
                    }
                    (k, ok)
                })
                .collect()
        });
        checked.iter().any(|&(k, ok)| k == self && ok)
    }

    /// The kernels this CPU can run ([`Self::usable`]), fastest first.
    pub fn available() -> Vec<Self> {
        Self::ALL.into_iter().filter(|k| k.usable()).collect()
    }

    /// The fastest kernel this CPU can run, unless `PFP_INT8_KERNEL` names another usable
    /// one (an unknown or unusable name is ignored with a warning).
    pub fn detect() -> Self {
        let best = Self::available().first().copied().unwrap_or(Self::Portable);
        match std::env::var("PFP_INT8_KERNEL") {
            Ok(name) if !name.is_empty() => match name.parse::<Self>() {
                Ok(k) if k.usable() => k,
                Ok(k) => {
                    tracing::warn!(
                        "PFP_INT8_KERNEL={name}: this CPU cannot run it (it needs {}); using {best}",
                        k.needs()
                    );
                    best
                }
                Err(e) => {
                    tracing::warn!("PFP_INT8_KERNEL: {e}; using {best}");
                    best
                }
            },
            _ => best,
        }
    }
}

/// `kernel`'s sums against the portable loop's on a product with the extremes of both ranges,
/// several blocks, a part longer than the AVX2 path's low-bit chunk and a ragged tail.
fn agrees_with_portable(kernel: Int8Kernel) -> bool {
    let (rows, k, n_out) = (5, 1030, 19);
    let x: Vec<u8> = (0..rows * k)
        .map(|i| {
            if i % 3 == 0 {
                255
            } else {
                (i * 7919 % 256) as u8
            }
        })
        .collect();
    let w: Vec<i8> = (0..n_out * k)
        .map(|i| match i % 5 {
            0 => 127,
            1 => -128,
            _ => (i as i64 * 104_729 % 255 - 127) as i8,
        })
        .collect();
    let packed = Packed::new(&w, n_out, k, 1);
    let mut want = vec![0; rows * n_out];
    packed.gemm_portable(&x, rows, &mut want);
    let mut got = vec![0; want.len()];
    packed.gemm_on(kernel, &x, rows, &mut got);
    got == want
}

impl Packed {
    /// `acc[(r · parts + j) · n_out + o] = Σ_{i ∈ part j} x[r · k + i] · w[o · k + i]` for
    /// the `rows × k` activations `x`, by `kernel` (the portable loop if this CPU cannot run
    /// it).
    ///
    /// # Panics
    /// If `x` or `acc` do not have the sizes `rows` gives.
    pub fn gemm(&self, kernel: Int8Kernel, x: &[u8], rows: usize, acc: &mut [i32]) {
        assert_eq!(x.len(), rows * self.k, "activation size");
        assert_eq!(
            acc.len(),
            rows * self.n_out * self.parts,
            "accumulator size"
        );
        if !kernel.usable() {
            self.gemm_portable(x, rows, acc);
            return;
        }
        self.gemm_on(kernel, x, rows, acc);
    }

    /// [`Self::gemm`] on `kernel`, which this CPU must support (else the portable loop).
    fn gemm_on(&self, kernel: Int8Kernel, x: &[u8], rows: usize, acc: &mut [i32]) {
        if !kernel.supported() {
            self.gemm_portable(x, rows, acc);
            return;
        }
        match kernel {
            #[cfg(target_arch = "x86_64")]
            Int8Kernel::Avx512Vnni => {
                #[allow(unsafe_code)]
                // SAFETY: the kernel needs only AVX-512 F/BW/VNNI, which `supported` found.
                unsafe {
                    crate::qgemm_x86::vnni512::gemm(self, x, rows, acc)
                }
            }
            #[cfg(target_arch = "x86_64")]
            Int8Kernel::AvxVnni => {
                #[allow(unsafe_code)]
                // SAFETY: the kernel needs only AVX2 and AVX-VNNI, which `supported` found.
                unsafe {
                    crate::qgemm_x86::vnni256::gemm(self, x, rows, acc)
                }
            }
            #[cfg(target_arch = "x86_64")]
            Int8Kernel::Avx2 => {
                #[allow(unsafe_code)]
                // SAFETY: the kernel needs only AVX2, which `supported` found.
                unsafe {
                    crate::qgemm_x86::avx2::gemm(self, x, rows, acc)
                }
            }
            #[cfg(target_arch = "aarch64")]
            Int8Kernel::NeonDot => {
                #[allow(unsafe_code)]
                // SAFETY: the kernel needs only NEON and the dot-product extension, which
                // `supported` found.
                unsafe {
                    crate::qgemm_arm::gemm(self, x, rows, acc)
                }
            }
            _ => self.gemm_portable(x, rows, acc),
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

    /// Inputs, weights, rows, `k`, outputs and parts.
    type Case = (Vec<u8>, Vec<i8>, usize, usize, usize, usize);

    /// Inputs and weights of every size class, with the extremes that would saturate a
    /// 16-bit pair sum (`255 · 127 · 2`) or overflow a careless shift.
    fn cases() -> Vec<Case> {
        let mut out = Vec::new();
        // Sizes that are and are not multiples of the block and group widths, and parts
        // longer than the AVX2 path's 128-step low-bit chunk.
        for (rows, k, n_out, parts) in [
            (5, 576, 64, 1),
            (3, 192, 32, 3),
            (6, 30, 21, 2),
            (1, 7, 3, 1),
            (9, 1030, 17, 1),
            (2, 4096, 40, 1),
        ] {
            let x: Vec<u8> = (0..rows * k).map(|i| (i * 7919 % 256) as u8).collect();
            let mut w: Vec<i8> = (0..n_out * k)
                .map(|i| (i as i64 * 104_729 % 255 - 127) as i8)
                .collect();
            w[0] = -128;
            out.push((x, w, rows, k, n_out, parts));
        }
        for (xv, wv) in [(255u8, 127i8), (255, -128), (255, -127), (1, -128)] {
            let (rows, k, n_out) = (5, 1031, 19);
            out.push((vec![xv; rows * k], vec![wv; n_out * k], rows, k, n_out, 1));
        }
        out
    }

    #[test]
    fn every_kernel_this_cpu_runs_matches_a_naive_loop_bit_for_bit() {
        let kernels = Int8Kernel::available();
        assert!(kernels.contains(&Int8Kernel::Portable));
        println!("kernels checked on {}: {kernels:?}", cpu_features());
        for (x, w, rows, k, n_out, parts) in cases() {
            let packed = Packed::new(&w, n_out, k, parts);
            let want = naive(&x, rows, k, &w, n_out, parts);
            let mut acc = vec![0; want.len()];
            packed.gemm_portable(&x, rows, &mut acc);
            assert_eq!(acc, want, "portable {rows}×{k}·{n_out} in {parts}");
            for &kernel in &kernels {
                let mut acc = vec![7; want.len()];
                packed.gemm(kernel, &x, rows, &mut acc);
                assert_eq!(acc, want, "{kernel} {rows}×{k}·{n_out} in {parts}");
            }
        }
    }

    #[test]
    fn a_kernel_this_cpu_lacks_falls_back_to_the_portable_loop() {
        let (x, w, rows, k, n_out, parts) = cases().remove(0);
        let packed = Packed::new(&w, n_out, k, parts);
        let want = naive(&x, rows, k, &w, n_out, parts);
        for kernel in Int8Kernel::ALL {
            let mut acc = vec![0; want.len()];
            packed.gemm(kernel, &x, rows, &mut acc);
            assert_eq!(acc, want, "{kernel}");
        }
    }

    #[test]
    fn kernel_names_parse_back() {
        for kernel in Int8Kernel::ALL {
            assert_eq!(kernel.name().parse::<Int8Kernel>().ok(), Some(kernel));
        }
        assert!("avx3".parse::<Int8Kernel>().is_err());
        assert!(cpu_features().starts_with(std::env::consts::ARCH));
    }
}
