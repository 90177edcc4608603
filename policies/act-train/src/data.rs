//! ACT's samples from the project's recorded episodes: the state is the six joint positions
//! (or, with [`StateLayout::Proprio`], those and the arm's five joint velocities in degrees per
//! second) and the action the six joint goals the oracle sets, both as LeRobot's SO-101 uses
//! them (arm joints in degrees, the gripper in percent of its range). The oracle's goal at a step
//! is the goal the arm held when the step began plus the oracle's delta, limited as the
//! simulator limits it. Episodes that recorded the held goals use them; for older ones the
//! held goal is rebuilt from the labels, which is exact only where the labels were executed
//! (no noise injection, not a DAgger rollout). Episodes imported from a recording (a LeRobot
//! data set: the operator's or a policy's goals) keep their recorded targets: ACT learns those
//! as they are, gripper included, with no limit of the simulator applied to them.

use pfp_api::{ARM_JOINTS, Action, GRIPPER_CLOSED_RAD, GRIPPER_OPEN_RAD, MAX_GOAL_LEAD_RAD};
use pfp_dataset::Dataset;

use crate::folder::Stats;

/// Joints in the action (and in the state of [`StateLayout::Joints`]).
pub const JOINTS: usize = 6;

/// What ACT's `observation.state` holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StateLayout {
    /// The six joint positions (LeRobot's SO-101 layout).
    #[default]
    Joints,
    /// The six joint positions, then the arm's five joint velocities (deg/s): the 11-D
    /// proprioception the PFP family sees.
    Proprio,
}

impl StateLayout {
    /// Entries of the state.
    pub fn dim(self) -> usize {
        match self {
            Self::Joints => JOINTS,
            Self::Proprio => JOINTS + ARM_JOINTS,
        }
    }

    /// The layout with `dim` entries, if there is one.
    pub fn from_dim(dim: usize) -> Option<Self> {
        [Self::Joints, Self::Proprio]
            .into_iter()
            .find(|l| l.dim() == dim)
    }
}

/// The state and the goal of every sample of a data set.
#[derive(Debug, Clone)]
pub struct ActData {
    pub ds: Dataset,
    /// Per sample: the state, `state_dim` entries (joint positions in degrees, the gripper in
    /// percent, then for [`StateLayout::Proprio`] the arm's joint velocities in deg/s).
    pub state: Vec<f32>,
    pub state_dim: usize,
    /// Per sample: the goals after its action (degrees, gripper percent).
    pub goal: Vec<f32>,
    /// Per sample: one past the last sample of its episode.
    pub episode_end: Vec<usize>,
}

fn percent(rad: f64, (lo, hi): (f64, f64)) -> f32 {
    ((rad - lo) / (hi - lo) * 100.0) as f32
}

impl ActData {
    /// The states (in `layout`) and the oracle's goals of every sample of `ds`. `ranges_rad`
    /// are the joints' ranges in motor order: the arm's goals stay within them, and LeRobot's
    /// gripper percent spans the gripper's.
    pub fn new(ds: Dataset, ranges_rad: &[[f64; 2]; JOINTS], layout: StateLayout) -> Self {
        let gripper_range_rad = (ranges_rad[5][0], ranges_rad[5][1]);
        let n = ds.len();
        let sd = layout.dim();
        let mut state = vec![0.0f32; n * sd];
        let mut goal = vec![0.0f32; n * JOINTS];
        let mut episode_end = vec![0usize; n];
        for ep in ds.episodes() {
            let (first, steps) = (ep.first_sample, ep.header.steps);
            // The simulator starts each episode with the goals at the arm's joint positions.
            let mut g: [f64; ARM_JOINTS] = std::array::from_fn(|j| f64::from(ds.proprio(first)[j]));
            for i in first..first + steps {
                if let Some(held) = ds.goal(i) {
                    g = std::array::from_fn(|j| f64::from(held[j]));
                }
                let p = ds.proprio(i);
                let a = ds.action(i);
                let action = Action {
                    arm_delta_rad: std::array::from_fn(|j| a[j]),
                    close_gripper: a[ARM_JOINTS] > 0.5,
                }
                .clipped();
                for j in 0..ARM_JOINTS {
                    let q = f64::from(p[j]);
                    let [lo, hi] = ranges_rad[j];
                    g[j] = (g[j] + f64::from(action.arm_delta_rad[j]))
                        .clamp(q - MAX_GOAL_LEAD_RAD, q + MAX_GOAL_LEAD_RAD)
                        .clamp(lo, hi);
                    state[i * sd + j] = p[j].to_degrees();
                    goal[i * JOINTS + j] = g[j].to_degrees() as f32;
                }
                state[i * sd + 5] = percent(f64::from(p[10]), gripper_range_rad);
                if layout == StateLayout::Proprio {
                    for j in 0..ARM_JOINTS {
                        state[i * sd + JOINTS + j] = p[ARM_JOINTS + j].to_degrees();
                    }
                }
                let grip = if action.close_gripper {
                    GRIPPER_CLOSED_RAD
                } else {
                    GRIPPER_OPEN_RAD
                };
                goal[i * JOINTS + 5] = percent(grip, gripper_range_rad);
                if let Some(t) = ds.target(i) {
                    for j in 0..ARM_JOINTS {
                        goal[i * JOINTS + j] = t[j].to_degrees();
                    }
                    goal[i * JOINTS + 5] = percent(f64::from(t[5]), gripper_range_rad);
                }
                episode_end[i] = first + steps;
            }
        }
        Self {
            ds,
            state,
            state_dim: sd,
            goal,
            episode_end,
        }
    }

    /// Mean and standard deviation of the states and goals (deviations below 1e-3 raised to
    /// it, so that a constant entry normalises to zero, not to infinity).
    pub fn stats(&self) -> Stats {
        let ms = |v: &[f32], w: usize| {
            let n = (v.len() / w).max(1) as f64;
            let mut mean = vec![0.0f64; w];
            for row in v.chunks_exact(w) {
                for j in 0..w {
                    mean[j] += f64::from(row[j]) / n;
                }
            }
            let mut var = vec![0.0f64; w];
            for row in v.chunks_exact(w) {
                for j in 0..w {
                    var[j] += (f64::from(row[j]) - mean[j]).powi(2) / n;
                }
            }
            (
                mean.iter().map(|&m| m as f32).collect::<Vec<_>>(),
                var.iter()
                    .map(|&v| (v.sqrt() as f32).max(1e-3))
                    .collect::<Vec<_>>(),
            )
        };
        let (state_mean, state_std) = ms(&self.state, self.state_dim);
        let (action_mean, action_std) = ms(&self.goal, JOINTS);
        Stats {
            state_mean,
            state_std,
            action_mean,
            action_std,
        }
    }

    /// Sample `i`'s chunk of `k` goals (rows of [`JOINTS`]) and which are past the episode's
    /// end (those repeat the last goal, as LeRobot pads).
    pub fn chunk(&self, i: usize, k: usize) -> (Vec<f32>, Vec<bool>) {
        let end = self.episode_end[i];
        let mut goals = Vec::with_capacity(k * JOINTS);
        let mut pad = Vec::with_capacity(k);
        for t in 0..k {
            let j = (i + t).min(end - 1);
            goals.extend_from_slice(&self.goal[j * JOINTS..(j + 1) * JOINTS]);
            pad.push(i + t >= end);
        }
        (goals, pad)
    }
}
