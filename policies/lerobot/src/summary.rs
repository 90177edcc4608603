//! What a data set holds, for `pfp dataset info`: its metadata, its episodes (length and
//! tasks, from the episode table) and its size on disk.

use std::path::Path;

use arrow_array::cast::AsArray as _;
use arrow_array::{Array, RecordBatch};

use crate::error::Result;
use crate::meta::{data_file_path, read_info, video_file_path};
use crate::resume::{chunked_files, floats, ints};
use crate::spec::SimOrigin;
use crate::tables::read_parquet;

/// One feature of the data set.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FeatureSummary {
    pub key: String,
    pub dtype: String,
    pub shape: Vec<u64>,
}

/// One episode of the data set.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeSummaryRow {
    pub episode: u64,
    pub frames: u64,
    pub tasks: Vec<String>,
    /// The data file holding its frames, relative to the data set's folder.
    pub data_file: String,
    /// Where each camera's frames of it are.
    pub videos: Vec<EpisodeVideo>,
    /// The simulator episode it was recorded from, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sim: Option<SimOrigin>,
}

/// An episode's span in one camera's video file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeVideo {
    /// The camera's feature key (`observation.images.front`).
    pub key: String,
    /// The video file, relative to the data set's folder.
    pub file: String,
    pub from_s: f64,
    pub to_s: f64,
}

/// A data set at a glance.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DatasetSummary {
    pub codebase_version: String,
    pub robot_type: String,
    pub fps: f64,
    pub total_episodes: u64,
    pub total_frames: u64,
    pub features: Vec<FeatureSummary>,
    pub episodes: Vec<EpisodeSummaryRow>,
    /// Bytes of every file under the data set's folder.
    pub bytes: u64,
}

fn folder_bytes(dir: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => folder_bytes(&e.path()),
            Ok(_) => e.metadata().map_or(0, |m| m.len()),
            Err(_) => 0,
        })
        .sum()
}

fn episode_rows(
    path: &Path,
    batch: &RecordBatch,
    cameras: &[String],
) -> Result<Vec<EpisodeSummaryRow>> {
    let (index, length) = (
        ints(path, batch, "episode_index")?,
        ints(path, batch, "length")?,
    );
    let data = (
        ints(path, batch, "data/chunk_index")?,
        ints(path, batch, "data/file_index")?,
    );
    let mut videos = Vec::new();
    for key in cameras {
        let col = |name: &str| format!("videos/{key}/{name}");
        videos.push((
            key,
            ints(path, batch, &col("chunk_index"))?,
            ints(path, batch, &col("file_index"))?,
            floats(path, batch, &col("from_timestamp"))?,
            floats(path, batch, &col("to_timestamp"))?,
        ));
    }
    let tasks = batch
        .column_by_name("tasks")
        .and_then(|c| c.as_list_opt::<i32>());
    let sims = crate::tables::sim_origins(batch);
    Ok((0..batch.num_rows())
        .map(|r| EpisodeSummaryRow {
            episode: index[r],
            frames: length[r],
            tasks: tasks
                .filter(|t| t.is_valid(r))
                .and_then(|t| {
                    let v = t.value(r);
                    v.as_string_opt::<i32>()
                        .map(|s| s.iter().flatten().map(str::to_string).collect())
                })
                .unwrap_or_default(),
            data_file: relative(&data_file_path(Path::new(""), data.0[r], data.1[r])),
            videos: videos
                .iter()
                .map(|(key, chunk, file, from, to)| EpisodeVideo {
                    key: (*key).clone(),
                    file: relative(&video_file_path(Path::new(""), key, chunk[r], file[r])),
                    from_s: from[r],
                    to_s: to[r],
                })
                .collect(),
            sim: sims[r].clone(),
        })
        .collect())
}

fn relative(path: &Path) -> String {
    path.display().to_string()
}

/// Reads the summary of the data set at `root`.
pub fn summarize(root: &Path) -> Result<DatasetSummary> {
    let (_, info) = read_info(root)?;
    let text = |k: &str| info[k].as_str().unwrap_or("").to_string();
    let mut features: Vec<FeatureSummary> = info["features"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(key, f)| FeatureSummary {
                    key: key.clone(),
                    dtype: f["dtype"].as_str().unwrap_or("").to_string(),
                    shape: f["shape"]
                        .as_array()
                        .map(|s| s.iter().filter_map(serde_json::Value::as_u64).collect())
                        .unwrap_or_default(),
                })
                .collect()
        })
        .unwrap_or_default();
    features.sort_by(|a, b| a.key.cmp(&b.key));
    let cameras: Vec<String> = features
        .iter()
        .filter(|f| f.dtype == "video")
        .map(|f| f.key.clone())
        .collect();
    let mut episodes = Vec::new();
    for path in chunked_files(&root.join("meta/episodes"), "parquet") {
        episodes.extend(episode_rows(&path, &read_parquet(&path)?, &cameras)?);
    }
    episodes.sort_by_key(|e| e.episode);
    Ok(DatasetSummary {
        codebase_version: text("codebase_version"),
        robot_type: text("robot_type"),
        fps: info["fps"].as_f64().unwrap_or(0.0),
        total_episodes: info["total_episodes"].as_u64().unwrap_or(0),
        total_frames: info["total_frames"].as_u64().unwrap_or(0),
        features,
        episodes,
        bytes: folder_bytes(root),
    })
}
