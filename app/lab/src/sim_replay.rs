//! Recorded goals stepped in the simulator from the scene an episode was recorded in (its
//! domain and seed): `pfp replay --sim`, and the success column of the app's episode review.

use pfp_api::{ARM_JOINTS, Action, GRIPPER_OPEN_RAD};
use pfp_lerobot::{SO101_POSITION_NAMES, SimOrigin};
use pfp_sim::Env;

/// The recorded goals as model joint angles (radians), after checking that the data set's
/// actions are the SO-101's six joints, read in `units` (range units relative to
/// `half_spans_rad`, half of each arm joint's calibrated range).
pub fn goals_rad(
    actions: &pfp_lerobot::EpisodeActions,
    units: pfp_deploy::joint_units::DatasetUnits,
    half_spans_rad: &[f64; ARM_JOINTS],
) -> anyhow::Result<Vec<[f64; 6]>> {
    let expected: Vec<String> = SO101_POSITION_NAMES.iter().map(|n| n.to_string()).collect();
    anyhow::ensure!(
        actions.names == expected,
        "the data set's actions are {:?}, not the SO-101's joints {:?}; replay takes a data set \
         recorded by `pfp run --record` or the GUI",
        actions.names,
        expected
    );
    actions
        .frames
        .iter()
        .enumerate()
        .map(|(i, row)| {
            anyhow::ensure!(
                row.len() == 6 && row.iter().all(|v| v.is_finite()),
                "frame {i} of the recorded actions is not six finite values"
            );
            Ok(units.to_model_rad(
                row,
                half_spans_rad,
                pfp_deploy::joint_units::gripper_range_rad(),
            ))
        })
        .collect()
}

/// A recorded gripper goal this close to open is open (the degrees are stored as f32).
const OPEN_TOLERANCE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// What a replay in the simulator did.
#[derive(Debug, Clone, PartialEq)]
pub struct SimReplay {
    /// Recorded frames stepped (the episode may end before the last).
    pub frames: usize,
    pub steps: u32,
    pub success: bool,
    /// The largest difference between a recorded arm goal and the simulator's goal after its
    /// step, degrees (the simulator limits how fast and how far ahead a goal may move).
    pub max_goal_error_deg: f64,
}

/// One step of a replay in the simulator, as [`replay_in_sim_each`] hands it on (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayStep {
    /// The recorded frame stepped.
    pub frame: usize,
    /// Its recorded goals.
    pub recorded: [f64; 6],
    /// The simulator's goals after the step (the gripper: its command).
    pub goal: [f64; 6],
    /// The joints' positions after the step.
    pub joints: [f64; 6],
}

/// Steps `goals` (radians: five arm joints, then the gripper) in `env` from a reset to
/// `origin`.
pub fn replay_in_sim(
    env: &mut Env,
    origin: &SimOrigin,
    goals: &[[f64; 6]],
) -> anyhow::Result<SimReplay> {
    replay_in_sim_each(env, origin, goals, |_| {})
}

/// As [`replay_in_sim`], handing each step to `each` (for a live view).
pub fn replay_in_sim_each(
    env: &mut Env,
    origin: &SimOrigin,
    goals: &[[f64; 6]],
    mut each: impl FnMut(&ReplayStep),
) -> anyhow::Result<SimReplay> {
    let mut status = env.reset(origin.seed, &origin.domain)?;
    let mut max_error = 0.0f64;
    let mut frames = 0;
    for goal in goals {
        if status.done {
            break;
        }
        let now = env.arm_goal();
        let arm_delta_rad: [f32; ARM_JOINTS] = std::array::from_fn(|j| (goal[j] - now[j]) as f32);
        // The simulator's gripper goal is either open or closed, closed meaning the full close
        // or, on a held cube, the angle the jaw closed to on it: anything but open.
        let close_gripper = (goal[ARM_JOINTS] - GRIPPER_OPEN_RAD).abs() > OPEN_TOLERANCE_RAD;
        status = env.step(
            Action {
                arm_delta_rad,
                close_gripper,
            }
            .clipped(),
        );
        frames += 1;
        let after = env.arm_goal();
        for j in 0..ARM_JOINTS {
            max_error = max_error.max((after[j] - goal[j]).abs().to_degrees());
        }
        let q = env.arm_qpos();
        each(&ReplayStep {
            frame: frames - 1,
            recorded: *goal,
            goal: std::array::from_fn(|j| {
                after.get(j).copied().unwrap_or(env.gripper_command_rad())
            }),
            joints: std::array::from_fn(|j| q.get(j).copied().unwrap_or(env.gripper_qpos())),
        });
    }
    Ok(SimReplay {
        frames,
        steps: status.steps,
        success: status.success,
        max_goal_error_deg: max_error,
    })
}
