//! Scene-state labels that a recording of a pick and place gives in hindsight, from the arm's
//! own joints alone (`--hindsight-labels`): where the gripper closed on the cube is where the
//! cube lay, and where it opened again is where the target is.
//!
//! Per episode, with `p_t` the grasp point that the forward kinematics of the recorded joints
//! `q_t` put between the fingertips (the simulator's model of the SO-101):
//! - the grasp is the first run of at least [`MIN_CLOSED_FRAMES`] frames whose gripper goal
//!   closes, after a frame whose goal opens; the jaws are on the cube at the first frame of the
//!   run where the gripper joint, having closed by [`MIN_CLOSING_RAD`], stops closing (it
//!   closes less than [`STALL_RAD`] more by the next frame), at `k`; the release `r` is the
//!   first frame after the run, whose goal opens (it still holds the cube: the goal comes after
//!   the frame);
//! - the cube lies where the closing jaw pushed it from until `k`, [`CUBE_BEFORE_GRASP_M`] from
//!   `p_k` in the gripper's frame; it moves with the grasp point from `k` to `r` (held), and
//!   lies at `p_r` after `r`, at the height it lay at before;
//! - the target is `p_r` on the table (height 0);
//! - the rest of the state follows from these and `p_t` ([`SceneState::from_positions`]).
//!
//! Frames before a shorter closing that came before the grasp (a missed try, which may have
//! pushed the cube) get no labels (NaN, as a recording without labels).
//!
//! An episode without such a grasp and release, or whose gripper closes fully while it holds
//! the cube (nothing in its jaws: a missed grasp or a dropped cube), gets no labels. The labels
//! are what an operator's demonstration shows, not the simulator's truth: the held cube's centre
//! is taken to be the grasp point, and the target to be where the cube was let go.

use pfp_api::{ARM_JOINTS, GRIPPER_CLOSED_RAD, SCENE_STATE_DIM, SceneState, gripper_goal_closes};
use pfp_sim::GraspPose;

/// Where the cube lay before the jaws closed on it, relative to the grasp point once they are
/// on it, in the gripper site's frame (metres): the closing jaw pushes the cube against the
/// fixed one. The median over 40 oracle grasps in `train` (`measured_offsets` below).
pub const CUBE_BEFORE_GRASP_M: [f64; 3] = [0.0055, 0.0009, 0.0034];
/// Fewest frames of a closed gripper goal that count as a grasp (shorter runs are flickers).
pub const MIN_CLOSED_FRAMES: usize = 10;
/// A gripper joint closing less than this in one frame (radians) has stopped closing.
pub const STALL_RAD: f64 = 0.005;
/// The gripper joint must have closed by at least this much (radians) before it counts as
/// stopped on the cube (a servo answers its goal a frame or two late).
pub const MIN_CLOSING_RAD: f64 = 0.1;
/// A gripper joint this near its "close" command (radians) holds nothing between its jaws.
pub const EMPTY_MARGIN_RAD: f64 = 0.05;

/// Why an episode got no labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoLabels {
    /// No closed run of [`MIN_CLOSED_FRAMES`] after an open frame.
    NoGrasp,
    /// The gripper never opened again after the grasp.
    NoRelease,
    /// The gripper closed fully: nothing was between its jaws.
    EmptyJaws,
}

