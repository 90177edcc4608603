//! The data set on disk and its commit protocol.
//!
//! An episode's frames stay in memory and its videos are encoded into `.recording/` while it
//! runs. [`Recorder::finish_episode`] then, in order: waits for the encoders and checks each
//! video's frame count against the rows (ffprobe); puts each video and then the frames in
//! place, appended to the last file while it stays within the size limit (a grown file is
//! built in `.recording/` and renamed over the old one) or as the next file; rewrites the
//! episodes table, the tasks table, `stats.json` and, last, `info.json` (each written to a
//! temporary file, synced and renamed). A crash before `info.json` is replaced leaves every
//! committed episode whole; opening the folder again with `resume` removes files past the
//! committed ones and cuts an uncommitted episode off the last files (`reopen`). LeRobot's
//! loader ignores `.recording/`.

use std::path::{Path, PathBuf};

use crate::episode::{EpisodeTiming, EpisodeWriter};
use crate::error::{IoContext as _, LeRobotError, Result};
use crate::spec::DatasetSpec;
use crate::tables::{EpisodeRow, FrameColumns};
use crate::video::VideoSink;

mod commit;
mod reopen;

/// Where in-progress files live until their episode is committed.
pub const PARTIAL_DIR: &str = ".recording";

/// What a committed episode left on disk.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeSummary {
    pub index: u64,
    pub frames: u64,
    pub timing: EpisodeTiming,
    pub data_file: PathBuf,
    pub video_files: Vec<PathBuf>,
}

/// A LeRobot v3.0 data set being recorded.
#[derive(Debug)]
pub struct Recorder {
    root: PathBuf,
    spec: DatasetSpec,
    tasks: Vec<String>,
    episodes: Vec<EpisodeRow>,
    total_frames: u64,
    open_episode: bool,
}

impl Recorder {
    /// Creates a new data set in `root` (which may exist but must not hold one), or, with
    /// `resume`, appends to the one there (same spec) after removing what an interrupted
    /// commit left. `resume` on a folder without a data set creates one.
    pub fn open(root: &Path, spec: DatasetSpec, resume: bool) -> Result<Self> {
        spec.validate()?;
        let info_path = root.join("meta/info.json");
        let mut rec = Self {
            root: root.to_path_buf(),
            spec,
            tasks: Vec::new(),
            episodes: Vec::new(),
            total_frames: 0,
            open_episode: false,
        };
        if info_path.exists() {
            if !resume {
                return Err(LeRobotError::Mismatch {
                    path: root.to_path_buf(),
                    what: "it already holds a data set; resume to append to it".into(),
                });
            }
            rec.load_existing(&info_path)?;
        } else if root.join("data").exists() || root.join("meta").exists() {
            return Err(LeRobotError::NotADataset {
                path: root.to_path_buf(),
                why: "it has data/ or meta/ but no meta/info.json".into(),
            });
        }
        let partial = root.join(PARTIAL_DIR);
        if partial.exists() {
            std::fs::remove_dir_all(&partial).at(&partial)?;
        }
        std::fs::create_dir_all(&partial).at(&partial)?;
        Ok(rec)
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn spec(&self) -> &DatasetSpec {
        &self.spec
    }

    /// Committed episodes.
    pub fn episodes(&self) -> u64 {
        self.episodes.len() as u64
    }

    /// Committed frames.
    pub fn frames(&self) -> u64 {
        self.total_frames
    }

    /// Starts the next episode (one at a time).
    pub fn start_episode(&mut self, task: &str) -> Result<EpisodeWriter> {
        if self.open_episode {
            return Err(LeRobotError::Spec(
                "an episode is already being recorded".into(),
            ));
        }
        let task_index = match self.tasks.iter().position(|t| t == task) {
            Some(i) => i,
            None => {
                self.tasks.push(task.to_string());
                self.tasks.len() - 1
            }
        } as u64;
        let index = self.episodes.len() as u64;
        let partial = self.root.join(PARTIAL_DIR);
        let partial_videos: Vec<PathBuf> = (0..self.spec.cameras.len())
            .map(|c| partial.join(format!("episode_{index:06}_camera{c}.mp4")))
            .collect();
        let video = if self.spec.cameras.is_empty() {
            None
        } else {
            let queue = 2 * self.spec.fps as usize;
            Some(VideoSink::start(
                &self.spec.cameras,
                self.spec.fps,
                self.spec.codec,
                &partial_videos,
                queue,
            )?)
        };
        self.open_episode = true;
        Ok(EpisodeWriter {
            index,
            task: task.to_string(),
            task_index,
            first_index: self.total_frames,
            cols: FrameColumns {
                vectors: vec![Vec::new(); self.spec.vectors.len()],
                ..FrameColumns::default()
            },
            spec: self.spec.clone(),
            capture_times: Vec::new(),
            video,
            partial_videos,
            histograms: vec![[[0; 256]; 3]; self.spec.cameras.len()],
            timing: EpisodeTiming::default(),
            sim: None,
        })
    }

    /// Throws an episode away (re-record, or an error): nothing of it stays on disk.
    pub fn discard_episode(&mut self, episode: EpisodeWriter) {
        self.open_episode = false;
        let EpisodeWriter {
            video,
            partial_videos,
            task,
            ..
        } = episode;
        drop(video);
        for p in partial_videos {
            let _ = std::fs::remove_file(&p);
            let _ = std::fs::remove_file(p.with_extension("ffmpeg.log"));
        }
        self.forget_unused_task(&task);
    }

    fn forget_unused_task(&mut self, task: &str) {
        let used = self
            .episodes
            .iter()
            .any(|e| e.tasks.iter().any(|t| t == task));
        if !used && self.tasks.last().is_some_and(|t| t == task) {
            self.tasks.pop();
        }
    }

    /// Commits an episode: when this returns, its data, videos and metadata are on disk and
    /// the data set opens with it. An error leaves the data set as before this episode.
    pub fn finish_episode(&mut self, mut episode: EpisodeWriter) -> Result<EpisodeSummary> {
        if episode.is_empty() {
            self.discard_episode(episode);
            return Err(LeRobotError::EmptyEpisode);
        }
        match self.commit(&mut episode) {
            Ok(summary) => {
                self.open_episode = false;
                Ok(summary)
            }
            Err(e) => {
                self.discard_episode(episode);
                // Files the failed commit grew go back to the committed episodes.
                if let Err(cut) = self.cut_tails() {
                    tracing::error!(%cut, "could not cut the files back after a failed commit");
                }
                Err(e)
            }
        }
    }
}

/// The frame count of a video span that ends at `to_s` seconds.
pub(crate) fn frames_at(to_s: f64, fps: u32) -> u64 {
    (to_s * f64::from(fps)).round() as u64
}

/// Renames `from` to `to` (creating `to`'s folder) and syncs the folder.
pub(crate) fn rename_into(from: &Path, to: &Path) -> Result<()> {
    let dir = crate::rebuild::folder_of(to);
    std::fs::create_dir_all(dir).at(dir)?;
    std::fs::rename(from, to).at(to)?;
    std::fs::File::open(dir).and_then(|d| d.sync_all()).at(dir)
}
