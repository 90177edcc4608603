use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not a PFP episode file: {reason}")]
    Format { path: PathBuf, reason: String },
    #[error("{path} holds no episodes (expected episode_NNNNNN.pfpep files)")]
    Empty { path: PathBuf },
    #[error("episode step has a {found}-byte image, expected {expected}")]
    ImageSize { found: usize, expected: usize },
    #[error("an episode of {steps} steps has {goals} goals or targets (one per step, or none)")]
    GoalCount { steps: usize, goals: usize },
}

impl DatasetError {
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
