//! ACT (Action Chunking with Transformers) as LeRobot saves it.
//!
//! A LeRobot 0.4 checkpoint folder (`save_pretrained`) holds:
//!
//! ```text
//! config.json                       "type": "act", features, sizes, normalization_mapping
//! model.safetensors                 the weights, `model.` + the module path
//! policy_preprocessor.json          steps; the `normalizer_processor` step names its state file
//! policy_preprocessor_step_N_normalizer_processor.safetensors     `<feature>.<stat>` tensors
//! policy_postprocessor.json         the `unnormalizer_processor` step for the action
//! policy_postprocessor_step_N_unnormalizer_processor.safetensors
//! ```
//!
//! [`Checkpoint::open`] reads all of it and checks it before anything runs: the policy type,
//! the features, the statistics every normalised feature needs, and that the weights the
//! inference path uses are there with the shapes the configuration implies. Every problem is
//! an [`ActError`] naming the file and what is wrong. [`ActNet`] then runs the inference
//! pass: one observation to an action chunk.

mod checkpoint;
mod config;
mod error;
pub mod fixture;
mod forward;
mod ordered;
mod schedule;
mod stats;
mod timeline;

pub use checkpoint::{Checkpoint, expected_weights};

/// The file this project writes beside a checkpoint it trained (and into a data set's `meta/`
/// it recorded): the units of the arm joints and the gripper, as JSON
/// (`{"arm": "degrees", "gripper": "percent"}`), which LeRobot's own files do not say.
pub const UNITS_FILE: &str = "pfp_units.json";
pub use config::{ActConfig, Feature, FeatureKind, NormMode};
pub use error::ActError;
pub use forward::{ActInput, ActNet, ChunkModel, sine_2d};
pub use schedule::{ActRunner, Ensembled, TemporalEnsembler};
pub use stats::{FeatureStats, Normalizer};
pub use timeline::{Blend, ChunkTimeline};
