//! The Perception-Factored Policy network of the seed, written out for this fixed
//! architecture: parameter layout ([`spec`]), batched forward and backward passes over
//! `gemm` kernels, the seed's loss, a fused AdamW, and the safetensors model file.
//!
//! The controller's input is built in exactly one place ([`forward::forward`]) from the
//! predicted scene state and the proprioception; no image feature reaches it.

pub mod adamw;
pub mod backward;
pub mod conv;
mod error;
pub mod forward;
pub mod loss;
mod matmul;
mod model;
pub mod norm;
mod params;
mod policy;
pub mod spec;

pub use adamw::AdamW;
pub use conv::ImageAug;
pub use error::NetError;
pub use forward::{Activations, IMAGE_BYTES, Inputs, decode, forward, sigmoid};
pub use model::{FORMAT, Model};
pub use norm::{ColumnStats, Normalizer};
pub use params::Params;
pub use policy::{InferenceError, NetPolicy, action_from_output};
pub use spec::PARAM_COUNT;
