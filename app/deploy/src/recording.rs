//! Recording the loop's episodes as a LeRobot v3.0 data set (`pfp-lerobot`): per recorded
//! tick the joint positions as `observation.state`, the goals just sent as `action` (both in
//! degrees, arm joints then gripper), the frame as video and, where the source knows it, the
//! true scene state as `observation.environment_state`, and optionally the motors' telemetry
//! (`observation.temperature`, `observation.effort`, `observation.current`,
//! `observation.voltage`, one entry per motor named `<motor>.<quantity>`) and, where the
//! operator may take over, `intervention` ([`INTERVENTION`]).
//!
//! Episodes are committed on the writer thread ([`super::writer`]); while one is being
//! committed the loop holds (acts on nothing) and the next episode starts after it.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use pfp_api::SCENE_STATE_NAMES;
use pfp_feetech::MOTORS;
use pfp_lerobot::{
    CameraFeature, DatasetSpec, EpisodeSummary, EpisodeWriter, FrameData, Pushed, Recorder,
    VectorFeature, VideoCodec,
};

use super::source::Sample;
use super::writer::Committer;

mod features;

use features::{TELEMETRY_FEATURES, refuse_other_units, telemetry_columns};

/// The per-frame feature that says who drove: 1 where the operator did (a takeover), 0 where
/// the policy did. A one-entry float32 vector, so that every data-set tool carries it as it
/// carries the others; its mean in the statistics is the fraction of frames the operator drove.
pub const INTERVENTION: &str = "intervention";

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
    /// Record the motors' telemetry too (sources that have it: the real arm).
    pub telemetry: bool,
    /// Test and benchmark hook: the writer thread waits this long before each commit.
    pub commit_delay: Duration,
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
            telemetry: false,
            commit_delay: Duration::ZERO,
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
    /// An episode is being committed on the writer thread.
    pub committing: bool,
}

pub(crate) struct Recording {
    recorder: Arc<Mutex<Recorder>>,
    committer: Committer,
    /// Committed episodes (resumed ones included), kept here so that the status never waits
    /// for the writer thread.
    committed: u64,
    config: RecordConfig,
    current: Option<EpisodeWriter>,
    with_truth: bool,
    with_telemetry: bool,
    with_intervention: bool,
    clock: Instant,
    ticks: u64,
    pub summaries: Vec<EpisodeSummary>,
    pub dropped: u64,
    discarded: u64,
    /// The last frame pushed in the episode in progress (repeated for skipped ticks), and
    /// the frames repeated over the session.
    last: Option<LastFrame>,
    pub repeated: u64,
}

/// A pushed frame's rows and image, kept to repeat it.
struct LastFrame {
    vectors: Vec<Vec<f32>>,
    image: Arc<Vec<u8>>,
    capture_time_s: f64,
}

impl Recording {
    /// Opens (or resumes) the data set, shaped by the source's first sample.
    /// `intervention`: the operator may take over, and every frame says who drove.
    pub fn open(
        config: RecordConfig,
        loop_hz: f64,
        first: &Sample,
        intervention: bool,
    ) -> anyhow::Result<Self> {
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
        let with_telemetry = config.telemetry && first.telemetry.is_some();
        if config.telemetry && !with_telemetry {
            tracing::warn!("this source has no motor telemetry: it is not recorded");
        }
        if with_telemetry {
            for (key, quantity) in TELEMETRY_FEATURES {
                let names: Vec<String> = MOTORS
                    .iter()
                    .map(|m| format!("{}.{quantity}", m.name))
                    .collect();
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                spec.vectors.push(VectorFeature::new(key, &names));
            }
        }
        if intervention {
            spec.vectors
                .push(VectorFeature::new(INTERVENTION, &[INTERVENTION]));
        }
        if config.resume && config.root.join("meta").is_dir() {
            refuse_other_units(&config.root)?;
        }
        let recorder = Recorder::open(&config.root, spec, config.resume)
            .with_context(|| format!("opening the data set {}", config.root.display()))?;
        if config.resume {
            tracing::info!(episodes = recorder.episodes(), "resuming the data set");
        }
        // LeRobot's files do not say the joints' units; this app records degrees throughout.
        // A set resumed here keeps what it says (a set LeRobot recorded says nothing).
        if !config.resume {
            crate::joint_units::write_marker(
                &config.root.join("meta"),
                crate::joint_units::ArmUnits::Degrees,
                "degrees",
            )?;
        }
        let committed = recorder.episodes();
        let recorder = Arc::new(Mutex::new(recorder));
        let committer = Committer::spawn(Arc::clone(&recorder), config.commit_delay)?;
        Ok(Self {
            recorder,
            committer,
            committed,
            config,
            current: None,
            with_truth,
            with_telemetry,
            with_intervention: intervention,
            clock: Instant::now(),
            ticks: 0,
            summaries: Vec::new(),
            dropped: 0,
            discarded: 0,
            last: None,
            repeated: 0,
        })
    }

