//! A recorded LeRobot v3.0 data set (the app's `pfp run --record` and GUI recordings, or a set
//! LeRobot's `lerobot-record` wrote) as training episodes, so that `pfp train` and adaptation
//! read it like the simulator's.
//!
//! It reads only what a recording of a real desk has: `observation.state`, `action`, one
//! camera's video and the frame rate. It never reads `observation.environment_state`, the
//! `sim/*` columns or anything else a simulator knows, so the episodes carry no scene-state
//! labels (trainers leave the state loss out for them), unless [`ImportOptions::hindsight`]
//! asks for the labels that the recorded joints give in hindsight ([`hindsight`]).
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
//! A set recorded with takeovers (its `intervention` feature, written by the deployment loop)
//! gives only the operator's segments, each run of frames the operator drove as an episode of
//! its own (HG-DAgger): the policy's own frames are not what the operator would have done. The
//! velocities and steps at a segment's first frame still come from the frame before it.
//!
//! The episodes are written into a cache folder named after the set and a fingerprint of its
//! metadata and of these options; episodes already there are kept, so an interrupted import
//! resumes, and a changed set or option imports afresh.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use pfp_api::{ARM_JOINTS, IMAGE_SIDE, SCENE_STATE_DIM};
use pfp_camera::centre_square;
use pfp_dataset::{Episode, file_name};
use pfp_deploy::INTERVENTION;
use pfp_deploy::joint_units::{DatasetUnits, UnitsFlag, dataset_units};
use pfp_lerobot::DatasetSummary;

mod convert;
pub mod hindsight;
mod set_files;

use convert::{check_names, count_steps, episode_from, rows_rad};
use hindsight::NoLabels;
use set_files::{cache_dir, pick_camera};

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
    /// Label the frames with the scene state that each episode's grasp and release show
    /// ([`hindsight`], `--hindsight-labels`).
    pub hindsight: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            units: UnitsFlag::Auto,
            half_spans_rad: pfp_deploy::joint_units::model_half_spans_rad(),
            camera: None,
            hindsight: false,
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
    /// A set with takeovers: the operator's segments were kept (`episodes` counts them) out of
    /// this many recorded frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recorded_frames: Option<usize>,
    /// With hindsight labels: how many recorded episodes got them, and why the others did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub labelled: Option<Labelled>,
}

/// The recorded episodes that got hindsight labels, and the reasons of those that did not.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Labelled {
    pub episodes: usize,
    pub no_grasp: usize,
    pub no_release: usize,
    pub empty_jaws: usize,
}

impl Labelled {
    fn count(&mut self, labels: &Result<Vec<[f32; SCENE_STATE_DIM]>, NoLabels>) {
        match labels {
            Ok(_) => self.episodes += 1,
            Err(NoLabels::NoGrasp) => self.no_grasp += 1,
            Err(NoLabels::NoRelease) => self.no_release += 1,
            Err(NoLabels::EmptyJaws) => self.empty_jaws += 1,
        }
    }
}

/// The grasp pose at each recorded frame, by the forward kinematics of its joints.
fn grasp_poses(kin: &mut pfp_sim::Env, states: &[[f64; 6]]) -> Vec<pfp_sim::GraspPose> {
    states
        .iter()
        .map(|q| kin.grasp_pose_at(std::array::from_fn(|j| q[j]), q[ARM_JOINTS]))
        .collect()
}

/// The runs of frames (start..end) where the operator drove.
fn operator_segments(intervention: &[Vec<f32>]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (t, v) in intervention.iter().enumerate() {
        let operator = v.first().is_some_and(|x| *x > 0.5);
        match (operator, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                out.push(s..t);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push(s..intervention.len());
    }
    out
}

/// Per episode of the set at `set` (summarised as `summary`) if it was recorded with
/// takeovers (`None` for a set without them): the episode's index, its takeovers and the frames
/// the operator drove.
pub fn takeover_counts(
    set: &Path,
    summary: &DatasetSummary,
) -> anyhow::Result<Option<Vec<(u64, usize, usize)>>> {
    if !summary.features.iter().any(|f| f.key == INTERVENTION) {
        return Ok(None);
    }
    let vectors = pfp_lerobot::read_all_episode_vectors(set, &[INTERVENTION])?;
    Ok(Some(
        vectors
            .iter()
            .map(|(e, v)| {
                let parts = operator_segments(&v[0].frames);
                (*e, parts.len(), parts.iter().map(|p| p.len()).sum())
            })
            .collect(),
    ))
}

/// `dir` holds a LeRobot data set (its `meta/info.json`), not a folder of episode files.
pub fn is_lerobot_set(dir: &Path) -> bool {
    dir.join("meta/info.json").is_file()
}

/// A recorded set opened for reading episodes in the policy's units.
struct Reader<'a> {
    set: &'a Path,
    summary: DatasetSummary,
    units: DatasetUnits,
    camera: (String, u32, u32),
    opts: &'a ImportOptions,
}

impl<'a> Reader<'a> {
    fn open(set: &'a Path, opts: &'a ImportOptions) -> anyhow::Result<Self> {
        let summary = pfp_lerobot::summarize(set)
            .with_context(|| format!("reading the data set {}", set.display()))?;
        let units = dataset_units(opts.units, set)?;
        let camera = pick_camera(&summary, opts.camera.as_deref())?;
        Ok(Self {
            set,
            summary,
            units,
            camera,
            opts,
        })
    }

