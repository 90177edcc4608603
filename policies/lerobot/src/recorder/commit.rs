//! Committing an episode: its videos checked against the rows and put in place, then its
//! frames, each appended to the last file within the size limit or written as the next one;
//! then the episodes table, the tasks, `stats.json` and, last, `info.json`, each through a
//! temporary file renamed over the old one.

use std::path::{Path, PathBuf};

use super::{EpisodeSummary, PARTIAL_DIR, Recorder, frames_at, rename_into};
use crate::episode::EpisodeWriter;
use crate::error::{IoContext as _, LeRobotError, Result};
use crate::meta::{self, chunk_file};
use crate::pack;
use crate::resume::stats_layout;
use crate::spec::{CHUNKS_SIZE, DatasetSpec};
use crate::stats::Stats;
use crate::tables::{self, EpisodeRow, FeatureStats, VideoRef};
use crate::video::count_video_frames;

impl Recorder {
    pub(super) fn commit(&mut self, ep: &mut EpisodeWriter) -> Result<EpisodeSummary> {
        let rows = ep.cols.len() as u64;
        if let Some(video) = ep.video.take() {
            let written = video.finish()?;
            if written != rows {
                return Err(LeRobotError::FrameCount {
                    path: ep.partial_videos[0].clone(),
                    video: written,
                    rows,
                });
            }
            for p in &ep.partial_videos {
                let video = count_video_frames(p)?;
                if video != rows {
                    return Err(LeRobotError::FrameCount {
                        path: p.clone(),
                        video,
                        rows,
                    });
                }
            }
        }
        let stats = episode_stats(&self.spec, ep);
        let batch = tables::frames_batch(&self.spec, &ep.cols)?;
        let last = self.episodes.last().cloned();
        // Videos first, then frames: a kill in between leaves files that hold an uncommitted
        // episode at their end, which resume cuts off.
        let mut videos = Vec::with_capacity(self.spec.cameras.len());
        let mut video_files = Vec::with_capacity(self.spec.cameras.len());
        for (c, partial) in ep.partial_videos.iter().enumerate() {
            let (video, dest) =
                self.place_video(c, last.as_ref().map(|r| r.videos[c].clone()), partial, rows)?;
            videos.push(video);
            video_files.push(dest);
        }
        let (data_chunk, data_file_index, data_file) =
            self.place_frames(last.as_ref().map(|r| (r.data_chunk, r.data_file)), &batch)?;
        let (meta_chunk, meta_file) = chunk_file(ep.index / CHUNKS_SIZE);
        self.episodes.push(EpisodeRow {
            episode_index: ep.index,
            tasks: vec![ep.task.clone()],
            length: rows,
            data_chunk,
            data_file: data_file_index,
            from_index: ep.first_index,
            to_index: ep.first_index + rows,
            videos,
            stats,
            meta_chunk,
            meta_file,
            sim: ep.sim.clone(),
        });
        self.total_frames += rows;
        if let Err(e) = self.write_meta(ep.index / CHUNKS_SIZE) {
            // Keep memory in line with what is committed (info.json was not replaced).
            self.episodes.pop();
            self.total_frames -= rows;
            return Err(e);
        }
        tracing::info!(episode = ep.index, frames = rows, "episode committed");
        Ok(EpisodeSummary {
            index: ep.index,
            frames: rows,
            timing: ep.timing(),
            data_file,
            video_files,
        })
    }

    /// Puts camera `c`'s video of a `rows`-frame episode (at `partial`) in place: appended to
    /// the camera's last file (`tail`, the previous episode's span in it) while that stays
    /// within the size limit, else as the next file. Returns the episode's span and the file.
    fn place_video(
        &self,
        c: usize,
        tail: Option<VideoRef>,
        partial: &Path,
        rows: u64,
    ) -> Result<(VideoRef, PathBuf)> {
        let key = &self.spec.cameras[c].key;
        let fps = self.spec.fps;
        let limit = self.spec.limits.video_bytes;
        let span = |n: u64, before: u64| {
            let (chunk, file) = chunk_file(n);
            VideoRef {
                chunk,
                file,
                from_s: before as f64 / f64::from(fps),
                to_s: (before + rows) as f64 / f64::from(fps),
            }
        };
        let Some(tail) = tail else {
            let dest = meta::video_path(&self.root, key, 0);
            rename_into(partial, &dest)?;
            return Ok((span(0, 0), dest));
        };
        let n = tail.chunk * CHUNKS_SIZE + tail.file;
        let current = meta::video_file_path(&self.root, key, tail.chunk, tail.file);
        let before = frames_at(tail.to_s, fps);
        if file_len(&current)? + file_len(partial)? > limit {
            let dest = meta::video_path(&self.root, key, n + 1);
            rename_into(partial, &dest)?;
            return Ok((span(n + 1, 0), dest));
        }
        let joined = self
            .root
            .join(PARTIAL_DIR)
            .join(format!("joined_camera{c}.mp4"));
        pack::joined_video(&[(&current, before), (partial, rows)], fps, &joined)?;
        rename_into(&joined, &current)?;
        std::fs::remove_file(partial).at(partial)?;
        Ok((span(n, before), current))
    }

