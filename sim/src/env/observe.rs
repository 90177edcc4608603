//! Reading the simulator: proprioception, positions, images.

use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use pfp_api::{ARM_JOINTS, IMAGE_SIDE, Observation, PROPRIO_DIM};

use super::Env;
use crate::SimError;
use crate::jaws::Jaws;

impl Env {
    /// Arm joint positions, radians.
    pub fn arm_qpos(&self) -> [f64; ARM_JOINTS] {
        let q = self.data.qpos();
        self.ids.arm_qpos.map(|i| q[i])
    }

    /// Current arm joint targets, radians.
    pub fn arm_goal(&self) -> [f64; ARM_JOINTS] {
        self.goal_rad
    }

    /// Gripper joint position, radians.
    pub fn gripper_qpos(&self) -> f64 {
        self.data.qpos()[self.ids.gripper_qpos]
    }

    /// Current gripper target, radians (open or closed).
    pub fn gripper_goal(&self) -> f64 {
        self.data.ctrl()[ARM_JOINTS]
    }

    /// The gripper command now, radians: closed or open, what a real arm's servo is sent. (A
    /// held cube keeps the jaw's target at the angle it closed to on the cube, which
    /// [`Env::gripper_goal`] gives.)
    pub fn gripper_command_rad(&self) -> f64 {
        if self.gripper_goal() < pfp_api::GRIPPER_OPEN_RAD {
            pfp_api::GRIPPER_CLOSED_RAD
        } else {
            pfp_api::GRIPPER_OPEN_RAD
        }
    }

    /// Cube centre, world frame.
    pub fn cube_pos(&self) -> [f64; 3] {
        self.data.xpos()[self.ids.cube_body]
    }

    /// Cube half edge in this episode.
    pub fn cube_half(&self) -> f64 {
        self.data.model().geom_size()[self.ids.cube_geom][0]
    }

    /// Placement target (centre of the marker on the table), world frame.
    pub fn target_pos(&self) -> [f64; 3] {
        let p = self.data.mocap_pos()[self.ids.target_mocap];
        [p[0], p[1], 0.0]
    }

    /// The grasp point between the fingertips, world frame (the benchmark's `p_ee`).
    pub fn grasp_point(&self) -> [f64; 3] {
        self.ids.grasp_point(&self.data)
    }

    /// The gap between the fingertip pads' inner faces, metres.
    pub fn jaw_opening_m(&self) -> f64 {
        Jaws::of(&self.data, &self.ids).opening_m()
    }

    /// The cube centre in the jaws' frame, metres: across (from the fixed pad's inner face
    /// toward the moving pad), lateral and along the fingers (both from the fixed pad's centre).
    pub fn cube_in_jaws(&self) -> [f64; 3] {
        Jaws::of(&self.data, &self.ids).local(self.cube_pos())
    }

    /// Where both pads' faces overlap: `[lo, hi]` lateral then along the fingers, metres from
    /// the fixed pad's centre (the closing volume's cross-section).
    pub fn jaw_overlap_m(&self) -> [[f64; 2]; 2] {
        Jaws::of(&self.data, &self.ids).overlap()
    }

    /// Whether the cube centre lies in the closing volume (see the grasp rule in `sim/README.md`).
    pub fn cube_between_jaws(&self) -> bool {
        Jaws::of(&self.data, &self.ids).contains(self.cube_pos())
    }

    /// The 11-D proprioception: arm joint positions, arm joint velocities, gripper opening.
    pub fn proprio(&self) -> [f32; PROPRIO_DIM] {
        let (q, v) = (self.data.qpos(), self.data.qvel());
        pfp_api::proprio(
            self.ids.arm_qpos.map(|i| q[i]),
            self.ids.arm_dof.map(|i| v[i]),
            q[self.ids.gripper_qpos],
        )
    }

    /// Each joint's range in the model (arm joints, then the gripper), radians.
    pub fn joint_ranges_rad(&self) -> [[f64; 2]; ARM_JOINTS + 1] {
        let m = self.data.model();
        let mut out = [[0.0; 2]; ARM_JOINTS + 1];
        for (i, name) in crate::ids::ARM_JOINT_NAMES
            .iter()
            .chain(["gripper"].iter())
            .enumerate()
        {
            if let Some(j) = m.joint(name) {
                out[i] = m.jnt_range()[j.id];
            }
        }
        out
    }

    /// The overview camera now: position, rotation matrix (row-major, camera to world) and
    /// vertical field of view, degrees.
    pub fn overview_camera_pose(&self) -> ([f64; 3], [f64; 9], f64) {
        let d = &self.data;
        let id = self.ids.camera;
        (d.cam_xpos()[id], d.cam_xmat()[id], d.model().cam_fovy()[id])
    }

    /// The policy's observation: the 96×96 overview image and the proprioception.
    pub fn observation(&mut self) -> Result<Observation, SimError> {
        let image = self.render_overview(IMAGE_SIDE as u32)?;
        Ok(Observation {
            image,
            proprio: self.proprio(),
        })
    }

