/// Side of the square policy image, pixels.
pub const IMAGE_SIDE: usize = 96;

/// Proprioception length: 5 arm joint positions (rad), 5 arm joint velocities (rad/s),
/// gripper opening (rad, the gripper joint's position).
pub const PROPRIO_DIM: usize = 11;

/// What a policy observes at one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// RGB image, `IMAGE_SIDE × IMAGE_SIDE × 3` bytes, row-major, top row first.
    pub image: Vec<u8>,
    /// Proprioception, see [`PROPRIO_DIM`].
    pub proprio: [f32; PROPRIO_DIM],
}

/// The one proprioception constructor (the simulator and the hardware source both use it):
/// arm joint angles, arm joint velocities and the gripper angle, all in the simulator model's
/// convention (radians, rad/s; on hardware through the driver's joint map).
pub fn proprio(
    arm_pos_rad: [f64; 5],
    arm_vel_rad_s: [f64; 5],
    gripper_rad: f64,
) -> [f32; PROPRIO_DIM] {
    let mut p = [0.0f32; PROPRIO_DIM];
    for i in 0..5 {
        p[i] = arm_pos_rad[i] as f32;
        p[5 + i] = arm_vel_rad_s[i] as f32;
    }
    p[10] = gripper_rad as f32;
    p
}

impl Observation {
    /// Arm joint positions, radians.
    pub fn joint_pos_rad(&self) -> &[f32] {
        &self.proprio[0..5]
    }

    /// Arm joint velocities, radians per second.
    pub fn joint_vel_rad_s(&self) -> &[f32] {
        &self.proprio[5..10]
    }

    /// Gripper opening, radians.
    pub fn gripper_rad(&self) -> f32 {
        self.proprio[10]
    }
}
