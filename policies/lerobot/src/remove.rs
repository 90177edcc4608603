//! Removing a feature from a data set, crash-safe: LeRobot's `remove_feature`.
//!
//! A vector feature loses its frame column and its statistics; a camera loses its videos and
//! statistics; `info.json` no longer lists it. `action` and `observation.state` (which every
//! policy here and LeRobot's need) and the frame indices LeRobot adds are refused. The set is
//! rebuilt beside and swapped in as [`crate::delete_episodes`] does: a kill leaves the old set
//! or the new one.

use std::path::Path;

use crate::error::{LeRobotError, Result};
use crate::rebuild::{fresh_work_dir, own_tasks, parts_of, read_set, swap_in, write_subset};
use crate::spec::RESERVED_KEYS;
use crate::tables::EpisodeRow;

/// Features no set may lose.
const REQUIRED: [&str; 2] = ["action", "observation.state"];

/// Removes feature `key` from the data set at `root` (see the module docs). Returns the
/// features left.
pub fn remove_feature(root: &Path, key: &str) -> Result<Vec<String>> {
    if REQUIRED.contains(&key) || RESERVED_KEYS.contains(&key) {
        return Err(LeRobotError::Spec(format!(
            "`{key}` cannot be removed: every data set needs it"
        )));
    }
    let (mut spec, rows) = read_set(root)?;
    let names = |s: &crate::spec::DatasetSpec| -> Vec<String> {
        s.vectors
            .iter()
            .map(|v| v.key.clone())
            .chain(s.cameras.iter().map(|c| c.key.clone()))
            .collect()
    };
    let before = names(&spec);
    if !before.iter().any(|k| k == key) {
        return Err(LeRobotError::Spec(format!(
            "{} has no feature `{key}` (its features: {})",
            root.display(),
            before.join(", ")
        )));
    }
    let camera = spec.cameras.iter().position(|c| c.key == key);
    spec.vectors.retain(|v| v.key != key);
    spec.cameras.retain(|c| c.key != key);
    let rows: Vec<EpisodeRow> = rows
        .into_iter()
        .map(|mut r| {
            r.stats.retain(|s| s.key != key);
            if let Some(c) = camera {
                r.videos.remove(c);
            }
            r
        })
        .collect();
    let (tasks, same) = own_tasks(root)?;
    let refs: Vec<&EpisodeRow> = rows.iter().collect();
    let parts = parts_of(root, &refs, &same);
    let work = fresh_work_dir(root)?;
    let dropped: &[&str] = if camera.is_some() { &[] } else { &[key] };
    write_subset(&parts, &tasks, &spec, dropped, &work)?;
    swap_in(root, &work)?;
    Ok(names(&spec))
}
