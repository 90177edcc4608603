//! Merging data sets into one, crash-safe: LeRobot's `merge`.
//!
//! The sets must have the same features (names, joint names, camera sizes), frame rate and
//! video codec, and the same other `meta/` files (this app's joints' units, for one): a merge
//! of sets recorded differently is refused with what differs. Their episodes are written in
//! the order given, renumbered from 0; the tasks are merged (a task text shared by two sets is
//! one task) and each frame's `task_index` follows; videos are cut and joined without
//! re-encoding and statistics recomputed, as [`crate::delete_episodes`] rebuilds a set. The new
//! set is built in a hidden sibling of its destination and renamed into place when complete;
//! the sources are never touched.

use std::path::{Path, PathBuf};

use crate::error::{IoContext as _, LeRobotError, Result};
use crate::rebuild::{
    Part, REBUILT_META, fresh_work_dir, own_tasks, read_set, rename_into_place, write_subset,
};
use crate::spec::DatasetSpec;

/// What [`merge_sets`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MergeReport {
    pub episodes: u64,
    pub frames: u64,
    pub tasks: u64,
}

/// Why `b` cannot join `a`, if it cannot.
fn difference(a: &DatasetSpec, b: &DatasetSpec) -> Option<String> {
    if a.fps != b.fps {
        return Some(format!("{} fps against {} fps", b.fps, a.fps));
    }
    if a.vectors != b.vectors {
        let names = |s: &DatasetSpec| s.vectors.iter().map(|v| v.key.clone()).collect::<Vec<_>>();
        return Some(format!(
            "vector features {:?} against {:?} (or their joint names differ)",
            names(b),
            names(a)
        ));
    }
    if a.cameras != b.cameras {
        let cams = |s: &DatasetSpec| {
            s.cameras
                .iter()
                .map(|c| format!("{} {}x{}", c.key, c.width, c.height))
                .collect::<Vec<_>>()
        };
        return Some(format!("cameras {:?} against {:?}", cams(b), cams(a)));
    }
    if a.codec != b.codec {
        return Some(format!(
            "video codec {:?} against {:?} (a merge does not re-encode)",
            b.codec, a.codec
        ));
    }
    None
}

/// The `meta/` files of a set that a rebuild carries over as they are, with their bytes.
fn other_meta_files(root: &Path) -> Result<Vec<(std::ffi::OsString, Vec<u8>)>> {
    let meta = root.join("meta");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&meta).at(&meta)? {
        let entry = entry.at(&meta)?;
        let name = entry.file_name();
        if entry.file_type().at(&meta)?.is_file()
            && !REBUILT_META.iter().any(|r| name == std::ffi::OsStr::new(r))
        {
            out.push((name, std::fs::read(entry.path()).at(&entry.path())?));
        }
    }
    out.sort();
    Ok(out)
}

/// Merges the data sets `sources`, in that order, into a new set at `out` (see the module
/// docs).
pub fn merge_sets(sources: &[PathBuf], out: &Path) -> Result<MergeReport> {
    if sources.len() < 2 {
        return Err(LeRobotError::Spec(
            "a merge needs two data sets or more".into(),
        ));
    }
    if out.exists() {
        return Err(LeRobotError::Spec(format!(
            "{} already exists: give a new folder for the merged set",
            out.display()
        )));
    }
    let mut sets = Vec::with_capacity(sources.len());
    for root in sources {
        let (spec, rows) = read_set(root)?;
        let (tasks, _) = own_tasks(root)?;
        sets.push((root.as_path(), spec, rows, tasks, other_meta_files(root)?));
    }
    let (first, spec) = (sets[0].0, sets[0].1.clone());
    for (root, s, _, _, meta) in &sets[1..] {
        if let Some(why) = difference(&spec, s) {
            return Err(LeRobotError::Spec(format!(
                "cannot merge {} into {}: {why}",
                root.display(),
                first.display()
            )));
        }
        if *meta != sets[0].4 {
            return Err(LeRobotError::Spec(format!(
                "cannot merge {} into {}: their other meta/ files differ (such as the joints' \
                 units); convert one first",
                root.display(),
                first.display()
            )));
        }
    }
    // Tasks in order of first appearance; each set's indices mapped onto them.
    let mut tasks: Vec<String> = Vec::new();
    let maps: Vec<Vec<i64>> = sets
        .iter()
        .map(|(_, _, _, own, _)| {
            own.iter()
                .map(|t| match tasks.iter().position(|m| m == t) {
                    Some(i) => i as i64,
                    None => {
                        tasks.push(t.clone());
                        tasks.len() as i64 - 1
                    }
                })
                .collect()
        })
        .collect();
    let parts: Vec<Part> = sets
        .iter()
        .zip(&maps)
        .flat_map(|((root, _, rows, _, _), map)| {
            rows.iter().map(move |row| Part {
                root,
                row,
                tasks: map,
                keep: None,
            })
        })
        .collect();
    let work = fresh_work_dir(out)?;
    let frames = write_subset(&parts, &tasks, &spec, &[], &work)?;
    rename_into_place(&work, out)?;
    Ok(MergeReport {
        episodes: parts.len() as u64,
        frames,
        tasks: tasks.len() as u64,
    })
}
