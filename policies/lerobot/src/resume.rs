//! Reading back what a data set holds, to append to it: the episodes and tasks tables.

use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray as _;
use arrow_array::types::{Float32Type, Float64Type, Int64Type};
use arrow_array::{Array, ArrayRef, RecordBatch};
use arrow_schema::DataType;

use crate::error::{LeRobotError, Result};
use crate::spec::DatasetSpec;
use crate::stats::Stats;
use crate::tables::{EpisodeRow, FeatureStats, VideoRef, read_parquet};

/// Statistics keys and whether each is an image, in the order every episode row keeps them.
pub(crate) fn stats_layout(spec: &DatasetSpec) -> Vec<(String, bool)> {
    let mut out: Vec<(String, bool)> = spec
        .vectors
        .iter()
        .map(|v| (v.key.clone(), false))
        .collect();
    out.extend(spec.cameras.iter().map(|c| (c.key.clone(), true)));
    out.push((crate::spec::CAPTURE_TIME.to_string(), false));
    out.extend(
        crate::meta::INDEX_FEATURES
            .iter()
            .map(|(k, _)| (k.to_string(), false)),
    );
    out
}

fn column<'a>(path: &Path, batch: &'a RecordBatch, name: &str) -> Result<&'a ArrayRef> {
    batch
        .column_by_name(name)
        .ok_or_else(|| LeRobotError::NotADataset {
            path: path.to_path_buf(),
            why: format!("column `{name}` is missing"),
        })
}

pub(crate) fn ints(path: &Path, batch: &RecordBatch, name: &str) -> Result<Vec<u64>> {
    let a = column(path, batch, name)?;
    let a = a
        .as_primitive_opt::<Int64Type>()
        .ok_or_else(|| LeRobotError::NotADataset {
            path: path.to_path_buf(),
            why: format!("column `{name}` is not int64"),
        })?;
    Ok(a.values().iter().map(|&v| v.max(0) as u64).collect())
}

/// A numeric column as f64 values, one per row.
pub(crate) fn floats(path: &Path, batch: &RecordBatch, name: &str) -> Result<Vec<f64>> {
    let mut out = Vec::new();
    flatten(column(path, batch, name)?.as_ref(), &mut out);
    if out.len() != batch.num_rows() {
        return Err(LeRobotError::not_a_dataset(
            path,
            format!("column `{name}` is not one number per row"),
        ));
    }
    Ok(out)
}

/// All numbers of a (nested) list value, depth first.
fn flatten(a: &dyn Array, out: &mut Vec<f64>) {
    match a.data_type() {
        DataType::Float64 => out.extend(a.as_primitive::<Float64Type>().values().iter()),
        DataType::Float32 => out.extend(
            a.as_primitive::<Float32Type>()
                .values()
                .iter()
                .map(|&v| f64::from(v)),
        ),
        DataType::Int64 => out.extend(
            a.as_primitive::<Int64Type>()
                .values()
                .iter()
                .map(|&v| v as f64),
        ),
        DataType::List(_) => {
            let l = a.as_list::<i32>();
            for i in 0..l.len() {
                flatten(l.value(i).as_ref(), out);
            }
        }
        _ => {}
    }
}

fn list_value(path: &Path, batch: &RecordBatch, name: &str, row: usize) -> Result<Vec<f64>> {
    let a = column(path, batch, name)?;
    let l = a
        .as_list_opt::<i32>()
        .ok_or_else(|| LeRobotError::NotADataset {
            path: path.to_path_buf(),
            why: format!("column `{name}` is not a list"),
        })?;
    let mut out = Vec::new();
    flatten(l.value(row).as_ref(), &mut out);
    Ok(out)
}

