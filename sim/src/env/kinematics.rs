//! The arm's forward kinematics on the simulator's model: where the grasp point is for given
//! joint angles, as a recording of a real arm's joints says (the SO-101 model is the arm's).

use pfp_api::ARM_JOINTS;

use super::Env;

/// The grasp point and the gripper's orientation for one set of joint angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPose {
    /// The grasp point between the fingertips (the benchmark's `p_ee`), world frame, metres.
    pub point: [f64; 3],
    /// The gripper site's rotation, row-major (world from site).
    pub rot: [f64; 9],
}

impl Env {
    /// The grasp pose with the arm at `arm_rad` and the gripper at `gripper_rad` (model
    /// radians). It moves the simulated arm there without physics: call [`Env::reset`] before
    /// stepping again.
    pub fn grasp_pose_at(&mut self, arm_rad: [f64; ARM_JOINTS], gripper_rad: f64) -> GraspPose {
        {
            let q = self.data.qpos_mut();
            for (j, i) in self.ids.arm_qpos.iter().enumerate() {
                q[*i] = arm_rad[j];
            }
            q[self.ids.gripper_qpos] = gripper_rad;
        }
        self.data.kinematics();
        let r = self.data.site_xmat()[self.ids.site];
        GraspPose {
            point: self.ids.grasp_point(&self.data),
            rot: std::array::from_fn(|i| r[i]),
        }
    }
}