/// The state labels of one episode's frames, from its recorded joints `states` (model radians,
/// the gripper last), its goals `goals` and the grasp pose at each frame `poses`.
pub fn hindsight_states(
    states: &[[f64; 6]],
    goals: &[[f64; 6]],
    poses: &[GraspPose],
) -> Result<Vec<[f32; SCENE_STATE_DIM]>, NoLabels> {
    let n = goals.len().min(states.len()).min(poses.len());
    let points: Vec<[f64; 3]> = poses.iter().map(|p| p.point).collect();
    let closes: Vec<bool> = goals[..n]
        .iter()
        .map(|g| gripper_goal_closes(g[ARM_JOINTS]))
        .collect();
    let (start, release) = grasp_run(&closes)?;
    let gripper = |t: usize| states[t][ARM_JOINTS];
    let on_cube = (start..release - 1)
        .find(|&t| {
            gripper(start) - gripper(t) > MIN_CLOSING_RAD && gripper(t + 1) > gripper(t) - STALL_RAD
        })
        .ok_or(NoLabels::EmptyJaws)?;
    if (on_cube..release).any(|t| gripper(t) < GRIPPER_CLOSED_RAD + EMPTY_MARGIN_RAD) {
        return Err(NoLabels::EmptyJaws);
    }
    // The frame whose goal opens the gripper still holds the cube (the goal comes after it).
    let held = on_cube..=release;
    // Where the cube lay: where the closing jaws pushed it from, in the gripper's frame.
    let grasped = in_world(&poses[on_cube], CUBE_BEFORE_GRASP_M);
    let placed = points[release];
    let rest = [placed[0], placed[1], grasped[2]];
    let target = [placed[0] as f32, placed[1] as f32, 0.0];
    // A shorter closing before the grasp (a missed try) may have pushed the cube: where it lay
    // before that is not known.
    let known_from = (0..start).rev().find(|&t| closes[t]).map_or(0, |t| t + 1);
    Ok((0..n)
        .map(|t| {
            if t < known_from {
                return [f32::NAN; SCENE_STATE_DIM];
            }
            let cube = match t {
                t if t < on_cube => grasped,
                t if t <= release => points[t],
                _ => rest,
            };
            SceneState::from_positions(f32s(cube), target, f32s(points[t]), held.contains(&t)).0
        })
        .collect())
}

/// The first run of closed goals at least [`MIN_CLOSED_FRAMES`] long that follows an open
/// goal: its first frame and the first open one after it.
fn grasp_run(closes: &[bool]) -> Result<(usize, usize), NoLabels> {
    let mut t = 1;
    while t < closes.len() {
        if closes[t] && !closes[t - 1] {
            let end = (t..closes.len()).find(|&u| !closes[u]);
            let len = end.unwrap_or(closes.len()) - t;
            if len >= MIN_CLOSED_FRAMES {
                return end.map(|e| (t, e)).ok_or(NoLabels::NoRelease);
            }
            t += len;
        }
        t += 1;
    }
    Err(NoLabels::NoGrasp)
}

/// The point at `local` in the gripper site's frame of `pose`, world frame.
fn in_world(pose: &GraspPose, local: [f64; 3]) -> [f64; 3] {
    let r = pose.rot;
    std::array::from_fn(|i| {
        pose.point[i] + r[3 * i] * local[0] + r[3 * i + 1] * local[1] + r[3 * i + 2] * local[2]
    })
}

