//! The process-wide ONNX Runtime environment, created once from the shared library.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use ort::environment::Environment;

use crate::error::RuntimeError;

/// The ONNX Runtime library the Python wheel ships, relative to the repository root.
pub const LIBRARY_RELATIVE: &str = "third_party/onnxruntime/lib/libonnxruntime.so.1.31.1";

/// Where the set-up puts the ONNX Runtime shared library under `repo_root`.
pub fn default_library(repo_root: &Path) -> PathBuf {
    repo_root.join(LIBRARY_RELATIVE)
}

/// The loaded library's path and its environment, kept for the life of the process: ONNX
/// Runtime allows one environment, and the library cannot be swapped. A failed load stores
/// nothing, so a later call with a correct path still succeeds.
static ENVIRONMENT: Mutex<Option<(PathBuf, Environment)>> = Mutex::new(None);

/// The environment, loading `library` on the first successful call. Later calls reuse it
/// whatever their path (a differing path is logged).
pub(crate) fn environment(library: &Path) -> Result<Environment, RuntimeError> {
    let mut slot = ENVIRONMENT.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((loaded, env)) = slot.as_ref() {
        if loaded != library {
            tracing::warn!(
                requested = %library.display(),
                loaded = %loaded.display(),
                "ONNX Runtime is already loaded from another path; using that one"
            );
        }
        return Ok(env.clone());
    }
    let fail = |reason: String| RuntimeError::Library {
        path: library.to_path_buf(),
        reason,
    };
    if !library.is_file() {
        return Err(fail("the file does not exist".into()));
    }
    let env = ort::init_from(library)
        .map_err(|e| fail(e.to_string()))?
        .with_name("pfp-runtime")
        .with_telemetry(false)
        .build()
        .map_err(|e| fail(e.to_string()))?;
    tracing::info!(library = %library.display(), "loaded ONNX Runtime");
    *slot = Some((library.to_path_buf(), env.clone()));
    Ok(env)
}
