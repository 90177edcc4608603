//! Where the binary finds the repository's assets and the set-up's third-party files.

use std::path::PathBuf;

/// The repository root: `PFP_ROOT` if set, else the folder this binary was built from.
pub fn repo_root() -> PathBuf {
    std::env::var_os("PFP_ROOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")))
}
