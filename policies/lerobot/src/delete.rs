//! Deleting episodes from a data set, crash-safe: the kept episodes are rebuilt as a new set
//! beside the old one and swapped in atomically ([`crate::rebuild`]); a kill at any point
//! leaves the data set folder holding either the old set or the new one.

use std::path::Path;

use crate::error::{LeRobotError, Result};
use crate::rebuild::{
    check_episodes, fresh_work_dir, own_tasks, parts_of, read_set, swap_in, write_subset,
};
use crate::tables::EpisodeRow;

/// What [`delete_episodes`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeleteReport {
    pub kept: u64,
    pub deleted: u64,
    pub frames: u64,
}

/// Deletes episodes `delete` from the data set at `root` (see the module docs).
pub fn delete_episodes(root: &Path, delete: &[u64]) -> Result<DeleteReport> {
    let work = fresh_work_dir(root)?;
    let (spec, rows) = read_set(root)?;
    check_episodes(root, &rows, delete)?;
    let kept: Vec<&EpisodeRow> = rows
        .iter()
        .filter(|r| !delete.contains(&r.episode_index))
        .collect();
    if kept.is_empty() {
        return Err(LeRobotError::Spec(
            "deleting every episode would leave no data set; remove the folder instead".into(),
        ));
    }
    let (tasks, same) = own_tasks(root)?;
    let parts = parts_of(root, &kept, &same);
    let frames = write_subset(&parts, &tasks, &spec, &[], &work)?;
    swap_in(root, &work)?;
    Ok(DeleteReport {
        kept: kept.len() as u64,
        deleted: delete.len() as u64,
        frames,
    })
}
