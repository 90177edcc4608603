use std::path::PathBuf;

/// What can be wrong with an ACT checkpoint folder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ActError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Json { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Safetensors { path: PathBuf, message: String },
    #[error("{path} is a `{found}` policy, not ACT")]
    NotAct { path: PathBuf, found: String },
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
    #[error("{path} lacks the tensor `{name}`")]
    MissingTensor { path: PathBuf, name: String },
    #[error("{path}: `{name}` has shape {found:?}, the configuration implies {expected:?}")]
    Shape {
        path: PathBuf,
        name: String,
        found: Vec<usize>,
        expected: Vec<usize>,
    },
    #[error("ACT inference failed: {0}")]
    Engine(String),
    #[error("{0}")]
    Setting(String),
    #[error("{path}: no `{stat}` statistics for `{feature}`, which is normalised with {mode}")]
    MissingStats {
        path: PathBuf,
        feature: String,
        stat: String,
        mode: String,
    },
}

pub(crate) fn invalid(path: &std::path::Path, what: impl Into<String>) -> ActError {
    ActError::Invalid {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

pub(crate) fn read(path: &std::path::Path) -> Result<Vec<u8>, ActError> {
    std::fs::read(path).map_err(|source| ActError::Io {
        path: path.to_path_buf(),
        source,
    })
}

pub(crate) fn json(path: &std::path::Path) -> Result<serde_json::Value, ActError> {
    serde_json::from_slice(&read(path)?).map_err(|e| ActError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
