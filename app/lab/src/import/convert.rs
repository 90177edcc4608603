//! The conversion of recorded rows into the policy's units and training steps (see the
//! module above for the rules).

use pfp_api::{ARM_JOINTS, MAX_ARM_DELTA_RAD, SCENE_STATE_DIM, gripper_goal_closes};
use pfp_dataset::{Episode, Step};
use pfp_deploy::joint_units::{DatasetUnits, gripper_range_rad};
use pfp_lerobot::SO101_POSITION_NAMES;

use super::{ImportReport, STEP_TOLERANCE_RAD};

/// Checks that `key` is the SO-101's six joints.
pub(super) fn check_names(summary_names: &[String], key: &str) -> anyhow::Result<()> {
    let expected: Vec<String> = SO101_POSITION_NAMES.iter().map(|n| n.to_string()).collect();
    anyhow::ensure!(
        summary_names == expected,
        "`{key}` holds {summary_names:?}, not the SO-101's six joints {expected:?}: only SO-101 \
         recordings can be read"
    );
    Ok(())
}

pub(super) fn rows_rad(
    rows: &[Vec<f32>],
    key: &str,
    units: &DatasetUnits,
    half_spans: &[f64; ARM_JOINTS],
) -> anyhow::Result<Vec<[f64; 6]>> {
    rows.iter()
        .enumerate()
        .map(|(t, row)| {
            anyhow::ensure!(
                row.len() == 6 && row.iter().all(|v| v.is_finite()),
                "frame {t} of `{key}` is not six finite values"
            );
            Ok(units.to_model_rad(row, half_spans, gripper_range_rad()))
        })
        .collect()
}

/// Counts the frames whose arm step is larger than the policy's largest.
pub(super) fn count_steps(states: &[[f64; 6]], goals: &[[f64; 6]], report: &mut ImportReport) {
    for t in 0..goals.len() {
        let held = if t == 0 { states[0] } else { goals[t - 1] };
        let largest = (0..ARM_JOINTS)
            .map(|j| (goals[t][j] - held[j]).abs())
            .fold(0.0, f64::max);
        report.largest_step_rad = report.largest_step_rad.max(largest);
        // Recorded degrees are f32: a step of exactly the largest reads back a little over.
        if largest > f64::from(MAX_ARM_DELTA_RAD) + STEP_TOLERANCE_RAD {
            report.clipped_steps += 1;
        }
    }
}

/// One episode's steps from its recorded rows and decoded 96 × 96 images.
pub(super) fn episode_from(
    states: &[[f64; 6]],
    goals: &[[f64; 6]],
    images: Vec<Vec<u8>>,
    fps: f64,
    labels: Option<Vec<[f32; SCENE_STATE_DIM]>>,
) -> anyhow::Result<Episode> {
    let mut ep = Episode {
        unlabelled: labels.is_none(),
        ..Episode::default()
    };
    let arm = |v: &[f64; 6]| -> [f64; ARM_JOINTS] { std::array::from_fn(|j| v[j]) };
    for (t, image) in images.into_iter().enumerate() {
        let (q, g) = (states[t], goals[t]);
        let before = if t == 0 { q } else { states[t - 1] };
        let velocity: [f64; ARM_JOINTS] = std::array::from_fn(|j| (q[j] - before[j]) * fps);
        let held = if t == 0 { arm(&q) } else { arm(&goals[t - 1]) };
        let mut action = [0.0f32; 6];
        for j in 0..ARM_JOINTS {
            action[j] = ((g[j] - held[j]) as f32).clamp(-MAX_ARM_DELTA_RAD, MAX_ARM_DELTA_RAD);
        }
        action[ARM_JOINTS] = if gripper_goal_closes(g[ARM_JOINTS]) {
            1.0
        } else {
            0.0
        };
        ep.push(Step {
            image,
            proprio: pfp_api::proprio(arm(&q), velocity, q[ARM_JOINTS]),
            action,
            state: labels
                .as_ref()
                .and_then(|l| l.get(t).copied())
                .unwrap_or([f32::NAN; SCENE_STATE_DIM]),
        })?;
        ep.goals.push(held.map(|v| v as f32));
        ep.targets.push(g.map(|v| v as f32));
    }
    Ok(ep)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use pfp_api::IMAGE_SIDE;
    use std::path::PathBuf;

    fn report() -> ImportReport {
        ImportReport {
            dir: PathBuf::new(),
            episodes: 0,
            frames: 0,
            fps: 30.0,
            converted: 0,
            clipped_steps: 0,
            largest_step_rad: 0.0,
            arm_units: "degrees",
            gripper_percent: false,
            camera: String::new(),
            recorded_frames: None,
            labelled: None,
        }
    }

    #[test]
    fn actions_are_the_steps_between_recorded_goals() {
        let q0 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.7];
        let states = [
            q0,
            [0.11, 0.2, 0.3, 0.4, 0.5, 0.7],
            [0.12, 0.2, 0.3, 0.4, 0.5, 0.0],
        ];
        let goals = [
            [0.12, 0.2, 0.3, 0.4, 0.5, 0.7],
            [0.14, 0.2, 0.3, 0.4, 0.5, -0.1],
            [0.34, 0.2, 0.3, 0.4, 0.5, -0.1],
        ];
        let images = vec![vec![7u8; IMAGE_SIDE * IMAGE_SIDE * 3]; 3];
        let mut r = report();
        count_steps(&states, &goals, &mut r);
        let ep = episode_from(&states, &goals, images, 30.0, None).unwrap();
        assert!(ep.unlabelled && ep.steps[0].state.iter().all(|v| v.is_nan()));
        // From q_0, then from the goal before.
        assert!((ep.steps[0].action[0] - 0.02).abs() < 1e-6);
        assert!((ep.steps[1].action[0] - 0.02).abs() < 1e-6);
        // 0.2 rad in one frame is more than the policy's largest step.
        assert_eq!(ep.steps[2].action[0], MAX_ARM_DELTA_RAD);
        assert_eq!(
            (r.clipped_steps, (r.largest_step_rad * 100.0).round()),
            (1, 20.0)
        );
        // Gripper: open at 0.7, "close" at −0.1.
        assert_eq!([ep.steps[0].action[5], ep.steps[1].action[5]], [0.0, 1.0]);
        // Velocity by finite difference: 0.01 rad per frame at 30 fps.
        assert_eq!(ep.steps[0].proprio[5], 0.0);
        assert!((ep.steps[1].proprio[5] - 0.3).abs() < 1e-5);
        assert!(
            (ep.steps[2].proprio[10] - 0.0).abs() < 1e-7,
            "the gripper is last"
        );
        assert_eq!(ep.goals[1][0], 0.12);
        assert_eq!(ep.targets[2][0], 0.34);
        assert_eq!(ep.targets[1][5], -0.1);
    }
}
