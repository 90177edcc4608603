//! The privileged scripted oracle: a reactive pick-and-place teacher with full simulator state.
//!
//! Its phase is a function of the current state only (never of a step index), so it can label
//! any state a student visits. Each call returns the action and the 15-D state label.

use pfp_api::{ARM_JOINTS, Action, MAX_ARM_DELTA_RAD, SceneState};

use crate::Env;

/// Height above the cube centre from which the gripper descends, metres.
const HOVER_M: f64 = 0.07;
/// Transport height of the cube centre above its resting height, metres.
const CARRY_M: f64 = 0.08;
/// Horizontal error below which the gripper descends (fully at `ALIGNED_M`), metres.
const ALIGNED_M: f64 = 0.008;
const DESCENT_BAND_M: f64 = 0.02;
/// Grasp-point error (horizontal, and vertical) within which the gripper closes, metres. Well
/// inside the grasp assist's tolerance, and loose enough that a student seeing the scene
/// through a 96×96 image (about 5 mm per pixel) can meet it.
const GRASP_WITHIN_M: f64 = 0.014;
/// Horizontal cube-to-target error within which a lowered cube is released, metres.
const RELEASE_WITHIN_M: f64 = 0.018;
/// IK gain per control step (the joint targets integrate the IK steps).
const GAIN: f64 = 0.5;

/// What the oracle is doing, derived from the state (for display and for tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OraclePhase {
    /// Rising before moving sideways toward the cube.
    ClearUp,
    /// Moving above the cube and descending onto it as the horizontal error shrinks.
    Approach,
    /// Closing the gripper on the cube.
    Grasp,
    /// Holding the cube, rising to transport height.
    Lift,
    /// Holding the cube, moving above the target and lowering it as the error shrinks.
    Transport,
    /// Opening the gripper with the cube on the target.
    Release,
    /// The cube is placed: moving up and away.
    Retreat,
}

/// The scripted privileged teacher (stateless).
#[derive(Debug, Clone, Default)]
pub struct Oracle;

impl Oracle {
    /// Action and state label for the environment's current state.
    pub fn act(&self, env: &Env) -> (Action, SceneState, OraclePhase) {
        let (phase, desired, close) = plan(env);
        let dq = crate::ik::ik_delta(env, desired, 0.0);
        let mut arm_delta_rad = [0.0f32; ARM_JOINTS];
        for (out, d) in arm_delta_rad.iter_mut().zip(dq) {
            *out = ((GAIN * d) as f32).clamp(-MAX_ARM_DELTA_RAD, MAX_ARM_DELTA_RAD);
        }
        (
            Action {
                arm_delta_rad,
                close_gripper: close,
            },
            env.scene_state(),
            phase,
        )
    }
}

/// Ramp from 0 (error at or below `ALIGNED_M`) to 1 (error `DESCENT_BAND_M` beyond it).
fn ramp(xy_err: f64) -> f64 {
    ((xy_err - ALIGNED_M) / DESCENT_BAND_M).clamp(0.0, 1.0)
}

fn xy_dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Phase, desired grasp-point position and gripper command for the current state.
fn plan(env: &Env) -> (OraclePhase, [f64; 3], bool) {
    let g = env.grasp_point();
    let c = env.cube_pos();
    let t = env.target_pos();
    let half = env.cube_half();
    let task = env.task();
    let status = env.status();

    if status.held {
        let err = xy_dist(c, t);
        // The held cube's offset from the grasp point carries over to the desired position.
        let off = [g[0] - c[0], g[1] - c[1], g[2] - c[2]];
        let lifted = c[2] > half + 0.6 * CARRY_M;
        if !lifted && err > ALIGNED_M + DESCENT_BAND_M {
            let want = [c[0], c[1], half + CARRY_M];
            return (OraclePhase::Lift, add(want, off), true);
        }
        let release = err < RELEASE_WITHIN_M && c[2] < half + 0.012;
        if release {
            return (OraclePhase::Release, g, false);
        }
        let want = [t[0], t[1], half + 0.004 + CARRY_M * ramp(err)];
        return (OraclePhase::Transport, add(want, off), true);
    }

    let placed = xy_dist(c, t) <= 0.7 * task.place_tolerance_m && c[2] <= half + 0.01;
    if placed {
        return (
            OraclePhase::Retreat,
            [g[0], g[1], half + HOVER_M + 0.03],
            false,
        );
    }
    let err = xy_dist(g, c);
    let low = g[2] < c[2] + 0.6 * HOVER_M;
    if low && err > ALIGNED_M + DESCENT_BAND_M {
        return (OraclePhase::ClearUp, [g[0], g[1], c[2] + HOVER_M], false);
    }
    if err < GRASP_WITHIN_M && (g[2] - c[2]).abs() < GRASP_WITHIN_M {
        return (OraclePhase::Grasp, [c[0], c[1], c[2]], true);
    }
    (
        OraclePhase::Approach,
        [c[0], c[1], c[2] + HOVER_M * ramp(err)],
        false,
    )
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
