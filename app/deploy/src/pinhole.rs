//! The pinhole camera model used to draw world points onto a source's frames.
//!
//! Camera frame as in MuJoCo and OpenGL: x right, y up, the camera looks along −z. Pixel
//! coordinates: origin at the top-left corner of the image, u to the right, v down, one unit
//! per pixel (the centre of the top-left pixel is at (0.5, 0.5)).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion};

/// A calibrated pinhole camera: pose in the world and vertical field of view (square pixels,
/// principal point at the image centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeCamera {
    /// Maps camera-frame points to world-frame points.
    pub world_from_camera: Isometry3<f64>,
    /// Vertical field of view, radians.
    pub fovy_rad: f64,
}

impl PinholeCamera {
    /// From MuJoCo's `cam_xpos`, row-major `cam_xmat` (columns are the camera axes in world
    /// coordinates) and `cam_fovy` in degrees.
    pub fn from_mujoco(pos: [f64; 3], xmat: [f64; 9], fovy_deg: f64) -> Self {
        let m = Matrix3::from_row_slice(&xmat);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m));
        Self {
            world_from_camera: Isometry3::from_parts(Translation3::from(pos), rotation),
            fovy_rad: fovy_deg.to_radians(),
        }
    }

    /// Focal length in pixels for an image `height` pixels tall.
    pub fn focal_px(&self, height: u32) -> f64 {
        0.5 * f64::from(height) / (0.5 * self.fovy_rad).tan()
    }

    /// Projects a world point into a `width × height` image; `None` for points at or behind
    /// the camera plane. Points outside the image are still returned.
    pub fn project(&self, world: [f64; 3], width: u32, height: u32) -> Option<[f64; 2]> {
        let c = self
            .world_from_camera
            .inverse_transform_point(&Point3::from(world));
        let depth = -c.z;
        if depth <= 1e-6 {
            return None;
        }
        let f = self.focal_px(height);
        Some([
            0.5 * f64::from(width) + f * c.x / depth,
            0.5 * f64::from(height) - f * c.y / depth,
        ])
    }

    /// [`Self::project`] for `f32` points (the scene state's precision).
    pub fn project_f32(&self, world: [f32; 3], width: u32, height: u32) -> Option<[f64; 2]> {
        self.project(world.map(f64::from), width, height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at (0, 0, 1) looking straight down (−z world), image up = world +y.
    fn down() -> PinholeCamera {
        PinholeCamera::from_mujoco(
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            90.0,
        )
    }

    #[test]
    fn the_optical_axis_lands_on_the_image_centre() {
        let p = down().project([0.0, 0.0, 0.0], 100, 100);
        assert_eq!(p, Some([50.0, 50.0]));
    }

    #[test]
    fn right_and_up_in_the_world_are_right_and_up_in_the_image() {
        // fovy 90°: f = 50 px; a point 0.5 m off-axis at 1 m depth is 25 px off-centre.
        let [u, v] = down().project([0.5, 0.5, 0.0], 100, 100).expect("in front");
        assert!(
            (u - 75.0).abs() < 1e-9 && (v - 25.0).abs() < 1e-9,
            "{u} {v}"
        );
    }

    #[test]
    fn points_behind_the_camera_do_not_project() {
        assert_eq!(down().project([0.0, 0.0, 2.0], 100, 100), None);
    }
}
