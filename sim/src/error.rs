use std::path::PathBuf;

/// Everything that can go wrong in the simulator crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file the simulator needs is missing (usually: the set-up has not been run).
    #[error("missing set-up file {path}: run scripts/setup.sh first ({what})")]
    MissingFile { path: PathBuf, what: &'static str },
    /// Reading or writing a file failed.
    #[error("cannot access {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The domain TOML could not be parsed or is inconsistent.
    #[error("invalid domain file {path}: {message}")]
    DomainFile { path: PathBuf, message: String },
    /// A domain name that the domain file does not define.
    #[error("unknown domain `{name}` (known: {known})")]
    UnknownDomain { name: String, known: String },
    /// MuJoCo rejected the model.
    #[error("MuJoCo could not load {path}: {message}")]
    Model { path: PathBuf, message: String },
    /// A name the benchmark needs is not in the model.
    #[error("the model has no {kind} named `{name}`")]
    MissingName { kind: &'static str, name: String },
    /// The offscreen renderer failed.
    #[error("rendering failed: {0}")]
    Render(String),
    /// A requested image is larger than the model's offscreen buffer.
    #[error("image size {size} px exceeds the offscreen buffer ({max} px)")]
    ImageTooLarge { size: u32, max: u32 },
    /// A mesh file could not be decimated.
    #[error("mesh {path}: {message}")]
    Mesh { path: PathBuf, message: String },
}
