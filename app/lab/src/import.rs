//! A recorded LeRobot v3.0 data set (the app's `pfp run --record` and GUI recordings, or a set
//! LeRobot's `lerobot-record` wrote) as training episodes, so that `pfp train` and adaptation
//! read it like the simulator's.
//!
//! It reads only what a recording of a real desk has: `observation.state`, `action`, one
//! camera's video and the frame rate. It never reads `observation.environment_state`, the
//! `sim/*` columns or anything else a simulator knows, so the episodes carry no scene-state
//! labels (trainers leave the state loss out for them).
//!
//! Per frame `t` (goals `g_t`: the recorded `action`, the six joint targets sent after the
//! frame; `q_t`: the recorded `observation.state`), in the policy's units (model radians, as the
//! deployment loop converts an arm's joints):
//! - image: the video frame decoded at its size, its centre square shrunk to 96 × 96 (what the
//!   deployment loop does to a camera frame);
//! - proprioception: `q_t`'s five arm joints, their velocities `(q_t − q_{t−1}) · fps` (0 at the
//!   first frame), the gripper;
//! - the PFP's action: the arm step `g_t − g_{t−1}` (from `q_0` at the first frame, where the
//!   loop starts with the goals at the joints), clipped to the largest step the policy may take
//!   (the clipped steps are counted), and "close" where the gripper goal is nearer closed than
//!   open ([`pfp_api::gripper_goal_closes`], the rule the loop applies to ACT's goals);
//! - the held goals `g_{t−1}` and the targets `g_t` themselves (ACT learns the targets as
//!   recorded, the gripper's continuous).
//!
//! The episodes are written into a cache folder named after the set and a fingerprint of its
//! metadata and of these options; episodes already there are kept, so an interrupted import
//! resumes, and a changed set or option imports afresh.

use std::hash::{Hash as _, Hasher as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use pfp_api::{ARM_JOINTS, IMAGE_SIDE, MAX_ARM_DELTA_RAD, gripper_goal_closes};
use pfp_dataset::{Episode, Step, file_name};
use pfp_deploy::joint_units::{DatasetUnits, UnitsFlag, dataset_units, gripper_range_rad};
use pfp_lerobot::{DatasetSummary, SO101_POSITION_NAMES};

/// Bumped when the conversion changes, so that older caches are not reused.
const IMPORT_VERSION: u32 = 1;
/// How far over the policy's largest step a recorded step may read and still count as within
/// it (degrees stored as f32 and converted back).
const STEP_TOLERANCE_RAD: f64 = 1e-5;
/// The domain name written into imported episodes.
pub const RECORDED_DOMAIN: &str = "recorded";

/// How to read a recorded set.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// The arm joints' units (`--units`): read from the set unless given.
    pub units: UnitsFlag,
    /// Half of each arm joint's calibrated range as a model angle, for sets in range units
    /// (the follower's calibration; without one, the simulator model's, as `pfp replay --sim`).
    pub half_spans_rad: [f64; ARM_JOINTS],
    /// The camera (`observation.images.<name>`, or just `<name>`) where the set has several.
    pub camera: Option<String>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            units: UnitsFlag::Auto,
            half_spans_rad: pfp_deploy::joint_units::model_half_spans_rad(),
            camera: None,
        }
    }
}

/// What an import made.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImportReport {
    /// The folder of training episodes.
    pub dir: PathBuf,
    pub episodes: usize,
    pub frames: usize,
    /// The set's frame rate: one PFP action per frame.
    pub fps: f64,
    /// Episodes converted by this call (the rest were in the cache already).
    pub converted: usize,
    /// Frames whose arm step was larger than the policy's largest, and so clipped in the
    /// PFP's action (ACT's targets keep them).
    pub clipped_steps: usize,
    /// The largest arm step of any frame, radians.
    pub largest_step_rad: f64,
    pub arm_units: &'static str,
    pub gripper_percent: bool,
    pub camera: String,
}

/// `dir` holds a LeRobot data set (its `meta/info.json`), not a folder of episode files.
pub fn is_lerobot_set(dir: &Path) -> bool {
    dir.join("meta/info.json").is_file()
}

/// The camera to read: the one asked for, else the set's only one.
fn pick_camera(
    summary: &DatasetSummary,
    asked: Option<&str>,
) -> anyhow::Result<(String, u32, u32)> {
    let cameras: Vec<_> = summary
        .features
        .iter()
        .filter(|f| f.dtype == "video")
        .collect();
    let names: Vec<&str> = cameras.iter().map(|f| f.key.as_str()).collect();
    let chosen = match asked {
        Some(a) => cameras
            .iter()
            .find(|f| f.key == a || f.key.strip_prefix("observation.images.") == Some(a))
            .with_context(|| format!("the data set has no camera `{a}` (it has {names:?})"))?,
        None => match cameras[..] {
            [only] => only,
            [] => anyhow::bail!("the data set has no camera video: a policy needs images"),
            _ => anyhow::bail!(
                "the data set has several cameras {names:?}: choose one with --camera"
            ),
        },
    };
    let [h, w, 3] = chosen.shape[..] else {
        anyhow::bail!(
            "`{}` is not [height, width, 3] (shape {:?})",
            chosen.key,
            chosen.shape
        );
    };
    Ok((chosen.key.clone(), w as u32, h as u32))
}

