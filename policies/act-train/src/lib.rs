//! Training ACT (Action Chunking with Transformers) in Rust, on the CPU.
//!
//! The passes are written by hand over the `gemm` crate's kernels, like the PFP trainer's,
//! and recorded on a small reverse-mode [`Tape`]: convolutions over patch matrices, frozen
//! batch norm as a fixed affine, max pooling with indices, linear layers, layer norm,
//! multi-head attention with dropout, and the CVAE's latent and KL term. The training graph
//! follows LeRobot's `ACT` module, so the trained weights are a LeRobot checkpoint folder
//! that `pfp_act` (and LeRobot) load unchanged.

pub mod alloc;
mod batch;
mod config;
pub mod data;
mod error;
pub mod folder;
pub mod model;
#[cfg(test)]
mod model_tests;
pub mod ops;
pub mod params;
pub mod spec;
mod state;
mod tape;
mod train;

pub use config::ActTrainConfig;
pub use data::{ActData, StateLayout};
pub use error::ActTrainError;
pub use model::{Batch, Graph, Outputs, calibrate_batch_norms};
pub use params::{AdamW, ParamSet};
pub use spec::{ActSpec, init};
pub use state::{Point, RunFile, StateFile};
pub use tape::{Id, Tape};
pub use train::{ActProgress, ActTrainReport, Start, train};
