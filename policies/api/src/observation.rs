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
