use std::path::PathBuf;

/// Everything that can go wrong while writing or resuming a LeRobot data set.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LeRobotError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: parquet: {source}")]
    Parquet {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
    #[error("arrow: {0}")]
    Arrow(#[from] arrow_schema::ArrowError),
    #[error("{path}: {message}")]
    Json { path: PathBuf, message: String },
    #[error("invalid data set spec: {0}")]
    Spec(String),
    #[error(
        "{path} holds a data set with other settings ({what}); record into a new folder \
         or resume with the same settings"
    )]
    Mismatch { path: PathBuf, what: String },
    #[error("{path} is not a LeRobot v3.0 data set written by this recorder: {why}")]
    NotADataset { path: PathBuf, why: String },
    #[error("frame {index}: {what}")]
    Frame { index: usize, what: String },
    #[error(
        "ffmpeg could not be started ({source}); install it (Debian: `apt-get install ffmpeg`)"
    )]
    FfmpegMissing {
        #[source]
        source: std::io::Error,
    },
    #[error("ffmpeg failed on {path}: {message}")]
    Ffmpeg { path: PathBuf, message: String },
    #[error("{path}: the video holds {video} frames but the episode has {rows} rows")]
    FrameCount {
        path: PathBuf,
        video: u64,
        rows: u64,
    },
    #[error("the episode has no frames")]
    EmptyEpisode,
}

pub type Result<T, E = LeRobotError> = std::result::Result<T, E>;

impl LeRobotError {
    pub(crate) fn not_a_dataset(path: &std::path::Path, why: impl Into<String>) -> Self {
        Self::NotADataset {
            path: path.to_path_buf(),
            why: why.into(),
        }
    }
}

/// Attaches a path to an I/O error.
pub(crate) trait IoContext<T> {
    fn at(self, path: &std::path::Path) -> Result<T>;
}

impl<T> IoContext<T> for std::io::Result<T> {
    fn at(self, path: &std::path::Path) -> Result<T> {
        self.map_err(|source| LeRobotError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}
