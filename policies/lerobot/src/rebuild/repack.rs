//! The kept episodes packed into the new set's files: each episode's frames read from its
//! data file (read once for the episodes it holds) and renumbered, the output file being
//! filled up to the size limit, and the frames and video segments of a full file written.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float32Array, Int64Array, RecordBatch};

use super::{Keep, create_parent};
use crate::error::{IoContext as _, LeRobotError, Result};
use crate::meta::{data_file_path, data_path, video_path};
use crate::pack::joined_video;
use crate::resume::{floats, ints};
use crate::spec::CAPTURE_TIME;
use crate::tables::{EpisodeRow, read_parquet, write_parquet};

/// Episode `row`'s frames from its data file (only `keep`'s, re-timed from 0 at `fps`, where
/// given), renumbered as episode `new_index` starting at global frame `first`.
/// Also returns the episode's share of its data file's bytes (the size it will add to a file).
pub(super) fn renumbered_frames(
    root: &Path,
    source: &mut SourceFile,
    row: &EpisodeRow,
    (new_index, first): (u64, u64),
    tasks: &[i64],
    keep: Option<(Keep, u32)>,
) -> Result<(RecordBatch, u64)> {
    let path = data_file_path(root, row.data_chunk, row.data_file);
    if source.path != path {
        let batch = read_parquet(&path)?;
        let bytes = std::fs::metadata(&path).at(&path)?.len();
        *source = SourceFile {
            path: path.clone(),
            batch,
            bytes,
        };
    }
    let batch = &source.batch;
    let episodes = ints(&path, batch, "episode_index")?;
    let mask = BooleanArray::from(
        episodes
            .iter()
            .map(|&e| e == row.episode_index)
            .collect::<Vec<_>>(),
    );
    let share = source.bytes * row.length / (batch.num_rows().max(1) as u64);
    let batch = arrow_select::filter::filter_record_batch(batch, &mask)?;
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
    let (batch, share, retimed) = match keep {
        Some((k, fps)) => {
            let cut = batch.slice(k.start as usize, k.len as usize);
            let retimed = retimed_columns(&path, &cut, fps)?;
            (cut, share * k.len / row.length.max(1), retimed)
        }
        None => (batch, share, Vec::new()),
    };
    let n = batch.num_rows();
    let schema = batch.schema();
    let mut failed = None;
    let columns: Vec<ArrayRef> = schema
        .fields()
        .iter()
        .zip(batch.columns())
        .map(|(f, c)| -> ArrayRef {
            if let Some((_, new)) = retimed.iter().find(|(name, _)| name == f.name()) {
                return new.clone();
            }
            match f.name().as_str() {
                "episode_index" => Arc::new(Int64Array::from(vec![new_index as i64; n])),
                "index" => Arc::new(Int64Array::from_iter_values(
                    (0..n as i64).map(|i| first as i64 + i),
                )),
                "task_index" => match remap_tasks(&path, &batch, tasks) {
                    Ok(c) => c,
                    Err(e) => {
                        failed = Some(e);
                        c.clone()
                    }
                },
                _ => c.clone(),
            }
        })
        .collect();
    if let Some(e) = failed {
        return Err(e);
    }
    Ok((RecordBatch::try_new(schema, columns)?, share))
}

/// The time columns of `batch` (a cut of an episode) starting again from 0: `frame_index`
/// counting from 0, `timestamp` at `fps`, and `capture_time_s` (where the set has it: sets
/// recorded elsewhere may not) less the first kept frame's.
fn retimed_columns(
    path: &Path,
    batch: &RecordBatch,
    fps: u32,
) -> Result<Vec<(&'static str, ArrayRef)>> {
    let n = batch.num_rows();
    let mut columns: Vec<(&'static str, ArrayRef)> = vec![
        (
            "frame_index",
            Arc::new(Int64Array::from_iter_values(0..n as i64)),
        ),
        (
            "timestamp",
            Arc::new(Float32Array::from_iter_values(
                (0..n).map(|i| (i as f64 / f64::from(fps)) as f32),
            )),
        ),
    ];
    if batch.column_by_name(CAPTURE_TIME).is_some() {
        let captured = floats(path, batch, CAPTURE_TIME)?;
        let first = captured.first().copied().unwrap_or(0.0);
        columns.push((
            CAPTURE_TIME,
            Arc::new(Float32Array::from_iter_values(
                captured.iter().map(|t| (t - first) as f32),
            )),
        ));
    }
    Ok(columns)
}

/// The frames' `task_index` column through `tasks` (old index → index in the new set).
fn remap_tasks(path: &Path, batch: &RecordBatch, tasks: &[i64]) -> Result<ArrayRef> {
    let old = ints(path, batch, "task_index")?;
    let new: Result<Vec<i64>> = old
        .iter()
        .map(|&t| {
            tasks
                .get(t as usize)
                .copied()
                .filter(|&v| v >= 0)
                .ok_or_else(|| {
                    LeRobotError::not_a_dataset(
                        path,
                        format!("task index {t} is not in its task table"),
                    )
                })
        })
        .collect();
    Ok(Arc::new(Int64Array::from(new?)))
}

/// The data file last read (episodes packed many to a file are read once).
pub(super) struct SourceFile {
    pub(super) path: PathBuf,
    pub(super) batch: RecordBatch,
    pub(super) bytes: u64,
}

/// An output file being filled: its number, its parts so far, their bytes.
pub(super) struct Filling<T> {
    pub(super) n: u64,
    pub(super) parts: Vec<T>,
    bytes: u64,
}

impl<T> Filling<T> {
    pub(super) fn new() -> Self {
        Self {
            n: 0,
            parts: Vec::new(),
            bytes: 0,
        }
    }

    /// Whether a part of `bytes` must start the next file (the first part always fits).
    pub(super) fn full(&self, bytes: u64, limit: u64) -> bool {
        !self.parts.is_empty() && self.bytes + bytes > limit
    }

    pub(super) fn push(&mut self, part: T, bytes: u64) {
        self.parts.push(part);
        self.bytes += bytes;
    }

    /// The parts of the file just finished; the next file starts empty.
    pub(super) fn next_file(&mut self) -> Vec<T> {
        self.n += 1;
        self.bytes = 0;
        std::mem::take(&mut self.parts)
    }
}

pub(super) fn write_frames(work: &Path, n: u64, parts: &[RecordBatch]) -> Result<()> {
    let Some(first) = parts.first() else {
        return Ok(());
    };
    let batch = arrow_select::concat::concat_batches(&first.schema(), parts)?;
    let dest = data_path(work, n);
    create_parent(&dest)?;
    write_parquet(&dest, &batch)
}

pub(super) fn write_video(
    work: &Path,
    key: &str,
    n: u64,
    parts: &[(PathBuf, u64)],
    fps: u32,
) -> Result<()> {
    if parts.is_empty() {
        return Ok(());
    }
    let dest = video_path(work, key, n);
    create_parent(&dest)?;
    let parts: Vec<(&Path, u64)> = parts.iter().map(|(p, n)| (p.as_path(), *n)).collect();
    joined_video(&parts, fps, &dest)
}
