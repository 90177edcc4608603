use std::path::{Path, PathBuf};

use crate::SimError;

/// Where the simulator finds its files: the project's `assets/` folder (scene and domains) and
/// the set-up's third-party model (official SO-101 MJCF with decimated meshes).
#[derive(Debug, Clone)]
pub struct SimPaths {
    /// The benchmark scene, `assets/scene.xml`.
    pub scene: PathBuf,
    /// The domain definitions, `assets/domains.toml`.
    pub domains: PathBuf,
}

impl SimPaths {
    /// Paths under a repository root.
    pub fn under(root: &Path) -> Self {
        Self {
            scene: root.join("assets/scene.xml"),
            domains: root.join("assets/domains.toml"),
        }
    }

    /// Checks that the scene, the official robot file and its decimated meshes exist, so that a
    /// missing set-up is reported as such instead of as a MuJoCo parse error.
    pub fn check(&self) -> Result<(), SimError> {
        let missing = |path: PathBuf, what| Err(SimError::MissingFile { path, what });
        if !self.scene.is_file() {
            return missing(self.scene.clone(), "the benchmark scene");
        }
        if !self.domains.is_file() {
            return missing(self.domains.clone(), "the domain definitions");
        }
        let root = self
            .scene
            .parent()
            .and_then(Path::parent)
            .unwrap_or(Path::new("."));
        let so101 = root.join("third_party/so101");
        let robot = so101.join("so101_new_calib.xml");
        if !robot.is_file() {
            return missing(robot, "the official SO-101 model");
        }
        let done = so101.join("meshes/.done");
        if !done.is_file() {
            return missing(done, "the decimated SO-101 meshes");
        }
        Ok(())
    }
}
