//! Changing episodes' task texts, crash-safe: LeRobot's `modify_tasks`.
//!
//! Each episode's tasks go through a rule (a new text for chosen episodes, or a renaming of
//! one text to another). The task table is rebuilt from the texts in use, in order of first
//! appearance (a renaming onto an existing text joins the two; a text no episode uses any more
//! is dropped), each frame's `task_index` and each episode's task list follow, and the set is
//! rebuilt beside and swapped in as [`crate::delete_episodes`] does: a kill leaves the old set
//! or the new one.

use std::path::Path;

use crate::error::{LeRobotError, Result};
use crate::rebuild::{Part, fresh_work_dir, own_tasks, read_set, swap_in, write_subset};
use crate::tables::EpisodeRow;

/// A change of task texts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TaskChange {
    /// Every task of these episodes (all of them when empty) becomes this one text.
    Set { episodes: Vec<u64>, task: String },
    /// Each `(old, new)`: the text `old` becomes `new`, in every episode.
    Rename(Vec<(String, String)>),
}

/// What [`modify_tasks`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetaskReport {
    /// Episodes whose task list changed.
    pub episodes: u64,
    /// Tasks in the new table.
    pub tasks: u64,
}

/// The index of `text` in `table`, added at the end if it is not there.
fn index_of(table: &mut Vec<String>, text: &str) -> i64 {
    match table.iter().position(|t| t == text) {
        Some(i) => i as i64,
        None => {
            table.push(text.to_string());
            table.len() as i64 - 1
        }
    }
}

/// Applies `change` to the data set at `root` (see the module docs).
pub fn modify_tasks(root: &Path, change: &TaskChange) -> Result<RetaskReport> {
    let (spec, rows) = read_set(root)?;
    let (old, _) = own_tasks(root)?;
    let rule = |episode: u64, text: &str| -> String {
        match change {
            TaskChange::Set { episodes, task } => {
                if episodes.is_empty() || episodes.contains(&episode) {
                    task.clone()
                } else {
                    text.to_string()
                }
            }
            TaskChange::Rename(pairs) => pairs
                .iter()
                .find(|(from, _)| from == text)
                .map_or_else(|| text.to_string(), |(_, to)| to.clone()),
        }
    };
    match change {
        TaskChange::Set { episodes, task } => {
            if task.trim().is_empty() {
                return Err(LeRobotError::Spec("the new task text is empty".into()));
            }
            crate::rebuild::check_episodes(root, &rows, episodes)?;
        }
        TaskChange::Rename(pairs) => {
            for (from, to) in pairs {
                if !old.contains(from) {
                    return Err(LeRobotError::Spec(format!(
                        "{} has no task {from:?} (its tasks: {old:?})",
                        root.display()
                    )));
                }
                if to.trim().is_empty() {
                    return Err(LeRobotError::Spec(format!("{from:?} would become empty")));
                }
            }
        }
    }
    let mut table = Vec::new();
    let mut changed = 0;
    let mut new_rows: Vec<EpisodeRow> = Vec::with_capacity(rows.len());
    let mut maps: Vec<Vec<i64>> = Vec::with_capacity(rows.len());
    for row in &rows {
        let map: Vec<i64> = old
            .iter()
            .map(|t| index_of(&mut table, &rule(row.episode_index, t)))
            .collect();
        let mut tasks: Vec<String> = Vec::new();
        for t in &row.tasks {
            let new = rule(row.episode_index, t);
            if !tasks.contains(&new) {
                tasks.push(new);
            }
        }
        changed += u64::from(tasks != row.tasks);
        new_rows.push(EpisodeRow {
            tasks,
            ..row.clone()
        });
        maps.push(map);
    }
    // Keep only the texts some episode uses, in order of first use.
    let mut used: Vec<String> = Vec::new();
    for row in &new_rows {
        for t in &row.tasks {
            index_of(&mut used, t);
        }
    }
    let into_used: Vec<i64> = table
        .iter()
        .map(|t| used.iter().position(|u| u == t).map_or(-1, |i| i as i64))
        .collect();
    for map in &mut maps {
        for m in map.iter_mut() {
            *m = into_used[*m as usize];
        }
    }
    let work = fresh_work_dir(root)?;
    let parts: Vec<Part> = new_rows
        .iter()
        .zip(&maps)
        .map(|(row, map)| Part {
            root,
            row,
            tasks: map,
            keep: None,
        })
        .collect();
    write_subset(&parts, &used, &spec, &[], &work)?;
    swap_in(root, &work)?;
    Ok(RetaskReport {
        episodes: changed,
        tasks: used.len() as u64,
    })
}
