//! Deleting episodes from a data set, crash-safe.
//!
//! The kept episodes are written as a new data set in a sibling folder: their frames with
//! new episode and frame-global indices, their videos hard-linked (copied across file
//! systems), the episode table, tasks, statistics and, last, `info.json`. Then one
//! `renameat2(RENAME_EXCHANGE)` swaps the two folders atomically and the old set is removed.
//! A kill at any point leaves the data set folder holding either the old set or the new one;
//! a leftover sibling folder is removed by the next run.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Int64Array, RecordBatch};

use crate::error::{IoContext as _, LeRobotError, Result};
use crate::meta::{
    chunk_file, data_file_path, data_path, dataset_stats_json, episodes_path, info_json, read_json,
    video_file_path, video_path,
};
use crate::resume::{chunked_files, ints, read_episode_rows, read_tasks};
use crate::spec::{
    CHUNKS_SIZE, CameraFeature, DatasetSpec, RESERVED_KEYS, VectorFeature, VideoCodec,
};
use crate::tables::{
    EpisodeRow, FeatureStats, VideoRef, episodes_batch, read_parquet, write_parquet,
};

/// What [`delete_episodes`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeleteReport {
    pub kept: u64,
    pub deleted: u64,
    pub frames: u64,
}

/// The spec a data set was recorded with, from its `info.json`.
fn spec_from_info(path: &Path, info: &serde_json::Value) -> Result<DatasetSpec> {
    let fps = info["fps"]
        .as_u64()
        .and_then(|f| u32::try_from(f).ok())
        .ok_or_else(|| LeRobotError::not_a_dataset(path, "no integer `fps`"))?;
    let features = info["features"]
        .as_object()
        .ok_or_else(|| LeRobotError::not_a_dataset(path, "no `features`"))?;
    let (mut vectors, mut cameras, mut codec) = (Vec::new(), Vec::new(), VideoCodec::default());
    for (key, f) in features {
        if RESERVED_KEYS.contains(&key.as_str()) {
            continue;
        }
        match f["dtype"].as_str() {
            Some("float32") => {
                let names: Vec<&str> = f["names"]
                    .as_array()
                    .map(|n| n.iter().filter_map(|v| v.as_str()).collect())
                    .unwrap_or_default();
                vectors.push(VectorFeature::new(key, &names));
            }
            Some("video") => {
                let shape: Vec<u64> = f["shape"]
                    .as_array()
                    .map(|s| s.iter().filter_map(serde_json::Value::as_u64).collect())
                    .unwrap_or_default();
                let [h, w, _] = shape[..] else {
                    return Err(LeRobotError::not_a_dataset(
                        path,
                        format!("`{key}` has no [h, w, 3] shape"),
                    ));
                };
                cameras.push(CameraFeature {
                    key: key.clone(),
                    width: w as u32,
                    height: h as u32,
                });
                if let Some(c) = f["info"]["video.codec"].as_str() {
                    codec = VideoCodec::parse(c)?;
                }
            }
            _ => {
                return Err(LeRobotError::not_a_dataset(
                    path,
                    format!("feature `{key}` is neither float32 nor video"),
                ));
            }
        }
    }
    Ok(DatasetSpec {
        fps,
        robot_type: info["robot_type"].as_str().unwrap_or("").to_string(),
        vectors,
        cameras,
        codec,
    })
}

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
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).at(dir)
}

/// Episode `row`'s frames from its data file, renumbered as episode `new_index` starting at
/// global frame `first`.
fn renumbered_frames(
    root: &Path,
    row: &EpisodeRow,
    new_index: u64,
    first: u64,
) -> Result<RecordBatch> {
    let path = data_file_path(root, row.data_chunk, row.data_file);
    let batch = read_parquet(&path)?;
    let episodes = ints(&path, &batch, "episode_index")?;
    let mask = BooleanArray::from(
        episodes
            .iter()
            .map(|&e| e == row.episode_index)
            .collect::<Vec<_>>(),
    );
    let batch = arrow_select::filter::filter_record_batch(&batch, &mask)?;
    let n = batch.num_rows();
    if n as u64 != row.length {
        return Err(LeRobotError::not_a_dataset(
            &path,
            format!(
                "episode {} has {n} rows, its table says {}",
                row.episode_index, row.length
            ),
        ));
    }
    let schema = batch.schema();
    let columns: Vec<ArrayRef> = schema
        .fields()
        .iter()
        .zip(batch.columns())
        .map(|(f, c)| -> ArrayRef {
            match f.name().as_str() {
                "episode_index" => Arc::new(Int64Array::from(vec![new_index as i64; n])),
                "index" => Arc::new(Int64Array::from_iter_values(
                    (0..n as i64).map(|i| first as i64 + i),
                )),
                _ => c.clone(),
            }
        })
        .collect();
    Ok(RecordBatch::try_new(schema, columns)?)
}