/// The rows of one episodes file.
pub(crate) fn read_episode_rows(path: &Path, spec: &DatasetSpec) -> Result<Vec<EpisodeRow>> {
    let batch = read_parquet(path)?;
    let n = batch.num_rows();
    let index = ints(path, &batch, "episode_index")?;
    let length = ints(path, &batch, "length")?;
    let data_chunk = ints(path, &batch, "data/chunk_index")?;
    let data_file = ints(path, &batch, "data/file_index")?;
    let from = ints(path, &batch, "dataset_from_index")?;
    let to = ints(path, &batch, "dataset_to_index")?;
    let meta_chunk = ints(path, &batch, "meta/episodes/chunk_index")?;
    let meta_file = ints(path, &batch, "meta/episodes/file_index")?;
    let tasks_col = column(path, &batch, "tasks")?.as_list::<i32>().clone();
    let mut video_cols = Vec::new();
    for c in &spec.cameras {
        let k = &c.key;
        let float = |name: &str| -> Result<Vec<f64>> {
            let a = column(path, &batch, &format!("videos/{k}/{name}"))?;
            let mut v = Vec::new();
            flatten(a.as_ref(), &mut v);
            Ok(v)
        };
        video_cols.push((
            ints(path, &batch, &format!("videos/{k}/chunk_index"))?,
            ints(path, &batch, &format!("videos/{k}/file_index"))?,
            float("from_timestamp")?,
            float("to_timestamp")?,
        ));
    }
    let layout = stats_layout(spec);
    let mut sims = crate::tables::sim_origins(&batch).into_iter();
    let mut rows = Vec::with_capacity(n);
    for r in 0..n {
        let tasks_value = tasks_col.value(r);
        let tasks = tasks_value
            .as_string_opt::<i32>()
            .map(|s| s.iter().flatten().map(str::to_string).collect())
            .unwrap_or_default();
        let videos = video_cols
            .iter()
            .map(|(c, f, a, b)| VideoRef {
                chunk: c[r],
                file: f[r],
                from_s: a[r],
                to_s: b[r],
            })
            .collect();
        let mut stats = Vec::with_capacity(layout.len());
        for (key, image) in &layout {
            let get = |name: &str| list_value(path, &batch, &format!("stats/{key}/{name}"), r).ok();
            let s = Stats::from_named(get).ok_or_else(|| LeRobotError::NotADataset {
                path: path.to_path_buf(),
                why: format!("the statistics of `{key}` are missing or incomplete"),
            })?;
            stats.push(FeatureStats {
                key: key.clone(),
                image: *image,
                stats: s,
            });
        }
        rows.push(EpisodeRow {
            episode_index: index[r],
            tasks,
            length: length[r],
            data_chunk: data_chunk[r],
            data_file: data_file[r],
            from_index: from[r],
            to_index: to[r],
            videos,
            stats,
            meta_chunk: meta_chunk[r],
            meta_file: meta_file[r],
            sim: sims.next().flatten(),
        });
    }
    Ok(rows)
}

/// Task texts by task index.
pub(crate) fn read_tasks(path: &Path) -> Result<Vec<String>> {
    let batch = read_parquet(path)?;
    let index = ints(path, &batch, "task_index")?;
    let text = column(path, &batch, "task")?
        .as_string_opt::<i32>()
        .ok_or_else(|| LeRobotError::NotADataset {
            path: path.to_path_buf(),
            why: "column `task` is not text".into(),
        })?;
    let mut tasks = vec![String::new(); index.len()];
    for (i, &t) in index.iter().enumerate() {
        let slot = tasks
            .get_mut(t as usize)
            .ok_or_else(|| LeRobotError::NotADataset {
                path: path.to_path_buf(),
                why: format!("task index {t} out of range"),
            })?;
        *slot = text.value(i).to_string();
    }
    Ok(tasks)
}

/// Files `dir/*/*.ext` (chunk folders), sorted.
pub(crate) fn chunked_files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(chunks) = std::fs::read_dir(dir) else {
        return out;
    };
    for chunk in chunks.flatten() {
        if let Ok(files) = std::fs::read_dir(chunk.path()) {
            out.extend(
                files
                    .flatten()
                    .map(|f| f.path())
                    .filter(|p| p.extension().is_some_and(|e| e == ext)),
            );
        }
    }
    out.sort();
    out
}

/// The global file number of `.../chunk-CCC/file-FFF.ext`.
pub(crate) fn file_number(path: &Path) -> Option<u64> {
    let file = path
        .file_stem()?
        .to_str()?
        .strip_prefix("file-")?
        .parse::<u64>()
        .ok()?;
    let chunk = path
        .parent()?
        .file_name()?
        .to_str()?
        .strip_prefix("chunk-")?
        .parse::<u64>()
        .ok()?;
    Some(chunk * crate::spec::CHUNKS_SIZE + file)
}