    /// Puts an episode's frames in place: appended to the last data file (`tail`: its chunk
    /// and file) while that stays within the size limit, else as the next file.
    fn place_frames(
        &self,
        tail: Option<(u64, u64)>,
        batch: &arrow_array::RecordBatch,
    ) -> Result<(u64, u64, PathBuf)> {
        let alone = self.root.join(PARTIAL_DIR).join("episode.parquet");
        tables::write_parquet(&alone, batch)?;
        let Some((chunk, file)) = tail else {
            let dest = meta::data_path(&self.root, 0);
            rename_into(&alone, &dest)?;
            return Ok((0, 0, dest));
        };
        let current = meta::data_file_path(&self.root, chunk, file);
        if file_len(&current)? + file_len(&alone)? > self.spec.limits.data_bytes {
            let n = chunk * CHUNKS_SIZE + file + 1;
            let dest = meta::data_path(&self.root, n);
            rename_into(&alone, &dest)?;
            let (chunk, file) = chunk_file(n);
            return Ok((chunk, file, dest));
        }
        let joined = self.root.join(PARTIAL_DIR).join("joined.parquet");
        pack::appended_frames(&current, batch, &joined)?;
        rename_into(&joined, &current)?;
        std::fs::remove_file(&alone).at(&alone)?;
        Ok((chunk, file, current))
    }

    /// Rewrites the episodes file of group `group`, the tasks, the statistics and, last,
    /// `info.json`.
    pub(super) fn write_meta(&self, group: u64) -> Result<()> {
        let rows: Vec<EpisodeRow> = self
            .episodes
            .iter()
            .filter(|r| r.episode_index / CHUNKS_SIZE == group)
            .cloned()
            .collect();
        if !rows.is_empty() {
            let batch = tables::episodes_batch(&self.spec, &rows)?;
            let path = meta::episodes_path(&self.root, group);
            self.atomic(&path, |tmp| tables::write_parquet(tmp, &batch))?;
        }
        let used: Vec<String> = self.tasks.clone();
        let tasks = tables::tasks_batch(&used)?;
        self.atomic(&self.root.join("meta/tasks.parquet"), |tmp| {
            tables::write_parquet(tmp, &tasks)
        })?;
        let per_episode: Vec<&[FeatureStats]> =
            self.episodes.iter().map(|e| e.stats.as_slice()).collect();
        let stats = meta::dataset_stats_json(&per_episode);
        self.atomic_json(&self.root.join("meta/stats.json"), &stats)?;
        let info = meta::info_json(
            &self.spec,
            self.episodes.len() as u64,
            self.total_frames,
            self.tasks.len() as u64,
        );
        self.atomic_json(&self.root.join("meta/info.json"), &info)
    }

    fn atomic_json(&self, dest: &Path, value: &serde_json::Value) -> Result<()> {
        let text = serde_json::to_string_pretty(value).map_err(|e| LeRobotError::Json {
            path: dest.to_path_buf(),
            message: e.to_string(),
        })?;
        self.atomic(dest, |tmp| {
            use std::io::Write as _;
            let mut f = std::fs::File::create(tmp).at(tmp)?;
            f.write_all(text.as_bytes()).at(tmp)?;
            f.sync_all().at(tmp)
        })
    }

    /// Writes `dest` through a temporary file in the partial folder, then renames it.
    fn atomic(&self, dest: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let tmp = self.root.join(PARTIAL_DIR).join(format!("{name}.partial"));
        write(&tmp)?;
        rename_into(&tmp, dest)
    }
}

fn file_len(path: &Path) -> Result<u64> {
    Ok(std::fs::metadata(path).at(path)?.len())
}

/// The episode's statistics in [`stats_layout`] order.
fn episode_stats(spec: &DatasetSpec, ep: &EpisodeWriter) -> Vec<FeatureStats> {
    let frames = ep.cols.len() as u64;
    let mut values: Vec<Stats> = Vec::new();
    for (v, buf) in spec.vectors.iter().zip(&ep.cols.vectors) {
        let rows: Vec<f64> = buf.iter().map(|&x| f64::from(x)).collect();
        values.push(Stats::of_rows(&rows, v.dim()));
    }
    for h in &ep.histograms {
        values.push(Stats::of_histograms(h, frames));
    }
    let f32s = |v: &[f32]| Stats::of_rows(&v.iter().map(|&x| f64::from(x)).collect::<Vec<_>>(), 1);
    let i64s = |v: &[i64]| Stats::of_rows(&v.iter().map(|&x| x as f64).collect::<Vec<_>>(), 1);
    values.push(f32s(&ep.cols.capture_time_s));
    values.push(f32s(&ep.cols.timestamp));
    values.push(i64s(&ep.cols.frame_index));
    values.push(i64s(&ep.cols.episode_index));
    values.push(i64s(&ep.cols.index));
    values.push(i64s(&ep.cols.task_index));
    stats_layout(spec)
        .into_iter()
        .zip(values)
        .map(|((key, image), stats)| FeatureStats { key, image, stats })
        .collect()
}
