//! Reviewing a recorded data set: its episodes, flags computed from their actions (still,
//! jerky), success where the episode came from the simulator (replayed there), one episode's
//! joint states, actions and camera frames (decoded by ffmpeg, as the recorder encodes them,
//! and streamed: `review_frames`), and deleting the episodes marked for it.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use pfp_lerobot::{DatasetSummary, EpisodeSummaryRow, EpisodeVector};

pub use crate::review_frames::{BEHIND_FRAMES, FrameSource, FrameStream, WINDOW_FRAMES};

/// An episode whose every joint's action spans less than this never moved (degrees).
pub const STILL_RANGE_DEG: f32 = 2.0;
/// An episode with an action step larger than this between two frames jumped (degrees): a
/// teleoperation glitch or a dropped stretch of frames.
pub const JERK_STEP_DEG: f32 = 15.0;

/// What the actions of an episode say about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeFlags {
    /// The largest range of one joint's action over the episode, degrees.
    pub range_deg: f32,
    /// The largest change of one joint's action between two frames, degrees.
    pub max_step_deg: f32,
}

impl EpisodeFlags {
    pub fn of(actions: &[Vec<f32>]) -> Self {
        let joints = actions.first().map_or(0, Vec::len);
        let mut range_deg = 0.0f32;
        for j in 0..joints {
            let (lo, hi) = actions
                .iter()
                .filter_map(|a| a.get(j))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            range_deg = range_deg.max(hi - lo);
        }
        let max_step_deg = actions
            .windows(2)
            .flat_map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).abs()))
            .fold(0.0f32, f32::max);
        Self {
            range_deg,
            max_step_deg,
        }
    }

    pub fn still(&self) -> bool {
        self.range_deg < STILL_RANGE_DEG
    }

    pub fn jerky(&self) -> bool {
        self.max_step_deg > JERK_STEP_DEG
    }

    /// "still", "jerky", both or "" for the episode list.
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if self.still() {
            parts.push("still");
        }
        if self.jerky() {
            parts.push("jerky");
        }
        parts.join(", ")
    }
}

/// A recorded data set opened for review.
#[derive(Debug, Clone)]
pub struct ReviewSet {
    pub root: PathBuf,
    pub summary: DatasetSummary,
    /// Per episode, in episode order.
    pub flags: Vec<EpisodeFlags>,
    /// Per episode: whether it succeeds when its goals are replayed in the simulator from
    /// its recorded scene (`None`: not recorded in the simulator, no simulator here, or not
    /// replayed yet).
    pub success: Vec<Option<bool>>,
    /// Per episode, in episode order: its recorded actions.
    pub actions: Vec<pfp_lerobot::EpisodeActions>,
}

/// Replays recorded simulator episodes for their success, one simulator kept between them.
#[derive(Default)]
pub struct Replayer {
    env: Option<pfp_sim::Env>,
    /// The set's joints' units, read once.
    units: Option<pfp_deploy::joint_units::DatasetUnits>,
}

impl Replayer {
    /// Whether episode `k` of `set` succeeds when its goals are replayed in the simulator from
    /// its recorded scene (`None`: not recorded in the simulator, or no simulator here).
    pub fn success(&mut self, set: &ReviewSet, k: usize) -> Option<bool> {
        let origin = set.summary.episodes.get(k)?.sim.as_ref()?;
        if self.env.is_none() {
            let paths = pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root());
            self.env = paths
                .check()
                .ok()
                .and_then(|()| pfp_sim::Env::new(&paths).ok());
        }
        if self.units.is_none() {
            self.units = pfp_deploy::joint_units::dataset_units(Default::default(), &set.root).ok();
        }
        let units = self.units?;
        let spans = pfp_deploy::joint_units::model_half_spans_rad();
        let goals = crate::sim_replay::goals_rad(set.actions.get(k)?, units, &spans).ok()?;
        let replay = crate::sim_replay::replay_in_sim(self.env.as_mut()?, origin, &goals);
        replay.ok().map(|r| r.success)
    }
}

impl ReviewSet {
    /// Opens the data set at `root` and reads every episode's actions for its flags; success
    /// is left unknown (`None`) until [`Replayer::success`] fills it in.
    pub fn open_listed(root: &Path) -> anyhow::Result<Self> {
        let summary = pfp_lerobot::summarize(root)?;
        let mut all = pfp_lerobot::read_all_episode_vectors(root, &["action"])?.into_iter();
        let (mut flags, mut actions) = (Vec::new(), Vec::new());
        for e in &summary.episodes {
            let action = match all.next() {
                Some((episode, mut v)) if episode == e.episode => v.pop(),
                _ => None,
            }
            .with_context(|| format!("reading the actions of episode {}", e.episode))?;
            flags.push(EpisodeFlags::of(&action.frames));
            actions.push(pfp_lerobot::EpisodeActions {
                episode: e.episode,
                fps: summary.fps,
                names: action.names,
                frames: action.frames,
            });
        }
        let n = summary.episodes.len();
        Ok(Self {
            root: root.to_path_buf(),
            summary,
            flags,
            success: vec![None; n],
            actions,
        })
    }

