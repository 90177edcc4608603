//! What a data set holds, for `pfp dataset info`: its metadata, its episodes (length and
//! tasks, from the episode table) and its size on disk.

use std::path::Path;

use arrow_array::cast::AsArray as _;
use arrow_array::{Array, RecordBatch};

use crate::error::{LeRobotError, Result};
use crate::meta::read_json;
use crate::resume::{chunked_files, ints};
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

fn episode_rows(path: &Path, batch: &RecordBatch) -> Result<Vec<EpisodeSummaryRow>> {
    let (index, length) = (
        ints(path, batch, "episode_index")?,
        ints(path, batch, "length")?,
    );
    let tasks = batch
        .column_by_name("tasks")
        .and_then(|c| c.as_list_opt::<i32>());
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
        })
        .collect())
}

/// Reads the summary of the data set at `root`.
pub fn summarize(root: &Path) -> Result<DatasetSummary> {
    let info_path = root.join("meta/info.json");
    if !info_path.is_file() {
        return Err(LeRobotError::not_a_dataset(
            root,
            "meta/info.json is missing",
        ));
    }
    let info = read_json(&info_path)?;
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
    let mut episodes = Vec::new();
    for path in chunked_files(&root.join("meta/episodes"), "parquet") {
        episodes.extend(episode_rows(&path, &read_parquet(&path)?)?);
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
