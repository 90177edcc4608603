//! One episode being recorded: frames kept column by column in memory, video streamed to the
//! encoders as it comes, and the timing of every frame against its nominal timestamp.

use std::path::PathBuf;
use std::sync::Arc;

use crate::error::{LeRobotError, Result};
use crate::spec::{DatasetSpec, SimOrigin};
use crate::tables::FrameColumns;
use crate::video::VideoSink;

/// About this many pixels of each frame feed the image statistics (a regular grid).
const STATS_PIXELS: usize = 10_000;

/// One frame as the recording loop hands it over.
#[derive(Debug, Clone, Copy)]
pub struct FrameData<'a> {
    /// One slice per vector feature, in the spec's order.
    pub vectors: &'a [&'a [f32]],
    /// One RGB8 image per camera, in the spec's order, top row first.
    pub images: &'a [Arc<Vec<u8>>],
    /// When the frame was captured, seconds since the episode started.
    pub capture_time_s: f64,
}

/// What became of a pushed frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    Recorded,
    /// The video encoders were behind and their queue full: the frame (data row and images)
    /// was left out, so data and video stay aligned. Counted in [`EpisodeTiming::dropped`].
    Dropped,
}

/// How the frames of an episode kept time. Timestamps in the data are nominal
/// (`frame_index / fps`, what the video's frames and LeRobot's loader use); the capture times
/// are kept beside them in the `capture_time_s` feature and summarised here.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct EpisodeTiming {
    pub frames: u64,
    /// Frames left out because the encoders were behind.
    pub dropped: u64,
    /// Nominal timestamp of the last frame (the span from the first), seconds.
    pub nominal_s: f64,
    /// Capture time of the last frame minus that of the first, seconds.
    pub real_s: f64,
    /// The episode's steady offset: the median of (capture time − nominal timestamp) over
    /// its frames, counted from the first frame, milliseconds. A camera whose frames come a
    /// fixed time before the loop's ticks shifts every frame alike; that is not lateness.
    pub steady_offset_ms: f64,
    /// Frames captured more than half a period away from their nominal timestamp plus the
    /// steady offset.
    pub off_time_frames: u64,
    /// The largest |capture time − nominal timestamp − steady offset|, milliseconds.
    pub max_offset_ms: f64,
}

pub struct EpisodeWriter {
    pub(crate) index: u64,
    pub(crate) task: String,
    pub(crate) task_index: u64,
    pub(crate) first_index: u64,
    pub(crate) spec: DatasetSpec,
    pub(crate) cols: FrameColumns,
    /// Capture times as given (the column holds them relative to the first).
    pub(crate) capture_times: Vec<f64>,
    pub(crate) video: Option<VideoSink>,
    pub(crate) partial_videos: Vec<PathBuf>,
    pub(crate) histograms: Vec<[[u64; 256]; 3]>,
    pub(crate) timing: EpisodeTiming,
    pub(crate) sim: Option<SimOrigin>,
}

impl std::fmt::Debug for EpisodeWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpisodeWriter")
            .field("index", &self.index)
            .field("frames", &self.cols.len())
            .finish_non_exhaustive()
    }
}

impl EpisodeWriter {
    /// Records that the episode comes from the simulator (domain and seed), so that it can be
    /// replayed there.
    pub fn set_sim_origin(&mut self, origin: SimOrigin) {
        self.sim = Some(origin);
    }

    /// The episode's index in the data set.
    pub fn index(&self) -> u64 {
        self.index
    }

    /// Frames recorded so far.
    pub fn len(&self) -> usize {
        self.cols.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cols.len() == 0
    }

    /// Timing so far, each frame's offset from its timestamp measured against the episode's
    /// steady offset.
    pub fn timing(&self) -> EpisodeTiming {
        let mut t = self.timing;
        let fps = f64::from(self.spec.fps);
        if let Some((steady, max, off)) = against_steady(&self.capture_times, fps) {
            (t.steady_offset_ms, t.max_offset_ms, t.off_time_frames) = (steady, max, off);
        }
        t
    }