/// Checks that `key` is the SO-101's six joints.
fn check_names(summary_names: &[String], key: &str) -> anyhow::Result<()> {
    let expected: Vec<String> = SO101_POSITION_NAMES.iter().map(|n| n.to_string()).collect();
    anyhow::ensure!(
        summary_names == expected,
        "`{key}` holds {summary_names:?}, not the SO-101's six joints {expected:?}: only SO-101 \
         recordings can be read"
    );
    Ok(())
}

/// The cache folder for `set` under `cache_root`, named after the set and a fingerprint of its
/// metadata (info, episode table) and of the options.
fn cache_dir(set: &Path, cache_root: &Path, key: &str) -> anyhow::Result<PathBuf> {
    let mut h = std::hash::DefaultHasher::new();
    IMPORT_VERSION.hash(&mut h);
    key.hash(&mut h);
    let meta = set.join("meta");
    let mut files = vec![meta.join("info.json")];
    files.extend(pfp_lerobot::episode_table_files(set));
    for f in files {
        std::fs::read(&f)
            .with_context(|| format!("reading {}", f.display()))?
            .hash(&mut h);
    }
    let name: String = set
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("set")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Ok(cache_root.join(format!("{name}-{:016x}", h.finish())))
}

fn rows_rad(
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
fn count_steps(states: &[[f64; 6]], goals: &[[f64; 6]], report: &mut ImportReport) {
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
fn episode_from(
    states: &[[f64; 6]],
    goals: &[[f64; 6]],
    images: Vec<Vec<u8>>,
    fps: f64,
) -> anyhow::Result<Episode> {
    let mut ep = Episode {
        unlabelled: true,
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
            state: [f32::NAN; pfp_api::SCENE_STATE_DIM],
        })?;
        ep.goals.push(held.map(|v| v as f32));
        ep.targets.push(g.map(|v| v as f32));
    }
    Ok(ep)
}

/// Imports the recorded set at `set` into a cache folder under `cache_root`, calling
/// `progress(done, total)` after each episode. Fails, naming the reason, on a set whose
/// units cannot be told (`--units`), that is not an SO-101's, or that has no camera.
pub fn import_set(
    set: &Path,
    cache_root: &Path,
    opts: &ImportOptions,
    mut progress: impl FnMut(usize, usize),
) -> anyhow::Result<ImportReport> {
    let summary = pfp_lerobot::summarize(set)
        .with_context(|| format!("reading the data set {}", set.display()))?;
    let units = dataset_units(opts.units, set)?;
    let (camera, width, height) = pick_camera(&summary, opts.camera.as_deref())?;
    let key = format!(
        "{} {} {camera} {:?}",
        units.arm.name(),
        units.gripper_percent,
        opts.half_spans_rad.map(f64::to_bits)
    );
    let dir = cache_dir(set, cache_root, &key)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let vectors = pfp_lerobot::read_all_episode_vectors(set, &["action", "observation.state"])?;
    let mut report = ImportReport {
        dir: dir.clone(),
        episodes: 0,
        frames: 0,
        fps: summary.fps,
        converted: 0,
        clipped_steps: 0,
        largest_step_rad: 0.0,
        arm_units: units.arm.name(),
        gripper_percent: units.gripper_percent,
        camera: camera.clone(),
    };
    let total = summary.episodes.len();
    for (k, row) in summary.episodes.iter().enumerate() {
        let what = || format!("episode {} of {}", row.episode, set.display());
        let (_, v) = vectors
            .iter()
            .find(|(e, _)| *e == row.episode)
            .with_context(|| format!("{}: no frames", what()))?;
        let (action, state) = (&v[0], &v[1]);
        check_names(&action.names, "action")?;
        check_names(&state.names, "observation.state")?;
        let goals = rows_rad(&action.frames, "action", &units, &opts.half_spans_rad)?;
        let states = rows_rad(
            &state.frames,
            "observation.state",
            &units,
            &opts.half_spans_rad,
        )?;
        anyhow::ensure!(
            goals.len() == states.len() && !goals.is_empty(),
            "{}: {} actions but {} states",
            what(),
            goals.len(),
            states.len()
        );
        count_steps(&states, &goals, &mut report);
        // Episodes written before an interruption are complete (each is written atomically).
        if !dir.join(file_name(k)).is_file() {
            let video = row
                .videos
                .iter()
                .find(|v| v.key == camera)
                .with_context(|| format!("{}: no `{camera}` video", what()))?;
            let mut images = Vec::with_capacity(goals.len());
            pfp_lerobot::decode_frames(
                &set.join(&video.file),
                video.from_s,
                goals.len() as u64,
                (width, height),
                |f| {
                    images.push(pfp_camera::centre_square(
                        f,
                        width,
                        height,
                        IMAGE_SIDE as u32,
                    ))
                },
            )
            .with_context(what)?;
            let ep = episode_from(&states, &goals, images, summary.fps)?;
            ep.write(&dir, k, false, false, row.episode, RECORDED_DOMAIN)?;
            report.converted += 1;
        }
        report.episodes += 1;
        report.frames += goals.len();
        progress(k + 1, total);
    }
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(dir.join("import.json"), json)
        .with_context(|| format!("writing {}", dir.join("import.json").display()))?;
    Ok(report)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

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
        let ep = episode_from(&states, &goals, images, 30.0).unwrap();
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
