//! Rebuilding a data set, crash-safe: the one writer behind `delete-episodes`, `split`,
//! `merge`, `modify-tasks`, `remove-feature`, `recompute-stats` and `trim`.
//!
//! The chosen episodes are written as a new data set in a sibling folder, packed again up to
//! the set's file size limits: their frames with new episode and frame-global indices (and task
//! indices, where the tasks change), their videos cut out of the old files and joined into new
//! ones without re-encoding (each episode starts on a key frame; only an episode cut short, by
//! `trim`, is re-encoded with the recorder's settings), the episode table, tasks,
//! statistics and, last, `info.json`. Then either one `renameat2(RENAME_EXCHANGE)` swaps the
//! two folders atomically and the old set is removed ([`swap_in`]), or the new folder is
//! renamed to a destination that did not exist ([`rename_into_place`]). A kill at any point
//! leaves each folder holding the old set or the new one, or nothing; a leftover sibling
//! folder is removed by the next run.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;

use crate::error::{IoContext as _, LeRobotError, Result};
use crate::meta::{
    chunk_file, dataset_stats_json, episodes_path, info_json, read_info, spec_from_info,
    video_file_path,
};
use crate::pack::{reencoded_segment, video_segment};
use crate::resume::{chunked_files, read_episode_rows, read_tasks};
use crate::spec::{CHUNKS_SIZE, DatasetSpec};
use crate::tables::{
    EpisodeRow, FeatureStats, VideoRef, episodes_batch, tasks_batch, write_parquet,
};

mod repack;

use repack::{Filling, SourceFile, renumbered_frames, write_frames, write_video};

/// The sibling folder the new set is built in.
fn work_dir(root: &Path) -> Result<PathBuf> {
    let name = root
        .file_name()
        .ok_or_else(|| LeRobotError::not_a_dataset(root, "it has no folder name"))?;
    Ok(root.with_file_name(format!(".{}.rewrite", name.to_string_lossy())))
}

fn sync_dir(dir: &Path) -> Result<()> {
    std::fs::File::open(dir).and_then(|d| d.sync_all()).at(dir)
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| LeRobotError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    std::fs::write(path, text).at(path)?;
    std::fs::File::open(path)
        .and_then(|f| f.sync_all())
        .at(path)
}

fn create_parent(path: &Path) -> Result<()> {
    let dir = folder_of(path);
    std::fs::create_dir_all(dir).at(dir)
}

/// The folder that holds `path`: its parent, or `.` for a bare relative name (whose parent is
/// the empty path, which cannot be opened).
pub(crate) fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The files of `meta/` that a rebuild writes itself.
pub(crate) const REBUILT_META: [&str; 3] = ["info.json", "stats.json", "tasks.parquet"];

/// Swaps the complete new set `work` with the set at `root` in one atomic exchange of the two
/// folders, then removes the old set (now at `work`).
pub(crate) fn swap_in(root: &Path, work: &Path) -> Result<()> {
    nix::fcntl::renameat2(
        nix::fcntl::AT_FDCWD,
        root,
        nix::fcntl::AT_FDCWD,
        work,
        nix::fcntl::RenameFlags::RENAME_EXCHANGE,
    )
    .map_err(|e| LeRobotError::Io {
        path: root.to_path_buf(),
        source: std::io::Error::from(e),
    })?;
    sync_dir(folder_of(root))?;
    std::fs::remove_dir_all(work).at(work)
}

/// Renames the complete new set `work` to `dest` (which does not exist) and syncs the folder
/// that holds it.
pub(crate) fn rename_into_place(work: &Path, dest: &Path) -> Result<()> {
    std::fs::rename(work, dest).at(dest)?;
    sync_dir(folder_of(dest))
}

/// Every file of `meta/` that the rebuild does not write itself (a tool's own notes, such as
/// the joints' units), copied into the new set as it is: nothing the user had is lost.
fn copy_other_meta_files(root: &Path, work: &Path) -> Result<()> {
    let rebuilt = REBUILT_META;
    let meta = root.join("meta");
    for entry in std::fs::read_dir(&meta).at(&meta)? {
        let entry = entry.at(&meta)?;
        let name = entry.file_name();
        if entry.file_type().at(&meta)?.is_file()
            && !rebuilt.iter().any(|r| name == std::ffi::OsStr::new(r))
        {
            let dest = work.join("meta").join(&name);
            std::fs::copy(entry.path(), &dest).at(&dest)?;
        }
    }
    Ok(())
}

