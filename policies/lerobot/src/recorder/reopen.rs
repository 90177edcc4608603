//! Opening a recorded set again: its committed episodes, and what an interrupted commit
//! left removed (files past the last committed ones) or cut back (an episode appended to the
//! last files but never committed).

use std::path::{Path, PathBuf};

use super::{PARTIAL_DIR, Recorder, frames_at, rename_into};
use crate::error::{IoContext as _, LeRobotError, Result};
use crate::meta;
use crate::pack;
use crate::resume::{chunked_files, file_number, read_episode_rows, read_tasks};
use crate::spec::CHUNKS_SIZE;

impl Recorder {
    pub(super) fn load_existing(&mut self, info_path: &Path) -> Result<()> {
        let info = meta::read_json(info_path)?;
        meta::check_compatible(info_path, &info, &self.spec)?;
        let committed = info["total_episodes"].as_u64().unwrap_or(0);
        let mut rows = Vec::new();
        for file in chunked_files(&self.root.join("meta/episodes"), "parquet") {
            rows.extend(read_episode_rows(&file, &self.spec)?);
        }
        rows.sort_by_key(|r| r.episode_index);
        let found = rows.len() as u64;
        rows.retain(|r| r.episode_index < committed);
        let contiguous = rows
            .iter()
            .enumerate()
            .all(|(i, r)| r.episode_index == i as u64);
        if rows.len() as u64 != committed || !contiguous {
            return Err(LeRobotError::NotADataset {
                path: self.root.clone(),
                why: format!(
                    "info.json counts {committed} episodes but the episodes table has \
                     {} of them",
                    rows.len()
                ),
            });
        }
        self.tasks = read_tasks(&self.root.join("meta/tasks.parquet"))?;
        self.total_frames = rows.iter().map(|r| r.length).sum();
        self.episodes = rows;
        // The set's own size limits, not the caller's defaults.
        self.spec.limits = meta::limits_from_info(&info);
        let orphans = self.remove_orphans()?;
        let cut = self.cut_tails()?;
        if found > committed || orphans > 0 || cut > 0 {
            tracing::warn!(
                orphans,
                cut,
                rows = found - committed.min(found),
                "removed what an interrupted commit left"
            );
            if let Some(last) = self.episodes.last() {
                self.write_meta(last.episode_index / CHUNKS_SIZE)?;
            }
        }
        Ok(())
    }

    /// The last data file number and, per camera, the last video file number the committed
    /// episodes use.
    fn last_files(&self) -> (Option<u64>, Vec<Option<u64>>) {
        let last = self.episodes.last();
        let data = last.map(|r| r.data_chunk * CHUNKS_SIZE + r.data_file);
        let videos = (0..self.spec.cameras.len())
            .map(|c| {
                last.and_then(|r| r.videos.get(c))
                    .map(|v| v.chunk * CHUNKS_SIZE + v.file)
            })
            .collect();
        (data, videos)
    }

    /// Deletes data and video files numbered after the last ones the committed episodes use
    /// (an interrupted commit's); returns how many.
    fn remove_orphans(&self) -> Result<u64> {
        let (data, videos) = self.last_files();
        let mut files: Vec<(PathBuf, Option<u64>)> =
            chunked_files(&self.root.join("data"), "parquet")
                .into_iter()
                .map(|f| (f, data))
                .collect();
        for (camera, last) in self.spec.cameras.iter().zip(videos) {
            let dir = self.root.join("videos").join(&camera.key);
            files.extend(chunked_files(&dir, "mp4").into_iter().map(|f| (f, last)));
        }
        let mut removed = 0;
        for (f, last) in files {
            if file_number(&f).is_some_and(|n| last.is_none_or(|last| n > last)) {
                std::fs::remove_file(&f).at(&f)?;
                removed += 1;
            }
        }
        Ok(removed)
    }

    /// Cuts the last data file and each camera's last video file back to the committed
    /// episodes (an interrupted commit may have appended one to them); returns how many files
    /// it rewrote.
    pub(super) fn cut_tails(&self) -> Result<u64> {
        let Some(last) = self.episodes.last() else {
            return Ok(0);
        };
        let partial = self.root.join(PARTIAL_DIR);
        let mut cut = 0;
        let data = meta::data_file_path(&self.root, last.data_chunk, last.data_file);
        let tmp = partial.join("cut.parquet");
        if pack::committed_frames(&data, self.episodes.len() as u64, &tmp)? {
            rename_into(&tmp, &data)?;
            cut += 1;
        }
        for (camera, v) in self.spec.cameras.iter().zip(&last.videos) {
            let video = meta::video_file_path(&self.root, &camera.key, v.chunk, v.file);
            let tmp = partial.join("cut.mp4");
            if pack::video_prefix(
                &video,
                frames_at(v.to_s, self.spec.fps),
                self.spec.fps,
                &tmp,
            )? {
                rename_into(&tmp, &video)?;
                cut += 1;
            }
        }
        Ok(cut)
    }
}
