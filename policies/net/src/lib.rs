//! The Perception-Factored Policy network of the seed and the study's two baselines (visual
//! bypass, direct image-to-action concat), written out for these architectures: parameter
//! layouts ([`spec`]), batched forward and backward passes over `gemm` kernels, the seed's
//! loss, a fused AdamW, the safetensors model file, and the native int8 inference engine
//! ([`QuantNet`]: 8-bit weights kept 8-bit, integer products on AVX-512 VNNI, AVX-VNNI,
//! AVX2, NEON dot-product or a portable loop, chosen at run time: [`Int8Kernel`]).
//!
//! The controller's input is built in exactly one place (`controller_input` in
//! [`forward`]); for the PFP it is the predicted scene state and the proprioception, and no
//! image feature reaches it.

pub mod adamw;
pub mod backward;
pub mod conv;
mod error;
pub mod forward;
mod int8;
pub mod loss;
pub mod matmul;
mod model;
pub mod norm;
mod params;
pub mod patches;
mod policy;
mod qgemm;
#[cfg(target_arch = "aarch64")]
mod qgemm_arm;
mod qgemm_kernel;
mod qgemm_layout;
#[cfg(target_arch = "x86_64")]
mod qgemm_x86;
pub mod spec;

pub use adamw::AdamW;
pub use conv::ImageAug;
pub use error::NetError;
pub use forward::{Activations, IMAGE_BYTES, Inputs, decode, forward, sigmoid};
pub use int8::{QuantError, QuantLayer, QuantNet};
pub use model::{FORMAT, Model};
pub use norm::{ColumnStats, Normalizer};
pub use params::Params;
pub use policy::{InferenceError, NetPolicy, action_from_output};
pub use qgemm::{Int8Kernel, UnknownKernel, cpu_features};
pub use spec::{Arch, PARAM_COUNT};