/// The data set at `root`: its spec and its episode rows in order.
pub(crate) fn read_set(root: &Path) -> Result<(DatasetSpec, Vec<EpisodeRow>)> {
    let (info_path, info) = read_info(root)?;
    let spec = spec_from_info(&info_path, &info)?;
    let mut rows = Vec::new();
    for path in chunked_files(&root.join("meta/episodes"), "parquet") {
        rows.extend(read_episode_rows(&path, &spec)?);
    }
    rows.sort_by_key(|r| r.episode_index);
    Ok((spec, rows))
}

/// An error unless every episode of `wanted` is one of `rows`.
pub(crate) fn check_episodes(root: &Path, rows: &[EpisodeRow], wanted: &[u64]) -> Result<()> {
    for e in wanted {
        if !rows.iter().any(|r| r.episode_index == *e) {
            return Err(LeRobotError::not_a_dataset(
                root,
                format!(
                    "it has no episode {e} ({} episodes, numbered from 0)",
                    rows.len()
                ),
            ));
        }
    }
    Ok(())
}

/// A fresh `work` folder: what a killed earlier run left there (never a data set) is removed.
pub(crate) fn fresh_work_dir(dest: &Path) -> Result<PathBuf> {
    let work = work_dir(dest)?;
    if work.exists() {
        std::fs::remove_dir_all(&work).at(&work)?;
    }
    Ok(work)
}

/// One episode to write: the set it comes from, its row there, and that set's task indices as
/// indices of the new set's tasks.
pub(crate) struct Part<'a> {
    pub root: &'a Path,
    pub row: &'a EpisodeRow,
    pub tasks: &'a [i64],
    /// Only these frames of the episode (`None`: all of them); their videos are re-encoded.
    pub keep: Option<Keep>,
}

/// The frames of an episode a rebuild keeps when not all of them: `len` frames from `start`.
/// The first kept frame becomes frame 0, and its time 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Keep {
    pub start: u64,
    pub len: u64,
}

/// `rows` of the set at `root`, whose task indices `tasks` maps.
pub(crate) fn parts_of<'a>(
    root: &'a Path,
    rows: &[&'a EpisodeRow],
    tasks: &'a [i64],
) -> Vec<Part<'a>> {
    rows.iter()
        .map(|&row| Part {
            root,
            row,
            tasks,
            keep: None,
        })
        .collect()
}

/// The tasks of the set at `root`, and the identity map of their indices.
pub(crate) fn own_tasks(root: &Path) -> Result<(Vec<String>, Vec<i64>)> {
    let tasks = read_tasks(&root.join("meta/tasks.parquet"))?;
    let same = (0..tasks.len() as i64).collect();
    Ok((tasks, same))
}

/// An episode's statistics with those of its frame-number and time columns (`episode_index`,
/// `index`, `task_index`, `frame_index`, `timestamp`, `capture_time_s`) taken from its new
/// frames; the others are the episode's own.
fn renumbered_stats(stats: &[FeatureStats], frames: &RecordBatch) -> Result<Vec<FeatureStats>> {
    let mut out = stats.to_vec();
    for s in &mut out {
        let path = Path::new(&s.key);
        let values = match s.key.as_str() {
            "episode_index" | "index" | "task_index" | "frame_index" => {
                crate::resume::ints(path, frames, &s.key)?
                    .iter()
                    .map(|&v| v as f64)
                    .collect()
            }
            "timestamp" | crate::spec::CAPTURE_TIME => crate::resume::floats(path, frames, &s.key)?,
            _ => continue,
        };
        s.stats = crate::stats::Stats::of_rows(&values, 1);
    }
    Ok(out)
}

/// `batch` without the columns `dropped`.
fn without_columns(batch: RecordBatch, dropped: &[&str]) -> Result<RecordBatch> {
    if dropped.is_empty() {
        return Ok(batch);
    }
    let keep: Vec<usize> = (0..batch.num_columns())
        .filter(|&i| !dropped.contains(&batch.schema().field(i).name().as_str()))
        .collect();
    Ok(batch.project(&keep)?)
}

