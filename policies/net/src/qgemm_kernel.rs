//! Which integer kernel runs the int8 products: every SIMD path this build has, the CPU
//! features each needs, and the choice at run time.

use std::fmt;
use std::str::FromStr;

/// One implementation of the `u8 × i8 → i32` products. All give bit-identical sums (integer
/// arithmetic is exact); they differ only in speed and in the CPUs that can run them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Int8Kernel {
    /// A plain loop: every CPU, and the reference the others are tested against.
    Portable,
    /// x86 AVX2: `vpmaddubsw` on the activations split into their high seven bits and their
    /// lowest bit (so no pair sum saturates), widened by `vpmaddwd`.
    Avx2,
    /// x86 AVX-VNNI (the 256-bit VEX `vpdpbusd` of Intel Core from the 12th generation).
    AvxVnni,
    /// x86 AVX-512 F/BW/VNNI (the 512-bit `vpdpbusd` of Xeon and AMD Zen 4).
    Avx512Vnni,
    /// aarch64 NEON with the dot-product extension (`sdot`: Apple M, Raspberry Pi 5,
    /// Graviton), on activations shifted to signed bytes.
    NeonDot,
}

impl Int8Kernel {
    /// Every kernel, fastest first where a CPU has several.
    pub const ALL: [Self; 5] = [
        Self::Avx512Vnni,
        Self::AvxVnni,
        Self::Avx2,
        Self::NeonDot,
        Self::Portable,
    ];

    /// The name used by `--engine native-NAME`, `PFP_INT8_KERNEL` and the bench.
    pub fn name(self) -> &'static str {
        match self {
            Self::Portable => "portable",
            Self::Avx2 => "avx2",
            Self::AvxVnni => "avx-vnni",
            Self::Avx512Vnni => "avx512-vnni",
            Self::NeonDot => "neon-dot",
        }
    }

    /// The CPU features the kernel needs, as the operating system names them.
    pub fn needs(self) -> &'static str {
        match self {
            Self::Portable => "nothing",
            Self::Avx2 => "avx2",
            Self::AvxVnni => "avx2, avx_vnni",
            Self::Avx512Vnni => "avx512f, avx512bw, avx512_vnni",
            Self::NeonDot => "asimd, asimddp",
        }
    }

    /// Whether this build has the kernel and this CPU can run it.
    pub fn supported(self) -> bool {
        match self {
            Self::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Self::AvxVnni => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("avxvnni")
            }
            #[cfg(target_arch = "x86_64")]
            Self::Avx512Vnni => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512vnni")
            }
            #[cfg(target_arch = "aarch64")]
            Self::NeonDot => std::arch::is_aarch64_feature_detected!("dotprod"),
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }
}

impl fmt::Display for Int8Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A kernel name that is not one of [`Int8Kernel::ALL`].
#[derive(Debug, Clone, thiserror::Error)]
#[error("unknown int8 kernel `{0}`: give portable, avx2, avx-vnni, avx512-vnni or neon-dot")]
pub struct UnknownKernel(pub String);

impl FromStr for Int8Kernel {
    type Err = UnknownKernel;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownKernel(s.to_owned()))
    }
}

/// The SIMD features of this CPU that the kernels care about, for logs and the bench.
pub fn cpu_features() -> String {
    let mut have: Vec<&str> = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! probe {
            ($($f:tt),*) => {$(
                if std::arch::is_x86_feature_detected!($f) {
                    have.push($f);
                }
            )*};
        }
        probe!(
            "sse4.2",
            "avx",
            "fma",
            "avx2",
            "avxvnni",
            "avx512f",
            "avx512bw",
            "avx512vnni"
        );
    }
    #[cfg(target_arch = "aarch64")]
    {
        macro_rules! probe {
            ($($f:tt),*) => {$(
                if std::arch::is_aarch64_feature_detected!($f) {
                    have.push($f);
                }
            )*};
        }
        probe!("neon", "dotprod", "i8mm");
    }
    format!("{}: {}", std::env::consts::ARCH, have.join(" "))
}
