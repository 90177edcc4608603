use std::path::PathBuf;

/// Errors of loading and saving model files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NetError {
    #[error("cannot read model file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write model file {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not a PFP model file: {reason}")]
    Format { path: PathBuf, reason: String },
    #[error("model file {path}: tensor `{name}` has shape {found:?}, expected {expected:?}")]
    Shape {
        path: PathBuf,
        name: String,
        found: Vec<usize>,
        expected: Vec<usize>,
    },
    #[error("model file {path} holds non-finite values in `{name}`")]
    NonFinite { path: PathBuf, name: String },
}
