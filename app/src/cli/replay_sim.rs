//! `pfp replay --sim`: a recorded episode's goals stepped in the simulator, from the scene the
//! episode was recorded in (its domain and seed, kept in the data set by `pfp run --sim
//! --record`), reporting whether it succeeds there and how closely the goals were followed.

use pfp_api::{ARM_JOINTS, Action, GRIPPER_OPEN_RAD};
use pfp_lerobot::SimOrigin;
use pfp_sim::{Env, SimPaths};

use super::replay::ReplayArgs;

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

/// Steps `goals` (radians: five arm joints, then the gripper) from a reset to `origin`.
pub fn replay_in_sim(
    paths: &SimPaths,
    origin: &SimOrigin,
    goals: &[[f64; 6]],
) -> anyhow::Result<SimReplay> {
    let mut env = Env::new(paths)?;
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
    }
    Ok(SimReplay {
        frames,
        steps: status.steps,
        success: status.success,
        max_goal_error_deg: max_error,
    })
}

pub fn run(args: &ReplayArgs, goals: &[[f64; 6]]) -> anyhow::Result<()> {
    let summary = pfp_lerobot::summarize(&args.dataset)?;
    let row = summary
        .episodes
        .iter()
        .find(|e| e.episode == args.episode)
        .ok_or_else(|| anyhow::anyhow!("the data set has no episode {}", args.episode))?;
    let recorded = row.sim.clone();
    let origin = SimOrigin {
        domain: args
            .domain
            .clone()
            .or_else(|| recorded.as_ref().map(|o| o.domain.clone()))
            .unwrap_or_else(|| "train".into()),
        seed: args
            .seed
            .or_else(|| recorded.as_ref().map(|o| o.seed))
            .unwrap_or(0),
    };
    let paths = SimPaths::under(&crate::paths::repo_root());
    paths.check()?;
    pfp_sim::DomainSet::load(&paths.domains)?.get(&origin.domain)?;
    let r = replay_in_sim(&paths, &origin, goals)?;
    let from = match &recorded {
        Some(o) if *o == origin => "as recorded",
        Some(_) => "given instead of the recorded one",
        None => "given; the episode was not recorded in the simulator",
    };
    println!(
        "replayed {} of {} frames of episode {} in the simulator (domain {}, seed {}, {from}): \
         {} after {} steps; the goals were followed within {:.2}°",
        r.frames,
        goals.len(),
        args.episode,
        origin.domain,
        origin.seed,
        if r.success { "success" } else { "no success" },
        r.steps,
        r.max_goal_error_deg,
    );
    Ok(())
}
