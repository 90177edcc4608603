/// Number of arm joints commanded by an action (shoulder_pan .. wrist_roll, gripper excluded).
pub const ARM_JOINTS: usize = 5;

/// Largest joint-target change per control step, in radians; larger deltas are clipped.
pub const MAX_ARM_DELTA_RAD: f32 = 0.05;

/// Gripper joint target of the "open" command, radians (model convention): a 56.9 mm pad gap
/// in the simulator, wider than the widest cube turned 45°.
pub const GRIPPER_OPEN_RAD: f64 = 0.7;
/// Gripper joint target of the "close" command: just above the joint's lower limit, so a
/// gripper closes fully unless something is between its jaws.
pub const GRIPPER_CLOSED_RAD: f64 = -0.17;

/// A gripper goal (radians) that means "close": nearer the close command than the open one.
/// How a continuous goal (ACT's, a leader arm's, a recording's) becomes the binary command.
pub fn gripper_goal_closes(goal_rad: f64) -> bool {
    goal_rad < (GRIPPER_CLOSED_RAD + GRIPPER_OPEN_RAD) / 2.0
}

/// An arm joint's target may lead its measured position by at most this much (anti-windup),
/// radians: the simulator and the real arm both apply it.
pub const MAX_GOAL_LEAD_RAD: f64 = 0.35;

/// One control step's command, shared by the oracle, the student and the real arm:
/// joint-position target deltas for the five arm joints and a binary gripper command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Action {
    /// Change of each arm joint's position target, radians per control step.
    pub arm_delta_rad: [f32; ARM_JOINTS],
    /// `true` closes the gripper (and may activate the grasp), `false` opens it.
    pub close_gripper: bool,
}

impl Action {
    /// The same action with every arm delta clipped to `±MAX_ARM_DELTA_RAD` (NaN becomes 0).
    pub fn clipped(mut self) -> Self {
        for d in &mut self.arm_delta_rad {
            *d = if d.is_nan() {
                0.0
            } else {
                d.clamp(-MAX_ARM_DELTA_RAD, MAX_ARM_DELTA_RAD)
            };
        }
        self
    }

    /// Flat 6-vector `[delta_0..delta_4, gripper]` with the gripper as 1.0 (close) or 0.0.
    pub fn to_vec6(&self) -> [f32; 6] {
        let d = self.arm_delta_rad;
        [
            d[0],
            d[1],
            d[2],
            d[3],
            d[4],
            if self.close_gripper { 1.0 } else { 0.0 },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_bounds_deltas_and_clears_nan() {
        let a = Action {
            arm_delta_rad: [1.0, -1.0, 0.01, f32::NAN, 0.0],
            close_gripper: true,
        };
        let c = a.clipped();
        assert_eq!(
            c.arm_delta_rad,
            [MAX_ARM_DELTA_RAD, -MAX_ARM_DELTA_RAD, 0.01, 0.0, 0.0]
        );
        assert_eq!(c.to_vec6()[5], 1.0);
    }
}