    /// Records one acted tick (every n-th): the sample as observed, the goals sent after it
    /// and whether the operator drove.
    pub fn push(
        &mut self,
        sample: &Sample,
        goals_deg: [f32; 6],
        operator: bool,
    ) -> anyhow::Result<()> {
        let tick = self.ticks;
        self.ticks += 1;
        if !tick.is_multiple_of(u64::from(self.config.every)) {
            return Ok(());
        }
        if self.committer.in_flight() {
            anyhow::bail!("an episode is still being committed (the loop holds meanwhile)");
        }
        if self.current.is_none() {
            let mut started = self.lock().start_episode(&self.config.task)?;
            if let Some(origin) = &sample.sim_episode {
                started.set_sim_origin(origin.clone());
            }
            self.current = Some(started);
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
        let telemetry = telemetry_columns(sample);
        if self.with_telemetry {
            vectors.extend(telemetry.iter().map(|c| &c[..]));
        }
        let intervention = [if operator { 1.0f32 } else { 0.0 }];
        if self.with_intervention {
            vectors.push(&intervention);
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
        self.last = Some(LastFrame {
            vectors: vectors.iter().map(|v| v.to_vec()).collect(),
            image: sample.frame.rgb.clone(),
            capture_time_s,
        });
        Ok(())
    }

    /// `ticks` ticks were skipped (their time had passed): each one that would have been
    /// recorded repeats the last frame of the episode in progress, with its capture time, so
    /// that the frames after it keep their timestamps (the repeats count as off time).
    pub fn repeat_last(&mut self, ticks: u64) -> anyhow::Result<()> {
        for _ in 0..ticks {
            let tick = self.ticks;
            self.ticks += 1;
            if !tick.is_multiple_of(u64::from(self.config.every)) || self.committer.in_flight() {
                continue;
            }
            let (Some(episode), Some(last)) = (self.current.as_mut(), self.last.as_ref()) else {
                return Ok(());
            };
            let vectors: Vec<&[f32]> = last.vectors.iter().map(Vec::as_slice).collect();
            let images = [last.image.clone()];
            let pushed = episode.push(FrameData {
                vectors: &vectors,
                images: &images,
                capture_time_s: last.capture_time_s,
            })?;
            match pushed {
                Pushed::Recorded => self.repeated += 1,
                Pushed::Dropped => self.dropped += 1,
            }
        }
        Ok(())
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Recorder> {
        self.recorder.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Hands the episode in progress, if it has frames, to the writer thread.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        self.ticks = 0;
        self.last = None;
        let Some(episode) = self.current.take() else {
            return Ok(());
        };
        if episode.is_empty() {
            self.lock().discard_episode(episode);
            return Ok(());
        }
        if let Some(earlier) = self.committer.submit(episode)? {
            self.committed_one(earlier)?;
        }
        Ok(())
    }

    /// Whether an episode is being committed.
    pub fn committing(&self) -> bool {
        self.committer.in_flight()
    }

    /// The commit that finished since the last call, if one did.
    pub fn poll(&mut self) -> anyhow::Result<Option<EpisodeSummary>> {
        match self.committer.poll() {
            Some(outcome) => self.committed_one(outcome).map(Some),
            None => Ok(None),
        }
    }

    /// Waits for the commit in flight (at the end of a run).
    pub fn wait(&mut self) -> anyhow::Result<Option<EpisodeSummary>> {
        match self.committer.wait() {
            Some(outcome) => self.committed_one(outcome).map(Some),
            None => Ok(None),
        }
    }

    fn committed_one(
        &mut self,
        outcome: anyhow::Result<EpisodeSummary>,
    ) -> anyhow::Result<EpisodeSummary> {
        let summary = outcome?;
        self.committed += 1;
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
        tracing::info!(episode = summary.index, frames = summary.frames, "recorded");
        self.summaries.push(summary.clone());
        Ok(summary)
    }

    /// Throws the episode in progress away (re-record).
    pub fn discard(&mut self) {
        self.ticks = 0;
        self.last = None;
        if let Some(episode) = self.current.take() {
            self.lock().discard_episode(episode);
            self.discarded += 1;
        }
    }

    pub fn status(&self) -> RecordingStatus {
        RecordingStatus {
            root: self.config.root.display().to_string(),
            episodes: self.committed,
            frames: self.current.as_ref().map_or(0, EpisodeWriter::len),
            dropped: self.dropped,
            discarded: self.discarded,
            committing: self.committer.in_flight(),
        }
    }
}
