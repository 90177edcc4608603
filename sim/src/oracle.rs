//! The privileged scripted oracle: a reactive pick-and-place teacher with full simulator state,
//! and the blind probe that runs the same script on the task's nominal positions.
//!
//! Its phase is a function of the current state only (never of a step index), so it can label
//! any state a student visits. Each call returns the action and the 15-D state label.

use pfp_api::{ARM_JOINTS, Action, MAX_ARM_DELTA_RAD, SceneState};

use crate::Env;
use crate::jaws::Jaws;

/// Height above the cube centre from which the gripper descends, metres.
const HOVER_M: f64 = 0.07;
/// Transport height of the cube centre above its resting height, metres.
const CARRY_M: f64 = 0.08;
/// Horizontal error below which the gripper descends (fully at `ALIGNED_M`), metres.
const ALIGNED_M: f64 = 0.006;
const DESCENT_BAND_M: f64 = 0.02;
/// Where the cube centre is brought before closing: this far beyond half the cube's width
/// across the jaws from the fixed pad's face (the moving jaw then pushes it against the fixed
/// jaw), metres.
const AIM_CLEARANCE_M: f64 = 0.006;
/// The jaws close once the cube centre is within this of the pad centre, laterally and along
/// the fingers, metres (the grasp holds within the pads' overlap, about ±6 mm).
const CLOSE_WITHIN_M: f64 = 0.003;
/// While closing, the jaws keep closing as long as the cube centre stays this close to the pad
/// centre (laterally and along the fingers), metres.
const KEEP_CLOSING_WITHIN_M: f64 = 0.012;
/// Jaws closed this far past the cube's width have missed it, metres.
const MISSED_BY_M: f64 = 0.004;
/// Largest descent asked of one step on the way down to the cube, metres.
const MAX_DESCENT_M: f64 = 0.012;
/// Horizontal cube-to-target error within which a lowered cube is released, metres.
const RELEASE_WITHIN_M: f64 = 0.018;
/// IK gain per control step (the joint targets integrate the IK steps).
const GAIN: f64 = 0.5;
/// Half edge of the scene's nominal cube (what the blind probe assumes), metres.
const NOMINAL_CUBE_HALF_M: f64 = 0.015;

/// What the oracle is doing, derived from the state (for display and for tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OraclePhase {
    /// Rising before moving sideways toward the cube.
    ClearUp,
    /// Moving the open jaws around the cube and descending as the horizontal error shrinks.
    Approach,
    /// Closing the gripper with the cube between the pads.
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
        let belief = Belief {
            cube: env.cube_pos(),
            target: env.target_pos(),
            half: env.cube_half(),
            xmat: env.data.xmat()[env.ids.cube_body],
        };
        let (action, phase) = scripted(env, &belief);
        (action, env.scene_state(), phase)
    }
}

/// The blind probe: the oracle's script given only the task's nominal cube and target
/// positions (and the nominal cube size). The true cube is used only once the simulator
/// reports it held. A benchmark that needs vision makes it fail.
#[derive(Debug, Clone, Default)]
pub struct NominalProbe;

impl NominalProbe {
    /// Action and phase for the environment's current state, from the nominal scene.
    pub fn act(&self, env: &Env) -> (Action, OraclePhase) {
        let task = env.task();
        let [cx, cy] = task.cube_nominal_xy_m;
        let [tx, ty] = task.target_nominal_xy_m;
        let cube = if env.status().held {
            env.cube_pos()
        } else {
            [cx, cy, NOMINAL_CUBE_HALF_M]
        };
        let belief = Belief {
            cube,
            target: [tx, ty, 0.0],
            half: NOMINAL_CUBE_HALF_M,
            xmat: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        };
        scripted(env, &belief)
    }
}

/// What the script takes the scene to be: cube centre, target centre, cube half edge and
/// orientation (row-major rotation matrix).
struct Belief {
    cube: [f64; 3],
    target: [f64; 3],
    half: f64,
    xmat: [f64; 9],
}

fn scripted(env: &Env, belief: &Belief) -> (Action, OraclePhase) {
    let (phase, desired, close) = plan(env, belief);
    (reach(env, desired, close), phase)
}

/// The oracle's motion primitive: one step moving the grasp point toward `desired` (world
/// frame, metres) with the gripper pointing down, and the gripper command `close`.
pub fn reach(env: &Env, desired: [f64; 3], close: bool) -> Action {
    let dq = crate::ik::ik_delta(&env.data, &env.ids, env.arm_goal(), desired, 0.0);
    let mut arm_delta_rad = [0.0f32; ARM_JOINTS];
    for (out, d) in arm_delta_rad.iter_mut().zip(dq) {
        *out = ((GAIN * d) as f32).clamp(-MAX_ARM_DELTA_RAD, MAX_ARM_DELTA_RAD);
    }
    Action {
        arm_delta_rad,
        close_gripper: close,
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
fn plan(env: &Env, belief: &Belief) -> (OraclePhase, [f64; 3], bool) {
    let g = env.grasp_point();
    let (c, t, half) = (belief.cube, belief.target, belief.half);
    let task = env.task();
    let status = env.status();

    if status.held {
        let err = xy_dist(c, t);
        // The held cube's offset from the grasp point carries over to the desired position.
        let off = sub(g, c);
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
    // Steer the point between the jaws where the cube centre should be, not the grasp point.
    let jaws = Jaws::of(&env.data, &env.ids);
    let width = jaws.width_across(half, belief.xmat);
    let aim = jaws.point_across(0.5 * width + AIM_CLEARANCE_M);
    let off = sub(g, aim);
    let [across, lateral, along] = jaws.local(c);
    let between = (0.0..=jaws.opening_m()).contains(&across);
    let centred = lateral.abs() <= CLOSE_WITHIN_M && along.abs() <= CLOSE_WITHIN_M;
    // Once closing, keep closing (and steering) while the cube stays near the pads and the jaws
    // have not closed past it (closed past it: the grasp missed; open and try again).
    let closing = env.gripper_goal() < crate::env::GRIPPER_OPEN_RAD
        && between
        && jaws.opening_m() >= width - MISSED_BY_M
        && lateral.abs() <= KEEP_CLOSING_WITHIN_M
        && along.abs() <= KEEP_CLOSING_WITHIN_M;
    if (between && centred) || closing {
        return (OraclePhase::Grasp, add(c, off), true);
    }
    let err = xy_dist(aim, c);
    let low = aim[2] < c[2] + 0.6 * HOVER_M;
    if low && err > ALIGNED_M + DESCENT_BAND_M {
        return (
            OraclePhase::ClearUp,
            [g[0], g[1], c[2] + HOVER_M + off[2]],
            false,
        );
    }
    // The last part of the descent is taken slowly, so the pads stop at the cube's height.
    let z = (c[2] + HOVER_M * ramp(err)).max(aim[2] - MAX_DESCENT_M);
    (OraclePhase::Approach, add([c[0], c[1], z], off), false)
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
