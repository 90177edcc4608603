//! Shared helpers of the simulator's integration tests.

use std::path::Path;

use pfp_sim::{Env, SimPaths};

/// A fresh environment on the repository's assets and set-up.
pub fn env() -> Env {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    Env::new(&SimPaths::under(&root)).expect("run scripts/setup.sh before the tests")
}
