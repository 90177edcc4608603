use std::path::PathBuf;

/// What can go wrong training ACT.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ActTrainError {
    #[error(transparent)]
    Dataset(#[from] pfp_dataset::DatasetError),
    #[error(transparent)]
    Checkpoint(#[from] pfp_act::ActError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
    #[error("the data set has no samples")]
    Empty,
    #[error("{0}")]
    Config(String),
    #[error("the loss is not finite at step {step}: lower --lr")]
    Diverged { step: usize },
}

pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ActTrainError + '_ {
    move |source| ActTrainError::Io {
        path: path.to_path_buf(),
        source,
    }
}
