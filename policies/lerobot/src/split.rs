//! Splitting a data set in two, crash-safe: LeRobot's `split`.
//!
//! Each part is written as a complete data set in a hidden sibling of its destination, the way
//! [`crate::delete_episodes`] rebuilds a set (episodes renumbered from 0, frames and videos
//! packed again without re-encoding, tasks and the tool's own `meta/` files kept, statistics
//! recomputed), then renamed into place. The source set is never touched, and a kill leaves
//! each destination either absent or complete (a leftover hidden sibling is removed by the
//! next run).

use std::path::Path;

use crate::error::{LeRobotError, Result};
use crate::rebuild::{
    check_episodes, fresh_work_dir, own_tasks, parts_of, read_set, rename_into_place, write_subset,
};
use crate::tables::EpisodeRow;

/// What [`split_episodes`] wrote: episodes and frames of each part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitReport {
    pub episodes: [u64; 2],
    pub frames: [u64; 2],
}

/// Writes episodes `first` of the data set at `root` to `out` and every other episode to
/// `rest` (see the module docs). Both parts must have an episode, and neither destination
/// may exist.
pub fn split_episodes(root: &Path, first: &[u64], out: &Path, rest: &Path) -> Result<SplitReport> {
    for dest in [out, rest] {
        if dest.exists() {
            return Err(LeRobotError::Spec(format!(
                "{} already exists: give a new folder for each part",
                dest.display()
            )));
        }
    }
    let (spec, rows) = read_set(root)?;
    check_episodes(root, &rows, first)?;
    let (a, b): (Vec<&EpisodeRow>, Vec<&EpisodeRow>) =
        rows.iter().partition(|r| first.contains(&r.episode_index));
    if a.is_empty() || b.is_empty() {
        return Err(LeRobotError::Spec(format!(
            "a split needs episodes in both parts ({} of {} chosen)",
            a.len(),
            rows.len()
        )));
    }
    let (tasks, same) = own_tasks(root)?;
    let mut frames = [0; 2];
    for (i, (rows, dest)) in [(&a, out), (&b, rest)].into_iter().enumerate() {
        let work = fresh_work_dir(dest)?;
        let parts = parts_of(root, rows, &same);
        frames[i] = write_subset(&parts, &tasks, &spec, &[], &work)?;
        rename_into_place(&work, dest)?;
    }
    Ok(SplitReport {
        episodes: [a.len() as u64, b.len() as u64],
        frames,
    })
}

/// The first `round(fraction · n)` episodes of a set of `n`, at least one and at most `n − 1`.
///
/// # Errors
/// If `fraction` is not strictly between 0 and 1, or the set has fewer than 2 episodes.
pub fn first_fraction(n: u64, fraction: f64) -> Result<Vec<u64>> {
    if !(fraction > 0.0 && fraction < 1.0) || n < 2 {
        return Err(LeRobotError::Spec(format!(
            "--fraction must lie strictly between 0 and 1 and the set needs 2 episodes \
             (got {fraction} of {n})"
        )));
    }
    let k = ((fraction * n as f64).round() as u64).clamp(1, n - 1);
    Ok((0..k).collect())
}