fn link_or_copy(from: &Path, to: &Path) -> Result<()> {
    create_parent(to)?;
    if std::fs::hard_link(from, to).is_err() {
        std::fs::copy(from, to).at(to)?;
    }
    Ok(())
}

/// Deletes episodes `delete` from the data set at `root` (see the module docs).
pub fn delete_episodes(root: &Path, delete: &[u64]) -> Result<DeleteReport> {
    let work = work_dir(root)?;
    if work.exists() {
        // What a killed earlier run left: never the data set itself.
        std::fs::remove_dir_all(&work).at(&work)?;
    }
    let info_path = root.join("meta/info.json");
    if !info_path.is_file() {
        return Err(LeRobotError::not_a_dataset(
            root,
            "meta/info.json is missing",
        ));
    }
    let info = read_json(&info_path)?;
    let spec = spec_from_info(&info_path, &info)?;
    let mut rows = Vec::new();
    for path in chunked_files(&root.join("meta/episodes"), "parquet") {
        rows.extend(read_episode_rows(&path, &spec)?);
    }
    rows.sort_by_key(|r| r.episode_index);
    for e in delete {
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
    let kept: Vec<&EpisodeRow> = rows
        .iter()
        .filter(|r| !delete.contains(&r.episode_index))
        .collect();
    if kept.is_empty() {
        return Err(LeRobotError::Spec(
            "deleting every episode would leave no data set; remove the folder instead".into(),
        ));
    }
    let tasks = read_tasks(&root.join("meta/tasks.parquet"))?;

    let mut new_rows = Vec::with_capacity(kept.len());
    let mut first = 0u64;
    for (k, row) in kept.iter().enumerate() {
        let k = k as u64;
        let frames = renumbered_frames(root, row, k, first)?;
        let dest = data_path(&work, k);
        create_parent(&dest)?;
        write_parquet(&dest, &frames)?;
        let (chunk, file) = chunk_file(k);
        let mut videos = Vec::with_capacity(spec.cameras.len());
        for (camera, v) in spec.cameras.iter().zip(&row.videos) {
            if v.from_s > 0.0 {
                return Err(LeRobotError::not_a_dataset(
                    root,
                    "its videos hold several episodes per file, which deleting does not handle yet",
                ));
            }
            let from = video_file_path(root, &camera.key, v.chunk, v.file);
            link_or_copy(&from, &video_path(&work, &camera.key, k))?;
            videos.push(VideoRef { chunk, file, ..*v });
        }
        let (meta_chunk, meta_file) = chunk_file(k / CHUNKS_SIZE);
        new_rows.push(EpisodeRow {
            episode_index: k,
            data_chunk: chunk,
            data_file: file,
            from_index: first,
            to_index: first + row.length,
            videos,
            meta_chunk,
            meta_file,
            ..(*row).clone()
        });
        first += row.length;
    }
    for group in 0..=(new_rows.len() as u64 - 1) / CHUNKS_SIZE {
        let part: Vec<EpisodeRow> = new_rows
            .iter()
            .filter(|r| r.episode_index / CHUNKS_SIZE == group)
            .cloned()
            .collect();
        let path = episodes_path(&work, group);
        create_parent(&path)?;
        write_parquet(&path, &episodes_batch(&spec, &part)?)?;
    }
    let tasks_dest = work.join("meta/tasks.parquet");
    std::fs::copy(root.join("meta/tasks.parquet"), &tasks_dest).at(&tasks_dest)?;
    let per_episode: Vec<&[FeatureStats]> = new_rows.iter().map(|r| r.stats.as_slice()).collect();
    write_json(
        &work.join("meta/stats.json"),
        &dataset_stats_json(&per_episode),
    )?;
    write_json(
        &work.join("meta/info.json"),
        &info_json(&spec, new_rows.len() as u64, first, tasks.len() as u64),
    )?;
    for dir in ["meta/episodes", "meta", "data", "videos", ""] {
        if work.join(dir).exists() {
            sync_dir(&work.join(dir))?;
        }
    }
    nix::fcntl::renameat2(
        nix::fcntl::AT_FDCWD,
        root,
        nix::fcntl::AT_FDCWD,
        &work,
        nix::fcntl::RenameFlags::RENAME_EXCHANGE,
    )
    .map_err(|e| LeRobotError::Io {
        path: root.to_path_buf(),
        source: std::io::Error::from(e),
    })?;
    if let Some(parent) = root.parent() {
        sync_dir(parent)?;
    }
    std::fs::remove_dir_all(&work).at(&work)?;
    Ok(DeleteReport {
        kept: new_rows.len() as u64,
        deleted: delete.len() as u64,
        frames: first,
    })
}
