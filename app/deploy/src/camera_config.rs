//! The camera pose file the calibration tool writes and the hardware source reads
//! (`--camera-pose FILE`), and the known points the tool asks for.

use std::path::Path;

use anyhow::Context as _;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::PinholeCamera;
use super::camera_pose::{CameraFit, PointPair};

/// A calibrated camera on disk (TOML).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPoseFile {
    /// Image size of the calibration (the model holds for any size of the same aspect ratio).
    pub width: u32,
    pub height: u32,
    /// Camera position in the world (robot base frame, table top at z = 0), metres.
    pub position_m: [f64; 3],
    /// `world_from_camera` rotation as a unit quaternion `[w, x, y, z]`; camera axes: x right,
    /// y up, looking along −z.
    pub rotation_wxyz: [f64; 4],
    /// Vertical field of view, degrees.
    pub fovy_deg: f64,
    /// Reprojection error of the calibration, pixels (root mean square).
    pub rms_px: f64,
    /// The points the calibration used.
    #[serde(default)]
    pub points: Vec<PointPair>,
}

impl CameraPoseFile {
    pub fn from_fit(fit: &CameraFit, width: u32, height: u32, points: &[PointPair]) -> Self {
        let iso = fit.camera.world_from_camera;
        let q = iso.rotation.into_inner();
        Self {
            width,
            height,
            position_m: iso.translation.vector.into(),
            rotation_wxyz: [q.w, q.i, q.j, q.k],
            fovy_deg: fit.camera.fovy_rad.to_degrees(),
            rms_px: fit.rms_px,
            points: points.to_vec(),
        }
    }

    pub fn camera(&self) -> PinholeCamera {
        let [w, x, y, z] = self.rotation_wxyz;
        let rotation = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        PinholeCamera {
            world_from_camera: Isometry3::from_parts(Translation3::from(self.position_m), rotation),
            fovy_rad: self.fovy_deg.to_radians(),
        }
    }

    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the camera pose {}", path.display()))?;
        let file: Self = toml::from_str(&text)
            .with_context(|| format!("{} is not a camera pose file", path.display()))?;
        anyhow::ensure!(
            file.fovy_deg > 1.0 && file.fovy_deg < 179.0 && file.width > 0 && file.height > 0,
            "{}: the field of view or the image size is out of range",
            path.display()
        );
        Ok(file)
    }

    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let text = format!(
            "# PFP Studio camera pose (written by the calibration tool)\n{}",
            toml::to_string_pretty(self)?
        );
        crate::files::write_whole(path, text)
    }
}

/// A point of the calibration target with a known world position.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KnownPoint {
    pub name: String,
    pub world: [f64; 3],
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct KnownPoints {
    point: Vec<KnownPoint>,
}

/// The known points of a target file (`assets/calibration_points.toml`).
pub fn load_known_points(path: &Path) -> anyhow::Result<Vec<KnownPoint>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the calibration points {}", path.display()))?;
    let points: KnownPoints =
        toml::from_str(&text).with_context(|| format!("{}: bad point list", path.display()))?;
    Ok(points.point)
}

/// Point pairs (world and pixel) to solve from, as `pfp camera-calibrate` reads them.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairsFile {
    pub width: u32,
    pub height: u32,
    pub pair: Vec<PointPair>,
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_saved_pose_loads_as_the_same_camera() {
        let camera = PinholeCamera::from_mujoco(
            [0.62, 0.0, 0.55],
            [0.0, -0.72, 0.69, 1.0, 0.0, 0.0, 0.0, 0.69, 0.72],
            55.0,
        );
        let fit = CameraFit {
            camera,
            rms_px: 0.3,
            errors_px: vec![],
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("camera.toml");
        CameraPoseFile::from_fit(&fit, 640, 480, &[])
            .save(&path)
            .unwrap();
        let back = CameraPoseFile::load(&path).unwrap().camera();
        let w = [0.2, 0.1, 0.0];
        let (a, b) = (
            camera.project(w, 640, 480).unwrap(),
            back.project(w, 640, 480).unwrap(),
        );
        assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
        std::fs::write(&path, "width = 1").unwrap();
        assert!(CameraPoseFile::load(&path).is_err());
    }

    #[test]
    fn the_shipped_target_has_enough_table_points() {
        let path = crate::paths::repo_root().join("assets/calibration_points.toml");
        let points = load_known_points(&path).unwrap();
        assert!(points.iter().filter(|p| p.world[2] == 0.0).count() >= 4);
    }
}
