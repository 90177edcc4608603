//! Recording the loop's episodes as a LeRobot v3.0 data set (`pfp-lerobot`): per recorded
//! tick the joint positions as `observation.state`, the goals just sent as `action` (both in
//! degrees, arm joints then gripper), the frame as video and, where the source knows it, the
//! true scene state as `observation.environment_state`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use pfp_api::SCENE_STATE_NAMES;
use pfp_lerobot::{
    CameraFeature, DatasetSpec, EpisodeSummary, EpisodeWriter, FrameData, Pushed, Recorder,
    VectorFeature, VideoCodec,
};

use super::source::Sample;

/// Where and what to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordConfig {
    /// The data set folder.
    pub root: PathBuf,
    /// Task text stored with every episode.
    pub task: String,
    /// Append to the data set in `root` (same settings) instead of requiring a new one.
    pub resume: bool,
    pub codec: VideoCodec,
    /// The camera's name in its feature key, `observation.images.<camera>`.
    pub camera: String,
    /// Record every n-th control tick (1: every tick; 2: a 60 Hz loop records at 30 fps).
    pub every: u32,
}

impl RecordConfig {
    /// Defaults: the SO-101 pick-and-place task, a new data set, H.264, camera `front`, every
    /// tick.
    pub fn new(root: PathBuf) -> Self {
        Self {
            root,
            task: "pick the cube and place it on the target".into(),
            resume: false,
            codec: VideoCodec::H264,
            camera: "front".into(),
            every: 1,
        }
    }
}

/// What the GUI shows about the recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingStatus {
    pub root: String,
    /// Episodes committed to disk (resumed ones included).
    pub episodes: u64,
    /// Frames of the episode in progress.
    pub frames: usize,
    /// Frames left out because the encoders were behind, over the session.
    pub dropped: u64,
    /// Episodes thrown away to be re-recorded, over the session.
    pub discarded: u64,
}

pub(crate) struct Recording {
    recorder: Recorder,
    config: RecordConfig,
    current: Option<EpisodeWriter>,
    with_truth: bool,
    clock: Instant,
    ticks: u64,
    pub summaries: Vec<EpisodeSummary>,
    pub dropped: u64,
    discarded: u64,
}

impl Recording {
    /// Opens (or resumes) the data set, shaped by the source's first sample.
    pub fn open(config: RecordConfig, loop_hz: f64, first: &Sample) -> anyhow::Result<Self> {
        anyhow::ensure!(config.every >= 1, "record every n-th tick needs n ≥ 1");
        let fps = loop_hz / f64::from(config.every);
        anyhow::ensure!(
            (fps - fps.round()).abs() < 1e-9 && fps >= 1.0,
            "the recording rate ({loop_hz} Hz / {}) must be a whole number of frames per second",
            config.every
        );
        let camera = CameraFeature::new(&config.camera, first.frame.width, first.frame.height);
        let mut spec = DatasetSpec::so101(fps.round() as u32, vec![camera]);
        spec.codec = config.codec;
        let with_truth = first.truth.is_some();
        if with_truth {
            spec.vectors.push(VectorFeature::new(
                "observation.environment_state",
                &SCENE_STATE_NAMES,
            ));
        }
        let recorder = Recorder::open(&config.root, spec, config.resume)
            .with_context(|| format!("opening the data set {}", config.root.display()))?;
        if config.resume {
            tracing::info!(episodes = recorder.episodes(), "resuming the data set");
        }
        Ok(Self {
            recorder,
            config,
            current: None,
            with_truth,
            clock: Instant::now(),
            ticks: 0,
            summaries: Vec::new(),
            dropped: 0,
            discarded: 0,
        })
    }

    /// Records one acted tick (every n-th): the sample as observed and the goals sent after it.
    pub fn push(&mut self, sample: &Sample, goals_deg: [f32; 6]) -> anyhow::Result<()> {
        let tick = self.ticks;
        self.ticks += 1;
        if !tick.is_multiple_of(u64::from(self.config.every)) {
            return Ok(());
        }
        if self.current.is_none() {
            self.current = Some(self.recorder.start_episode(&self.config.task)?);
        }
        let Some(episode) = self.current.as_mut() else {
            return Ok(());
        };
        let state = sample.joints.positions_deg();
        let truth = sample.truth.map(|t| t.0).unwrap_or_default();
        let mut vectors: Vec<&[f32]> = vec![&goals_deg, &state];
        if self.with_truth {
            vectors.push(&truth);
        }
        let capture_time_s = sample
            .frame
            .captured_at
            .saturating_duration_since(self.clock)
            .as_secs_f64();
        let images = [sample.frame.rgb.clone()];
        let pushed = episode.push(FrameData {
            vectors: &vectors,
            images: &images,
            capture_time_s,
        })?;
        if pushed == Pushed::Dropped {
            self.dropped += 1;
        }
        Ok(())
    }

    /// Commits the episode in progress, if it has frames.
    pub fn finish(&mut self) -> anyhow::Result<Option<EpisodeSummary>> {
        self.ticks = 0;
        let Some(episode) = self.current.take() else {
            return Ok(None);
        };
        if episode.is_empty() {
            self.recorder.discard_episode(episode);
            return Ok(None);
        }
        let summary = self
            .recorder
            .finish_episode(episode)
            .context("committing the episode")?;
        let t = &summary.timing;
        if t.off_time_frames > 0 || t.dropped > 0 {
            tracing::warn!(
                episode = summary.index,
                off_time = t.off_time_frames,
                max_offset_ms = t.max_offset_ms,
                dropped = t.dropped,
                "the recording loop ran late"
            );
        }
        self.summaries.push(summary.clone());
        Ok(Some(summary))
    }

    /// Throws the episode in progress away (re-record).
    pub fn discard(&mut self) {
        self.ticks = 0;
        if let Some(episode) = self.current.take() {
            self.recorder.discard_episode(episode);
            self.discarded += 1;
        }
    }

    pub fn status(&self) -> RecordingStatus {
        RecordingStatus {
            root: self.config.root.display().to_string(),
            episodes: self.recorder.episodes(),
            frames: self.current.as_ref().map_or(0, EpisodeWriter::len),
            dropped: self.dropped,
            discarded: self.discarded,
        }
    }
}
