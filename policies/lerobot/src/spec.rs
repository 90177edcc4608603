//! What a data set holds: its rate, robot, vector features and cameras.

use crate::error::{LeRobotError, Result};

/// LeRobot's dataset format version written here.
pub const CODEBASE_VERSION: &str = "v3.0";

/// Files per chunk folder, as LeRobot writes.
pub const CHUNKS_SIZE: u64 = 1000;

/// The SO-101's six motors as LeRobot names their position features.
pub const SO101_POSITION_NAMES: [&str; 6] = [
    "shoulder_pan.pos",
    "shoulder_lift.pos",
    "elbow_flex.pos",
    "wrist_flex.pos",
    "wrist_roll.pos",
    "gripper.pos",
];

/// A float32 vector per frame (`action`, `observation.state`, extras).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VectorFeature {
    pub key: String,
    /// One name per entry; the length is the vector's length.
    pub names: Vec<String>,
}

impl VectorFeature {
    pub fn new(key: &str, names: &[&str]) -> Self {
        Self {
            key: key.to_string(),
            names: names.iter().map(|n| n.to_string()).collect(),
        }
    }

    pub fn dim(&self) -> usize {
        self.names.len()
    }
}

/// A camera stored as video, `observation.images.<name>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraFeature {
    /// The full feature key, `observation.images.<name>`.
    pub key: String,
    pub width: u32,
    pub height: u32,
}

impl CameraFeature {
    pub fn new(name: &str, width: u32, height: u32) -> Self {
        Self {
            key: format!("observation.images.{name}"),
            width,
            height,
        }
    }

    /// Bytes of one RGB8 frame.
    pub fn frame_bytes(&self) -> usize {
        self.width as usize * self.height as usize * 3
    }
}

/// Video codec of the camera streams (through the ffmpeg command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VideoCodec {
    /// H.264 (`libx264`): cheap to encode live; LeRobot decodes it.
    #[default]
    H264,
    /// AV1 (`libsvtav1`), LeRobot's own default: smaller files, more CPU.
    Av1,
}

impl VideoCodec {
    /// The codec name as `info.json` and ffprobe report it.
    pub fn name(self) -> &'static str {
        match self {
            Self::H264 => "h264",
            Self::Av1 => "av1",
        }
    }

    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "h264" => Ok(Self::H264),
            "av1" => Ok(Self::Av1),
            other => Err(LeRobotError::Spec(format!(
                "unknown video codec `{other}`: use h264 or av1"
            ))),
        }
    }
}

/// How large a data file and a video file may grow before the next episode starts a new
/// one (LeRobot's `data_files_size_in_mb` / `video_files_size_in_mb`). Episodes are packed
/// many to a file up to these sizes; 0 gives every episode its own files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileLimits {
    pub data_bytes: u64,
    pub video_bytes: u64,
}

/// LeRobot's defaults: 100 MB of frames, 200 MB of video per file (MB as LeRobot counts them,
/// 2^20 bytes).
impl Default for FileLimits {
    fn default() -> Self {
        Self {
            data_bytes: 100 << 20,
            video_bytes: 200 << 20,
        }
    }
}

/// Where a simulator episode came from: its domain and seed, enough to reset the simulator to
/// the same scene (kept in the episode table as `sim/domain` and `sim/seed`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SimOrigin {
    pub domain: String,
    pub seed: u64,
}

/// Everything fixed for the life of a data set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DatasetSpec {
    /// Frames per second of data and video.
    pub fps: u32,
    /// e.g. `so101_follower`.
    pub robot_type: String,
    /// Float32 vectors; must include `action` and `observation.state`.
    pub vectors: Vec<VectorFeature>,
    pub cameras: Vec<CameraFeature>,
    pub codec: VideoCodec,
    /// File sizes up to which episodes are packed (a set being resumed keeps its own).
    pub limits: FileLimits,
}

/// The per-frame capture time this recorder adds beside LeRobot's nominal `timestamp`:
/// seconds since the episode's first frame, as measured.
pub const CAPTURE_TIME: &str = "capture_time_s";

/// Keys LeRobot adds to every frame itself.
pub(crate) const RESERVED_KEYS: [&str; 6] = [
    CAPTURE_TIME,
    "timestamp",
    "frame_index",
    "episode_index",
    "index",
    "task_index",
];

impl DatasetSpec {
    /// An SO-101 data set: `observation.state` and `action` with the six position names.
    pub fn so101(fps: u32, cameras: Vec<CameraFeature>) -> Self {
        Self {
            fps,
            robot_type: "so101_follower".to_string(),
            vectors: vec![
                VectorFeature::new("action", &SO101_POSITION_NAMES),
                VectorFeature::new("observation.state", &SO101_POSITION_NAMES),
            ],
            cameras,
            codec: VideoCodec::default(),
            limits: FileLimits::default(),
        }
    }

    /// Checks what ffmpeg and LeRobot need: a positive rate, unique keys, even frame sizes.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(LeRobotError::Spec(m));
        if self.fps == 0 || self.fps > 1000 {
            return bad(format!("fps must be in 1..=1000, not {}", self.fps));
        }
        for required in ["action", "observation.state"] {
            if !self.vectors.iter().any(|v| v.key == required) {
                return bad(format!("the `{required}` feature is missing"));
            }
        }
        let mut keys: Vec<&str> = self.vectors.iter().map(|v| v.key.as_str()).collect();
        keys.extend(self.cameras.iter().map(|c| c.key.as_str()));
        for (i, key) in keys.iter().enumerate() {
            if key.is_empty() || key.contains('/') || RESERVED_KEYS.contains(key) {
                return bad(format!(
                    "feature key `{key}` is empty, has a `/` or is reserved"
                ));
            }
            if keys[..i].contains(key) {
                return bad(format!("feature key `{key}` appears twice"));
            }
        }
        for v in &self.vectors {
            if v.names.is_empty() {
                return bad(format!("`{}` has no entries", v.key));
            }
        }
        for c in &self.cameras {
            if c.width < 2 || c.height < 2 || c.width % 2 == 1 || c.height % 2 == 1 {
                return bad(format!(
                    "camera `{}` is {}x{}: yuv420p video needs even width and height",
                    c.key, c.width, c.height
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_problem() {
        let ok = DatasetSpec::so101(30, vec![CameraFeature::new("front", 64, 48)]);
        assert!(ok.validate().is_ok());
        let mut odd = ok.clone();
        odd.cameras[0].width = 63;
        assert!(odd.validate().unwrap_err().to_string().contains("even"));
        let mut dup = ok.clone();
        dup.vectors.push(VectorFeature::new("action", &["a"]));
        assert!(dup.validate().unwrap_err().to_string().contains("twice"));
        let mut reserved = ok.clone();
        reserved
            .vectors
            .push(VectorFeature::new("timestamp", &["t"]));
        assert!(reserved.validate().is_err());
        let mut no_action = ok;
        no_action.vectors.remove(0);
        assert!(
            no_action
                .validate()
                .unwrap_err()
                .to_string()
                .contains("action")
        );
    }
}
