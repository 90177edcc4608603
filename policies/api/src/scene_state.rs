/// Length of the privileged scene state.
pub const SCENE_STATE_DIM: usize = 15;

/// A name for each entry of [`SceneState`], in order (for data sets and plots).
pub const SCENE_STATE_NAMES: [&str; SCENE_STATE_DIM] = [
    "cube.x",
    "cube.y",
    "cube.z",
    "target.x",
    "target.y",
    "target.z",
    "cube_minus_target.x",
    "cube_minus_target.y",
    "cube_minus_target.z",
    "ee_minus_cube.x",
    "ee_minus_cube.y",
    "ee_minus_cube.z",
    "ee_cube_distance",
    "cube_target_distance",
    "grasped",
];

/// The 15-D privileged scene state of the seed, world frame, metres:
/// `[p_obj(3), p_tgt(3), p_obj − p_tgt(3), p_ee − p_obj(3), |p_ee − p_obj|, |p_obj − p_tgt|, g]`,
/// where `g` is the grasp/held flag (1 held, 0 not). A policy's prediction puts its grasp
/// probability in `g`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SceneState(pub [f32; SCENE_STATE_DIM]);

impl SceneState {
    /// Builds the state from the three positions and the grasp flag.
    pub fn from_positions(cube: [f32; 3], target: [f32; 3], ee: [f32; 3], held: bool) -> Self {
        let obj_tgt = sub(cube, target);
        let ee_obj = sub(ee, cube);
        let mut v = [0.0; SCENE_STATE_DIM];
        v[0..3].copy_from_slice(&cube);
        v[3..6].copy_from_slice(&target);
        v[6..9].copy_from_slice(&obj_tgt);
        v[9..12].copy_from_slice(&ee_obj);
        v[12] = norm(ee_obj);
        v[13] = norm(obj_tgt);
        v[14] = if held { 1.0 } else { 0.0 };
        Self(v)
    }

    /// Cube (object) position.
    pub fn cube_pos(&self) -> [f32; 3] {
        [self.0[0], self.0[1], self.0[2]]
    }

    /// Placement target position.
    pub fn target_pos(&self) -> [f32; 3] {
        [self.0[3], self.0[4], self.0[5]]
    }

    /// End-effector minus cube.
    pub fn ee_minus_cube(&self) -> [f32; 3] {
        [self.0[9], self.0[10], self.0[11]]
    }

    /// Grasp flag (or, for a prediction, grasp probability).
    pub fn grasp(&self) -> f32 {
        self.0[14]
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: [f32; 3]) -> f32 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_matches_the_seed() {
        let s = SceneState::from_positions(
            [0.2, 0.1, 0.015],
            [0.2, -0.1, 0.0],
            [0.2, 0.1, 0.055],
            true,
        );
        assert_eq!(s.cube_pos(), [0.2, 0.1, 0.015]);
        assert_eq!(s.target_pos(), [0.2, -0.1, 0.0]);
        assert!((s.0[7] - 0.2).abs() < 1e-6);
        assert!((s.0[11] - 0.04).abs() < 1e-6);
        assert!((s.0[12] - 0.04).abs() < 1e-6);
        assert!((s.0[13] - (0.04f32 + 0.000225).sqrt()).abs() < 1e-6);
        assert_eq!(s.grasp(), 1.0);
    }
}
