//! Training the Perception-Factored Policy on recorded episodes, on the CPU.
//!
//! The batch is split into fixed shards, one per worker thread, each running the forward and
//! backward pass of `pfp-net` on its shard (a loader thread reads and augments the coming
//! steps' shards meanwhile); the shard gradients are summed and one fused
//! AdamW step follows. The shard count is part of the configuration, so a run gives the same
//! weights on any machine. Validation holds out whole episodes. Checkpoints (weights,
//! optimizer moments, position in the epoch) are written atomically every few minutes and on
//! interruption; a run restarted on the same output folder continues from the last one.

pub mod augment;
mod batch;
mod checkpoint;
mod config;
mod error;
mod loader;
mod report;
mod stats;
mod trainer;
mod validate;
mod worker;

pub use config::{TrainConfig, TrainOnly};
pub use error::TrainError;
pub use report::{EpochReport, Progress, TrainReport};
pub use stats::normalizer_from;
pub use trainer::train;
