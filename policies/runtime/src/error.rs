//! The error type of this crate.

use std::path::PathBuf;

/// Errors of loading and running a model through ONNX Runtime.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RuntimeError {
    /// The ONNX Runtime shared library could not be loaded or its environment created.
    #[error("cannot load ONNX Runtime from {}: {reason}", path.display())]
    Library { path: PathBuf, reason: String },
    /// The model file does not exist.
    #[error("model file {} does not exist", path.display())]
    ModelMissing { path: PathBuf },
    /// ONNX Runtime rejected the file (not ONNX, damaged, or an unsupported graph).
    #[error("cannot load model {}: {reason}", path.display())]
    ModelInvalid { path: PathBuf, reason: String },
    /// A session option could not be set.
    #[error("cannot configure the session for {}: {reason}", path.display())]
    Session { path: PathBuf, reason: String },
    /// The model loads but its inputs or outputs are not the policy's.
    #[error("model {} has the wrong interface: {reason}", path.display())]
    Interface { path: PathBuf, reason: String },
    /// The observation's image is not `96 × 96 × 3` bytes.
    #[error("observation image has {found} bytes, expected {expected}")]
    ImageSize { found: usize, expected: usize },
    /// The batch's proprioception does not match its images.
    #[error("proprioception has {found} values, expected {expected}")]
    ProprioSize { found: usize, expected: usize },
    /// A batch of more than one sample for a model whose batch dimension is fixed at 1.
    #[error("model {} takes one sample per call, got {found}", path.display())]
    BatchSize { path: PathBuf, found: usize },
    /// ONNX Runtime failed while running the graph, or returned unexpected outputs.
    #[error("inference failed: {0}")]
    Run(String),
}
