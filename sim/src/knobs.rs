//! Per-episode sampling of a domain's knobs and their application to the loaded MuJoCo model.

use mujoco_rs::prelude::*;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use crate::domain::Domain;
use crate::ids::Ids;
use crate::rng::EpisodeRng;
use crate::task::Task;

/// Everything random about one episode, drawn in a fixed order from its seed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EpisodeSample {
    pub cube_xy: [f64; 2],
    pub target_xy: [f64; 2],
    pub arm_jitter_rad: [f64; 5],
    pub camera_pos: [f64; 3],
    pub camera_quat: [f64; 4],
    pub fovy_deg: f64,
    pub light_diffuse: f64,
    pub light_ambient: f64,
    pub cube_rgb: [f64; 3],
    pub table_rgb: [f64; 3],
    pub target_rgb: [f64; 3],
    pub cube_half: f64,
    pub cube_mass: f64,
    pub cube_friction: f64,
    /// The domain's realism, drawn after everything above.
    pub realism: Option<crate::realism::RealismSample>,
}

pub(crate) fn sample(domain: &Domain, task: &Task, rng: &mut EpisodeRng) -> EpisodeSample {
    let r = task.position_range_m;
    let xy = |[x, y]: [f64; 2], rng: &mut EpisodeRng| [x + rng.jitter(r), y + rng.jitter(r)];
    let cube_xy = xy(task.cube_nominal_xy_m, rng);
    let target_xy = xy(task.target_nominal_xy_m, rng);
    let arm_jitter_rad = std::array::from_fn(|_| rng.jitter(0.05));
    let cam = &domain.camera;
    let j = cam.pos_jitter_m;
    let camera_pos = std::array::from_fn(|i| cam.pos_m[i] + rng.jitter(j));
    let camera_quat = look_at_quat(camera_pos, cam.lookat_m);
    let fovy_deg = rng.uniform(cam.fovy_deg);
    let light_diffuse = rng.uniform(domain.light_diffuse);
    let light_ambient = rng.uniform(domain.light_ambient);
    let cj = domain.color_jitter;
    let colour =
        |rgb: [f64; 3], rng: &mut EpisodeRng| rgb.map(|c| (c + rng.jitter(cj)).clamp(0.0, 1.0));
    let cube_rgb = colour(domain.cube_rgb, rng);
    let table_rgb = colour(domain.table_rgb, rng);
    let target_rgb = colour(domain.target_rgb, rng);
    EpisodeSample {
        cube_xy,
        target_xy,
        arm_jitter_rad,
        camera_pos,
        camera_quat,
        fovy_deg,
        light_diffuse,
        light_ambient,
        cube_rgb,
        table_rgb,
        target_rgb,
        cube_half: rng.uniform(domain.cube_half_size_m),
        cube_mass: rng.uniform(domain.cube_mass_kg),
        cube_friction: rng.uniform(domain.cube_friction),
        realism: None,
    }
    .with_realism(domain, task, rng)
}

impl EpisodeSample {
    /// Draws the domain's realism, if it has any, after every other knob: a domain without it
    /// draws exactly what it drew before realism existed.
    fn with_realism(mut self, domain: &Domain, task: &Task, rng: &mut EpisodeRng) -> Self {
        self.realism = domain
            .realism
            .as_ref()
            .map(|r| crate::realism::sample(r, task, domain.color_jitter, rng));
        self
    }
}

/// MuJoCo camera quaternion (w, x, y, z) looking from `pos` at `lookat` with world z up:
/// the camera looks along its −z axis and its +y axis is image-up.
fn look_at_quat(pos: [f64; 3], lookat: [f64; 3]) -> [f64; 4] {
    let z = (Vector3::from(pos) - Vector3::from(lookat)).normalize();
    let x = Vector3::z().cross(&z).normalize();
    let y = z.cross(&x);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]));
    [q.w, q.i, q.j, q.k]
}

/// Writes the sampled knobs into the model (between episodes, never during one).
pub(crate) fn apply(data: &mut MjData<Box<MjModel>>, ids: &Ids, s: &EpisodeSample) {
    {
        // SAFETY: only values inside existing, fixed-size arrays are changed (camera pose, light
        // colours, material colours, one geom's size, friction and bounding volume, one body's
        // mass and inertia); no size, count or address table of the model changes.
        let model = unsafe { data.model_mut() };
        model.cam_pos_mut()[ids.camera] = s.camera_pos;
        model.cam_quat_mut()[ids.camera] = s.camera_quat;
        model.cam_fovy_mut()[ids.camera] = s.fovy_deg;
        model.light_diffuse_mut()[ids.light] = [s.light_diffuse as f32; 3];
        model.light_ambient_mut()[ids.light] = [s.light_ambient as f32; 3];
        let rgba = |c: [f64; 3]| [c[0] as f32, c[1] as f32, c[2] as f32, 1.0];
        model.mat_rgba_mut()[ids.cube_mat] = rgba(s.cube_rgb);
        model.mat_rgba_mut()[ids.table_mat] = rgba(s.table_rgb);
        model.mat_rgba_mut()[ids.target_mat] = rgba(s.target_rgb);
        let h = s.cube_half;
        model.geom_size_mut()[ids.cube_geom] = [h, h, h];
        model.geom_rbound_mut()[ids.cube_geom] = h * 3f64.sqrt();
        model.geom_aabb_mut()[ids.cube_geom] = [0.0, 0.0, 0.0, h, h, h];
        model.geom_friction_mut()[ids.cube_geom][0] = s.cube_friction;
        model.body_mass_mut()[ids.cube_body] = s.cube_mass;
        // Solid cube of edge 2h: I = m (2h)^2 / 6 about each axis.
        model.body_inertia_mut()[ids.cube_body] = [s.cube_mass * 4.0 * h * h / 6.0; 3];
    }
    data.set_const();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_points_the_optical_axis_at_the_target() {
        let q = look_at_quat([0.6, 0.0, 0.5], [0.2, 0.0, 0.0]);
        let rot =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        let forward = rot * -Vector3::z();
        let want = Vector3::new(-0.4, 0.0, -0.5).normalize();
        assert!((forward - want).norm() < 1e-9, "{forward:?}");
        assert!((rot * Vector3::x()).z.abs() < 1e-12, "image x stays level");
    }
}