    /// Adds one frame. Never waits for the encoders: when they are behind, the frame is
    /// dropped whole (see [`Pushed::Dropped`]).
    pub fn push(&mut self, frame: FrameData<'_>) -> Result<Pushed> {
        let n = self.cols.len();
        let bad = |what: String| LeRobotError::Frame { index: n, what };
        if frame.vectors.len() != self.spec.vectors.len() {
            return Err(bad(format!(
                "{} vectors given, the data set has {}",
                frame.vectors.len(),
                self.spec.vectors.len()
            )));
        }
        for (v, values) in self.spec.vectors.iter().zip(frame.vectors) {
            if values.len() != v.dim() {
                return Err(bad(format!(
                    "`{}` has {} values, not {}",
                    v.key,
                    values.len(),
                    v.dim()
                )));
            }
        }
        if frame.images.len() != self.spec.cameras.len() {
            return Err(bad(format!("{} images given", frame.images.len())));
        }
        for (c, image) in self.spec.cameras.iter().zip(frame.images) {
            if image.len() != c.frame_bytes() {
                return Err(bad(format!(
                    "`{}` image has {} bytes, not {} ({}x{} RGB)",
                    c.key,
                    image.len(),
                    c.frame_bytes(),
                    c.width,
                    c.height
                )));
            }
        }
        if !frame.capture_time_s.is_finite() {
            return Err(bad("the capture time is not finite".into()));
        }
        if let Some(video) = &self.video
            && !video.try_push(frame.images.to_vec())?
        {
            self.timing.dropped += 1;
            tracing::warn!(
                episode = self.index,
                frame = n,
                "video encoders behind: frame dropped"
            );
            return Ok(Pushed::Dropped);
        }
        for (c, image) in frame.images.iter().enumerate() {
            let cam = &self.spec.cameras[c];
            sample_histogram(&mut self.histograms[c], image, cam.width, cam.height);
        }
        for (buf, values) in self.cols.vectors.iter_mut().zip(frame.vectors) {
            buf.extend_from_slice(values);
        }
        let fps = f64::from(self.spec.fps);
        let nominal = n as f64 / fps;
        self.cols.timestamp.push(nominal as f32);
        self.cols.frame_index.push(n as i64);
        self.cols.episode_index.push(self.index as i64);
        self.cols.index.push((self.first_index + n as u64) as i64);
        self.cols.task_index.push(self.task_index as i64);
        let t0 = self
            .capture_times
            .first()
            .copied()
            .unwrap_or(frame.capture_time_s);
        self.capture_times.push(frame.capture_time_s);
        self.cols
            .capture_time_s
            .push((frame.capture_time_s - t0) as f32);
        let t = &mut self.timing;
        t.frames += 1;
        t.nominal_s = nominal;
        t.real_s = frame.capture_time_s - t0;
        Ok(Pushed::Recorded)
    }
}

/// The steady offset of frames captured at `capture_times` (seconds) against their nominal
/// timestamps at `fps` (the median, from the first frame), the largest offset from it (both
/// milliseconds) and the frames more than half a period from it; `None` for no frames.
fn against_steady(capture_times: &[f64], fps: f64) -> Option<(f64, f64, u64)> {
    let &t0 = capture_times.first()?;
    let offsets: Vec<f64> = capture_times
        .iter()
        .enumerate()
        .map(|(i, c)| (c - t0) - i as f64 / fps)
        .collect();
    let mut sorted = offsets.clone();
    sorted.sort_by(f64::total_cmp);
    let steady = sorted[sorted.len() / 2];
    let apart = |o: &f64| (o - steady).abs();
    let max = offsets.iter().map(apart).fold(0.0, f64::max);
    let off = offsets.iter().filter(|o| apart(o) > 0.5 / fps).count() as u64;
    Some((steady * 1e3, max * 1e3, off))
}

pub(crate) fn sample_histogram(h: &mut [[u64; 256]; 3], rgb: &[u8], width: u32, height: u32) {
    let (w, hgt) = (width as usize, height as usize);
    let stride = ((w * hgt / STATS_PIXELS) as f64).sqrt().floor().max(1.0) as usize;
    for y in (0..hgt).step_by(stride) {
        for x in (0..w).step_by(stride) {
            let p = (y * w + x) * 3;
            h[0][rgb[p] as usize] += 1;
            h[1][rgb[p + 1] as usize] += 1;
            h[2][rgb[p + 2] as usize] += 1;
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::against_steady;

    #[test]
    fn a_steady_offset_is_not_lateness_and_a_late_frame_is() {
        // The first frame came 18 ms before its tick's camera phase, the rest on the grid.
        let mut times: Vec<f64> = (0..30).map(|i| 0.018 + f64::from(i) / 30.0).collect();
        times[0] = 0.0;
        let (steady, max, off) = against_steady(&times, 30.0).unwrap();
        assert!((steady - 18.0).abs() < 1e-6, "{steady}");
        assert_eq!(off, 1, "only the first frame is off: {max}");
        // One frame captured 25 ms late.
        times[0] = 0.018;
        times[10] += 0.025;
        let (steady, max, off) = against_steady(&times, 30.0).unwrap();
        assert!(
            steady.abs() < 1e-6 && (max - 25.0).abs() < 1e-6,
            "{steady} {max}"
        );
        assert_eq!(off, 1);
        assert_eq!(against_steady(&[], 30.0), None);
    }
}