    /// Episode `k`'s recorded states and goals (model radians), from its vectors.
    fn rows(&self, k: usize, v: &[pfp_lerobot::EpisodeVector]) -> anyhow::Result<Rows> {
        let what = format!(
            "episode {} of {}",
            self.summary.episodes[k].episode,
            self.set.display()
        );
        let (action, state) = (&v[0], &v[1]);
        check_names(&action.names, "action")?;
        check_names(&state.names, "observation.state")?;
        let spans = &self.opts.half_spans_rad;
        let goals = rows_rad(&action.frames, "action", &self.units, spans)?;
        let states = rows_rad(&state.frames, "observation.state", &self.units, spans)?;
        anyhow::ensure!(
            goals.len() == states.len() && !goals.is_empty(),
            "{what}: {} actions but {} states",
            goals.len(),
            states.len()
        );
        Ok(Rows { states, goals })
    }

    /// Episode `k` as training steps (its video decoded), with the state labels if given.
    fn episode(
        &self,
        k: usize,
        rows: &Rows,
        labels: Option<Vec<[f32; SCENE_STATE_DIM]>>,
    ) -> anyhow::Result<Episode> {
        let row = &self.summary.episodes[k];
        let what = || format!("episode {} of {}", row.episode, self.set.display());
        let (camera, width, height) = (&self.camera.0, self.camera.1, self.camera.2);
        let video = row
            .videos
            .iter()
            .find(|v| v.key == *camera)
            .with_context(|| format!("{}: no `{camera}` video", what()))?;
        let mut images = Vec::with_capacity(rows.goals.len());
        pfp_lerobot::decode_frames(
            &self.set.join(&video.file),
            video.from_s,
            rows.goals.len() as u64,
            (width, height),
            |f| images.push(centre_square(f, width, height, IMAGE_SIDE as u32)),
        )
        .with_context(what)?;
        episode_from(&rows.states, &rows.goals, images, self.summary.fps, labels)
    }
}

struct Rows {
    states: Vec<[f64; 6]>,
    goals: Vec<[f64; 6]>,
}

/// Episode `k` (its place in the episode table) of the recorded set at `set`, as the steps a
/// policy would have seen and done: for showing what a model believes about a recording.
pub fn recorded_episode(set: &Path, k: usize, opts: &ImportOptions) -> anyhow::Result<Episode> {
    let reader = Reader::open(set, opts)?;
    let row = reader
        .summary
        .episodes
        .get(k)
        .with_context(|| format!("{} has no episode {k}", set.display()))?;
    let v = pfp_lerobot::read_episode_vectors(set, row.episode, &["action", "observation.state"])?;
    reader.episode(k, &reader.rows(k, &v)?, None)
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
    let reader = Reader::open(set, opts)?;
    let (summary, units, camera) = (&reader.summary, reader.units, reader.camera.0.clone());
    let key = format!(
        "{} {} {camera} {:?}",
        units.arm.name(),
        units.gripper_percent,
        opts.half_spans_rad.map(f64::to_bits)
    );
    let takeovers = summary.features.iter().any(|f| f.key == INTERVENTION);
    let key = match (takeovers, opts.hindsight) {
        (false, false) => key,
        (t, h) => format!("{key} operator segments {t} hindsight {h}"),
    };
    let mut kin = match opts.hindsight {
        true => Some(pfp_sim::Env::new(&pfp_sim::SimPaths::under(
            &pfp_deploy::paths::repo_root(),
        ))?),
        false => None,
    };
    let dir = cache_dir(set, cache_root, &key)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut keys = vec!["action", "observation.state"];
    if takeovers {
        keys.push(INTERVENTION);
    }
    let vectors = pfp_lerobot::read_all_episode_vectors(set, &keys)?;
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
        camera,
        recorded_frames: takeovers.then_some(0),
        labelled: opts.hindsight.then(Labelled::default),
    };
    let total = summary.episodes.len();
    let mut written = 0;
    for (k, row) in summary.episodes.iter().enumerate() {
        let (_, v) = vectors
            .iter()
            .find(|(e, _)| *e == row.episode)
            .with_context(|| format!("episode {} of {}: no frames", row.episode, set.display()))?;
        let rows = reader.rows(k, v)?;
        count_steps(&rows.states, &rows.goals, &mut report);
        let labels = kin.as_mut().map(|kin| {
            let poses = grasp_poses(kin, &rows.states);
            hindsight::hindsight_states(&rows.states, &rows.goals, &poses)
        });
        if let (Some(l), Some(counts)) = (&labels, report.labelled.as_mut()) {
            counts.count(l);
        }
        let whole = 0..rows.goals.len();
        let parts = match v.get(2) {
            Some(i) => operator_segments(&i.frames),
            None => vec![whole],
        };
        // Episodes written before an interruption are complete (each is written atomically).
        let missing = (written..written + parts.len()).any(|n| !dir.join(file_name(n)).is_file());
        if missing {
            let ep = reader.episode(k, &rows, labels.and_then(Result::ok))?;
            for (n, part) in (written..).zip(&parts) {
                ep.slice(part.clone()).write(
                    &dir,
                    n,
                    false,
                    false,
                    row.episode,
                    RECORDED_DOMAIN,
                )?;
            }
            report.converted += 1;
        }
        written += parts.len();
        report.episodes += parts.len();
        report.frames += parts.iter().map(|p| p.len()).sum::<usize>();
        if let Some(f) = report.recorded_frames.as_mut() {
            *f += rows.goals.len();
        }
        progress(k + 1, total);
    }
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(dir.join("import.json"), json)
        .with_context(|| format!("writing {}", dir.join("import.json").display()))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_operators_segments_are_the_runs_of_frames_it_drove() {
        let frames: Vec<Vec<f32>> = [0., 1., 1., 0., 0., 1., 0., 1., 1.]
            .iter()
            .map(|v| vec![*v])
            .collect();
        assert_eq!(super::operator_segments(&frames), vec![1..3, 5..6, 7..9]);
        assert!(super::operator_segments(&[vec![0.0], vec![0.0]]).is_empty());
    }
}