    /// Opens the data set at `root`, reads every episode's actions for its flags and replays
    /// the simulator's episodes there for their success (a few ms per episode: no rendering).
    pub fn open(root: &Path) -> anyhow::Result<Self> {
        let mut set = Self::open_listed(root)?;
        let mut replayer = Replayer::default();
        for k in 0..set.success.len() {
            set.success[k] = replayer.success(&set, k);
        }
        Ok(set)
    }

    pub fn episode(&self, k: usize) -> Option<&EpisodeSummaryRow> {
        self.summary.episodes.get(k)
    }
}

/// One episode loaded for playing: joint states, actions and the first camera's frames
/// (streamed: [`FrameStream`]).
#[derive(Debug)]
pub struct LoadedEpisode {
    pub episode: u64,
    pub fps: f64,
    /// `observation.state` then `action`, where the set has them.
    pub vectors: Vec<EpisodeVector>,
    pub frames: Option<FrameStream>,
}

/// Frames wider than this are decoded scaled down.
pub const MAX_DECODE_WIDTH: u32 = 320;

impl LoadedEpisode {
    /// Loads episode `k` of `set`: its vectors, and where it has a camera, its frames start
    /// decoding on their own thread.
    pub fn load(set: &ReviewSet, k: usize) -> anyhow::Result<Self> {
        let row = set
            .episode(k)
            .with_context(|| format!("the data set has no episode {k}"))?;
        let keys: Vec<&str> = ["observation.state", "action"]
            .into_iter()
            .filter(|key| set.summary.features.iter().any(|f| f.key == *key))
            .collect();
        let vectors = pfp_lerobot::read_episode_vectors(&set.root, row.episode, &keys)?;
        let frames = match row.videos.first() {
            Some(video) => {
                let shape = set
                    .summary
                    .features
                    .iter()
                    .find(|f| f.key == video.key)
                    .map(|f| f.shape.clone())
                    .unwrap_or_default();
                let [h, w, _] = shape[..] else {
                    anyhow::bail!("`{}` has no [height, width, 3] shape", video.key);
                };
                let (width, height) = decoded_size(w as u32, h as u32);
                Some(FrameStream::open(FrameSource {
                    video: set.root.join(&video.file),
                    from_s: video.from_s,
                    fps: set.summary.fps,
                    len: row.frames,
                    width,
                    height,
                }))
            }
            None => None,
        };
        Ok(Self {
            episode: row.episode,
            fps: set.summary.fps,
            vectors,
            frames,
        })
    }

    pub fn len(&self) -> usize {
        self.vectors.first().map_or(0, |v| v.frames.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The decoded size of a `width × height` video: at most [`MAX_DECODE_WIDTH`] wide, even.
fn decoded_size(width: u32, height: u32) -> (u32, u32) {
    if width <= MAX_DECODE_WIDTH {
        return (width, height);
    }
    let h = (u64::from(height) * u64::from(MAX_DECODE_WIDTH) / u64::from(width)) as u32;
    (MAX_DECODE_WIDTH, (h / 2 * 2).max(2))
}

/// What the PFP-family model `model` (a file, as `--policy` takes it) believes about each frame
/// of episode `k` of the set at `root`: its predicted scene state per frame, from the frames and
/// joints as recorded (read as for training, [`crate::import`]).
pub fn episode_beliefs(
    model: &str,
    root: &Path,
    k: usize,
) -> anyhow::Result<Vec<Option<pfp_api::SceneState>>> {
    let choice = pfp_deploy::policy::PolicyChoice::parse(model)?;
    let mut policy = pfp_deploy::policy::load_policy(&choice)?
        .with_context(|| format!("`{model}` is not a model file"))?;
    let episode = crate::import::recorded_episode(root, k, &Default::default())?;
    policy.reset();
    episode
        .steps
        .into_iter()
        .map(|s| {
            let observation = pfp_api::Observation {
                image: s.image,
                proprio: s.proprio,
            };
            Ok(policy.act(&observation)?.1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_tell_still_and_jerky_episodes() {
        let still: Vec<Vec<f32>> = (0..30).map(|t| vec![10.0 + t as f32 * 0.05; 6]).collect();
        let f = EpisodeFlags::of(&still);
        assert!(f.still() && !f.jerky(), "{f:?}");
        let smooth: Vec<Vec<f32>> = (0..30).map(|t| vec![t as f32 * 2.0; 6]).collect();
        let f = EpisodeFlags::of(&smooth);
        assert!(!f.still() && !f.jerky(), "{f:?}");
        let mut jump = smooth.clone();
        jump[15][2] += 40.0;
        let f = EpisodeFlags::of(&jump);
        assert!(f.jerky() && f.label() == "jerky", "{f:?}");
        assert_eq!(EpisodeFlags::of(&[]).label(), "still");
    }

    #[test]
    fn wide_videos_decode_scaled_to_an_even_size() {
        assert_eq!(decoded_size(96, 96), (96, 96));
        assert_eq!(decoded_size(640, 480), (320, 240));
        assert_eq!(decoded_size(1280, 721), (320, 180));
    }
}