fn f32s(p: [f64; 3]) -> [f32; 3] {
    p.map(|v| v as f32)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    type Recorded = (Vec<[f64; 6]>, Vec<[f64; 6]>, Vec<GraspPose>);

    /// An episode of 40 frames: open until 10, a flicker at 12, closed 15..30 (the jaws on the
    /// cube from 18), open again from 30; the grasp point moves 1 cm in x per frame, and the
    /// gripper's frame is turned a quarter about z (its x is the world's y).
    fn episode() -> Recorded {
        let mut states = Vec::new();
        let mut goals = Vec::new();
        let mut points = Vec::new();
        for t in 0..40 {
            let close = t == 12 || (15..30).contains(&t);
            let grip = match t {
                t if t <= 15 || t >= 31 => 0.7,
                16 => 0.5,
                17 => 0.3,
                t if t < 31 => 0.1,
                _ => unreachable!(),
            };
            states.push([0.0, 0.0, 0.0, 0.0, 0.0, grip]);
            goals.push([0.0, 0.0, 0.0, 0.0, 0.0, if close { -0.17 } else { 0.7 }]);
            points.push(GraspPose {
                point: [0.01 * t as f64, 0.1, 0.02 + 0.001 * t as f64],
                rot: [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            });
        }
        (states, goals, points)
    }

    #[test]
    fn the_cube_lies_where_the_jaws_closed_and_the_target_where_they_opened() {
        let (states, goals, points) = episode();
        let labels = hindsight_states(&states, &goals, &points).unwrap();
        assert_eq!(labels.len(), 40);
        let at = |t: usize| SceneState(labels[t]);
        // The flicker at 12 may have pushed the cube: no labels up to it.
        assert!(labels[..13].iter().all(|l| l.iter().all(|v| v.is_nan())));
        // Before the jaws are on the cube (frame 18): the cube where they pushed it from, off
        // frame 18's grasp point in the gripper's frame.
        let [ox, oy, oz] = CUBE_BEFORE_GRASP_M;
        let before = [0.18 - oy, 0.1 + ox, 0.038 + oz].map(|v| v as f32);
        let near = |a: [f32; 3], b: [f32; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-6);
        for t in [13, 17] {
            assert!(near(at(t).cube_pos(), before), "frame {t}");
            assert_eq!(at(t).grasp(), 0.0);
        }
        // Held from 18 to 30 (whose goal opens): the cube is the grasp point.
        assert_eq!(at(25).cube_pos(), f32s(points[25].point));
        assert_eq!(
            (at(18).grasp(), at(30).grasp(), at(31).grasp()),
            (1.0, 1.0, 0.0)
        );
        // After the release at 30: where it was let go, at the height it lay at before.
        assert!(near(at(35).cube_pos(), [0.3, 0.1, before[2]]));
        assert_eq!(at(13).target_pos(), [0.3, 0.1, 0.0]);
        // The derived entries: the grasp point minus the cube, and the distance.
        let d = at(13).ee_minus_cube();
        assert!((d[0] - (0.13 - before[0])).abs() < 1e-6);
        assert!((at(13).0[12] - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()).abs() < 1e-6);
    }

    #[test]
    fn an_episode_without_a_grasp_and_a_release_or_with_empty_jaws_gets_none() {
        let (states, goals, points) = episode();
        let open: Vec<[f64; 6]> = goals.iter().map(|g| [g[0], 0., 0., 0., 0., 0.7]).collect();
        assert_eq!(
            hindsight_states(&states, &open, &points),
            Err(NoLabels::NoGrasp)
        );
        assert_eq!(
            hindsight_states(&states[..25], &goals[..25], &points[..25]),
            Err(NoLabels::NoRelease)
        );
        let mut empty = states.clone();
        for s in &mut empty[18..30] {
            s[5] = GRIPPER_CLOSED_RAD + 0.01;
        }
        assert_eq!(
            hindsight_states(&empty, &goals, &points),
            Err(NoLabels::EmptyJaws)
        );
    }
}

/// The labels against the simulator's truth, on oracle episodes recorded as a recording does
/// (the joints before each step, the goals after it).
#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod against_the_simulator {
    use super::*;
    use pfp_sim::{Env, Oracle, SimPaths};

    struct Recorded {
        states: Vec<[f64; 6]>,
        goals: Vec<[f64; 6]>,
        poses: Vec<GraspPose>,
        truth: Vec<SceneState>,
    }

    fn envs() -> (Env, Env) {
        let paths = SimPaths::under(&pfp_deploy::paths::repo_root());
        (Env::new(&paths).unwrap(), Env::new(&paths).unwrap())
    }

    /// One oracle episode of `domain`, and the grasp poses `kin` gives for its joints.
    fn oracle_episode(env: &mut Env, kin: &mut Env, seed: u64, domain: &str) -> Recorded {
        env.reset(seed, domain).unwrap();
        let (mut states, mut goals, mut truth) = (Vec::new(), Vec::new(), Vec::new());
        loop {
            let q = env.arm_qpos();
            states.push([q[0], q[1], q[2], q[3], q[4], env.gripper_qpos()]);
            truth.push(env.scene_state());
            let (action, _, _) = Oracle.act(env);
            let status = env.step(action);
            let g = env.arm_goal();
            goals.push([g[0], g[1], g[2], g[3], g[4], env.gripper_command_rad()]);
            if status.done {
                assert!(status.success, "seed {seed}");
                break;
            }
        }
        let poses = states
            .iter()
            .map(|q| kin.grasp_pose_at([q[0], q[1], q[2], q[3], q[4]], q[5]))
            .collect();
        Recorded {
            states,
            goals,
            poses,
            truth,
        }
    }

    /// `world` in the gripper site's frame of `pose`.
    fn in_site(pose: &GraspPose, world: [f32; 3]) -> [f64; 3] {
        let (r, g) = (pose.rot, pose.point);
        let d: [f64; 3] = std::array::from_fn(|i| f64::from(world[i]) - g[i]);
        std::array::from_fn(|j| r[j] * d[0] + r[3 + j] * d[1] + r[6 + j] * d[2])
    }

    #[test]
    fn the_cube_before_the_grasp_is_where_the_median_oracle_grasp_in_train_puts_it() {
        let (mut env, mut kin) = envs();
        let mut offsets: [Vec<f64>; 3] = Default::default();
        for seed in 0..40 {
            let r = oracle_episode(&mut env, &mut kin, 5_000_000 + seed, "train");
            let Ok(labels) = hindsight_states(&r.states, &r.goals, &r.poses) else {
                continue;
            };
            let Some(k) = labels.iter().position(|l| l[14] == 1.0) else {
                continue;
            };
            let first = labels.iter().position(|l| !l[0].is_nan()).unwrap();
            let o = in_site(&r.poses[k], r.truth[first].cube_pos());
            for (v, x) in offsets.iter_mut().zip(o) {
                v.push(x);
            }
        }
        assert!(
            offsets[0].len() >= 35,
            "{} grasps labelled",
            offsets[0].len()
        );
        for (axis, v) in offsets.iter_mut().enumerate() {
            v.sort_by(f64::total_cmp);
            let median = v[v.len() / 2];
            assert!(
                (median - CUBE_BEFORE_GRASP_M[axis]).abs() < 0.001,
                "axis {axis}: median {median:.4} m"
            );
        }
    }

    #[test]
    fn the_labels_are_within_a_few_mm_of_the_truth_on_oracle_episodes_of_the_stand_in() {
        let (mut env, mut kin) = envs();
        let (mut cube_mm, mut target_mm, mut frames, mut grasp_agree) = (0.0, 0.0, 0, 0);
        for seed in 0..8 {
            let r = oracle_episode(&mut env, &mut kin, 9_100_000 + seed, "real");
            let labels = hindsight_states(&r.states, &r.goals, &r.poses).unwrap();
            for (l, t) in labels.iter().zip(&r.truth) {
                if l[0].is_nan() {
                    continue;
                }
                let l = SceneState(*l);
                let d = |a: [f32; 3], b: [f32; 3]| {
                    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>().sqrt() * 1e3
                };
                cube_mm += d(l.cube_pos(), t.cube_pos());
                target_mm += d(l.target_pos(), t.target_pos());
                grasp_agree += usize::from(l.grasp() == t.grasp());
                frames += 1;
            }
        }
        let n = frames as f32;
        let (cube_mm, target_mm) = (cube_mm / n, target_mm / n);
        let agree = grasp_agree as f32 / n;
        eprintln!(
            "{frames} frames: cube {cube_mm:.1} mm, target {target_mm:.1} mm, grasp {agree:.3}"
        );
        assert!(cube_mm < 6.0 && target_mm < 8.0 && agree > 0.97);
        assert!(frames > 500, "only {frames} frames labelled");
    }
}