/// Writes `parts` (with `spec`, the new set's `tasks`, and without the frame columns
/// `dropped`) as a complete new data set in `work`,
/// renumbered from 0 and packed again up to the spec's size limits (see the module docs),
/// every file synced; the other `meta/` files come from the first part's set. Returns its
/// number of frames.
pub(crate) fn write_subset(
    parts: &[Part],
    tasks: &[String],
    spec: &DatasetSpec,
    dropped: &[&str],
    work: &Path,
) -> Result<u64> {
    // The kept episodes, packed again up to the set's size limits: frames renumbered,
    // each video cut out of its file without re-encoding and joined into the new files.
    let segments = work.join(".segments");
    std::fs::create_dir_all(&segments).at(&segments)?;
    let mut new_rows = Vec::with_capacity(parts.len());
    let mut first = 0u64;
    let mut source = SourceFile {
        path: PathBuf::new(),
        batch: RecordBatch::new_empty(Arc::new(arrow_schema::Schema::empty())),
        bytes: 0,
    };
    let mut data = Filling::<RecordBatch>::new();
    let mut videos: Vec<Filling<(PathBuf, u64)>> =
        spec.cameras.iter().map(|_| Filling::new()).collect();
    for (k, part) in parts.iter().enumerate() {
        let (k, root, row) = (k as u64, part.root, part.row);
        let keep = part.keep.map(|keep| (keep, spec.fps));
        let length = part.keep.map_or(row.length, |keep| keep.len);
        let (frames, bytes) =
            renumbered_frames(root, &mut source, row, (k, first), part.tasks, keep)?;
        let frames = without_columns(frames, dropped)?;
        let stats = renumbered_stats(&row.stats, &frames)?;
        if data.full(bytes, spec.limits.data_bytes) {
            let n = data.n;
            write_frames(work, n, &data.next_file())?;
        }
        data.push(frames, bytes);
        let (data_chunk, data_file) = chunk_file(data.n);
        let mut refs = Vec::with_capacity(spec.cameras.len());
        for (c, (camera, v)) in spec.cameras.iter().zip(&row.videos).enumerate() {
            let src = video_file_path(root, &camera.key, v.chunk, v.file);
            let segment = segments.join(format!("camera{c}_{k:06}.mp4"));
            let start = (v.from_s * f64::from(spec.fps)).round() as u64;
            match part.keep {
                None => video_segment(&src, start, length, spec.fps, &segment)?,
                Some(keep) => reencoded_segment(
                    &src,
                    start + keep.start,
                    length,
                    spec.fps,
                    spec.codec,
                    &segment,
                )?,
            }
            let bytes = std::fs::metadata(&segment).at(&segment)?.len();
            let filling = &mut videos[c];
            if filling.full(bytes, spec.limits.video_bytes) {
                let n = filling.n;
                write_video(work, &camera.key, n, &filling.next_file(), spec.fps)?;
            }
            let before: u64 = filling.parts.iter().map(|(_, f)| f).sum();
            filling.push((segment, length), bytes);
            let (chunk, file) = chunk_file(filling.n);
            let fps = f64::from(spec.fps);
            refs.push(VideoRef {
                chunk,
                file,
                from_s: before as f64 / fps,
                to_s: (before + length) as f64 / fps,
            });
        }
        let (meta_chunk, meta_file) = chunk_file(k / CHUNKS_SIZE);
        new_rows.push(EpisodeRow {
            episode_index: k,
            data_chunk,
            data_file,
            from_index: first,
            to_index: first + length,
            length,
            videos: refs,
            meta_chunk,
            meta_file,
            stats,
            ..row.clone()
        });
        first += length;
    }
    write_frames(work, data.n, &data.parts)?;
    for (camera, filling) in spec.cameras.iter().zip(&videos) {
        write_video(work, &camera.key, filling.n, &filling.parts, spec.fps)?;
    }
    std::fs::remove_dir_all(&segments).at(&segments)?;
    for group in 0..=(new_rows.len() as u64 - 1) / CHUNKS_SIZE {
        let part: Vec<EpisodeRow> = new_rows
            .iter()
            .filter(|r| r.episode_index / CHUNKS_SIZE == group)
            .cloned()
            .collect();
        let path = episodes_path(work, group);
        create_parent(&path)?;
        write_parquet(&path, &episodes_batch(spec, &part)?)?;
    }
    write_parquet(&work.join("meta/tasks.parquet"), &tasks_batch(tasks)?)?;
    if let Some(first) = parts.first() {
        copy_other_meta_files(first.root, work)?;
    }
    let per_episode: Vec<&[FeatureStats]> = new_rows.iter().map(|r| r.stats.as_slice()).collect();
    write_json(
        &work.join("meta/stats.json"),
        &dataset_stats_json(&per_episode),
    )?;
    write_json(
        &work.join("meta/info.json"),
        &info_json(spec, new_rows.len() as u64, first, tasks.len() as u64),
    )?;
    for dir in ["meta/episodes", "meta", "data", "videos", ""] {
        if work.join(dir).exists() {
            sync_dir(&work.join(dir))?;
        }
    }
    Ok(first)
}