    /// Renders the overview camera at `side × side` pixels (RGB, top row first). The 96-pixel
    /// renderer and one renderer of the last other size asked for (a display) are kept
    /// between calls.
    pub fn render_overview(&mut self, side: u32) -> Result<Vec<u8>, SimError> {
        let max = self
            .data
            .model()
            .vis()
            .global
            .offwidth
            .min(self.data.model().vis().global.offheight);
        let max = u32::try_from(max).unwrap_or(0);
        if side > max {
            return Err(SimError::ImageTooLarge { size: side, max });
        }
        let render =
            |r: &mut MjRenderer, data: &mut MjData<Box<MjModel>>| -> Result<Vec<u8>, SimError> {
                r.sync_data(data)
                    .map_err(|e| SimError::Render(e.to_string()))?;
                r.render().map_err(|e| SimError::Render(e.to_string()))?;
                r.rgb_flat()
                    .map(<[u8]>::to_vec)
                    .ok_or_else(|| SimError::Render("no RGB buffer".into()))
            };
        let mut image = if side as usize == IMAGE_SIDE {
            if self.renderer.is_none() {
                self.renderer = Some(self.build_renderer(side)?);
            }
            match self.renderer.as_mut() {
                Some(r) => render(r, &mut self.data),
                None => Err(SimError::Render("renderer unavailable".into())),
            }
        } else {
            if self.display_renderer.as_ref().map(|(s, _)| *s) != Some(side) {
                self.display_renderer = Some((side, self.build_renderer(side)?));
            }
            match self.display_renderer.as_mut() {
                Some((_, r)) => render(r, &mut self.data),
                None => Err(SimError::Render("renderer unavailable".into())),
            }
        }?;
        if let Some(e) = &self.effects {
            e.apply(&mut image, side, self.frames_rendered);
            self.frames_rendered += 1;
        }
        Ok(image)
    }

    /// A renderer whose offscreen buffer is exactly `side × side`: MuJoCo sizes the buffer from
    /// the model's `offwidth`/`offheight`, and a software rasterizer pays for every pixel of it
    /// (clears included), so the model's larger limit is lowered while the context is made and
    /// restored after. The pixels are the same as from a larger buffer.
    fn build_renderer(&mut self, side: u32) -> Result<MjRenderer, SimError> {
        let vis = self.data.model_vis_mut();
        let saved = (vis.global.offwidth, vis.global.offheight);
        let side_i = i32::try_from(side).unwrap_or(i32::MAX);
        vis.global.offwidth = side_i;
        vis.global.offheight = side_i;
        let built = MjRenderer::builder()
            .width(side)
            .height(side)
            .num_visual_internal_geom(0)
            .camera(MjvCamera::new_fixed(self.ids.camera))
            .build(self.data.model());
        let vis = self.data.model_vis_mut();
        (vis.global.offwidth, vis.global.offheight) = saved;
        built.map_err(|e| SimError::Render(e.to_string()))
    }
}

/// The weld's relative pose (position, quaternion): the cube's current pose in the gripper body
/// frame, so that the weld holds it where it is.
pub(super) fn weld_relpose(env: &Env) -> [f64; 7] {
    let d = &env.data;
    let b = env.ids.gripper_body;
    let x1 = Vector3::from(d.xpos()[b]);
    let m = d.xmat()[b];
    let r1 = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
    let rel_pos = r1.transpose() * (Vector3::from(env.cube_pos()) - x1);
    let q = |v: [f64; 4]| UnitQuaternion::from_quaternion(Quaternion::new(v[0], v[1], v[2], v[3]));
    let rel_q = q(d.xquat()[b]).inverse() * q(d.xquat()[env.ids.cube_body]);
    [
        rel_pos.x, rel_pos.y, rel_pos.z, rel_q.w, rel_q.i, rel_q.j, rel_q.k,
    ]
}

impl Env {
    /// Read-only access to the MuJoCo model and data (for tests, tools and overlays).
    pub fn data(&self) -> &MjData<Box<MjModel>> {
        &self.data
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use mujoco_rs::prelude::*;
    use mujoco_rs::renderer::MjRenderer;

    use crate::{Env, SimPaths};

    /// The policy renderer's buffer is cut to the image size; its pixels must equal those of a
    /// renderer with the model's full-size buffer, and the model's limit must be left as it was.
    #[test]
    fn a_buffer_cut_to_the_image_renders_the_same_pixels() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut env = Env::new(&SimPaths::under(&root)).expect("env");
        env.reset(7, "target").expect("reset");
        let limit = env.data.model().vis().global.offwidth;
        assert!(limit > 96, "the scene allows larger images ({limit})");
        let small = env.render_overview(96).expect("render");
        assert_eq!(env.data.model().vis().global.offwidth, limit);
        let mut full = MjRenderer::builder()
            .width(96)
            .height(96)
            .num_visual_internal_geom(0)
            .camera(MjvCamera::new_fixed(env.ids.camera))
            .build(env.data.model())
            .expect("renderer");
        full.sync_data(&mut env.data).expect("sync");
        full.render().expect("render");
        assert_eq!(full.rgb_flat().expect("rgb"), &small[..]);
    }
}
