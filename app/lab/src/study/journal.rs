//! A row's journal: the commands it ran, written as each one finishes, so that a row whose
//! steps span sittings (or checkouts, for the long rows, whose journal is kept beside their
//! finished steps) records every command it ran and the wall time of all its sittings.
//!
//! The journal lives at `<work>/journal/<id>.json`, and for a long row also at
//! `<results>/steps/journal/<id>.json` (committed). Both go once the row is recorded.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::steps::Ran;

/// Where a row's journal is written.
#[derive(Debug, Clone)]
pub struct Journal {
    work: PathBuf,
    kept: Option<PathBuf>,
}

impl Journal {
    /// The journal of row `id`; `kept_dir` (`<results>/steps`) for a long row.
    pub fn new(work: &Path, kept_dir: Option<&Path>, id: &str) -> Self {
        let name = format!("journal/{id}.json");
        Self {
            work: work.join(&name),
            kept: kept_dir.map(|d| d.join(&name)),
        }
    }

    /// Its places: the work folder's, then the kept one (if any).
    fn places(&self) -> impl Iterator<Item = &PathBuf> {
        [Some(&self.work), self.kept.as_ref()].into_iter().flatten()
    }

    /// The commands of earlier sittings: the work folder's journal, else the kept one, else
    /// none. A journal that cannot be read is an error, not an empty one: its commands would
    /// be dropped from the record.
    pub fn earlier(&self) -> anyhow::Result<Vec<Ran>> {
        let Some(path) = self.places().find(|p| p.is_file()) else {
            return Ok(Vec::new());
        };
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// Writes `ran` (every command so far, earlier sittings' first) whole, in both places.
    pub fn write(&self, ran: &[Ran]) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(ran)? + "\n";
        for path in self.places() {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            pfp_deploy::files::write_whole(path, &text)?;
        }
        Ok(())
    }

    /// Removes the journal once the row is recorded (the record holds its commands).
    pub fn remove(&self) -> anyhow::Result<()> {
        for path in self.places() {
            if path.is_file() {
                std::fs::remove_file(path)
                    .with_context(|| format!("removing {}", path.display()))?;
            }
        }
        Ok(())
    }
}

/// The wall time of the commands that earlier sittings ran.
pub fn wall_s(ran: &[Ran]) -> f64 {
    ran.iter().map(|r| r.wall_s).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_journal_written_in_one_checkout_is_read_back_in_a_fresh_one_and_removed_with_the_row() {
        let dir = tempfile::tempdir().expect("tmp");
        let (work, kept) = (dir.path().join("work"), dir.path().join("steps"));
        let journal = Journal::new(&work, Some(&kept), "act_s0");
        assert!(journal.earlier().expect("empty").is_empty());
        let ran = vec![Ran {
            command: "pfp train --arch act".into(),
            wall_s: 12.5,
        }];
        journal.write(&ran).expect("write");
        // A fresh work folder: the kept copy answers.
        std::fs::remove_dir_all(&work).expect("rm");
        let back = journal.earlier().expect("kept");
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].command, "pfp train --arch act");
        assert_eq!(wall_s(&back), 12.5);
        // A journal cut short is an error, not an empty history.
        std::fs::write(kept.join("journal/act_s0.json"), "[{\"comm").expect("write");
        assert!(journal.earlier().is_err());
        journal.write(&ran).expect("write");
        journal.remove().expect("remove");
        assert!(!kept.join("journal/act_s0.json").exists());
        assert!(!work.join("journal/act_s0.json").exists());
        // A short row has no kept copy.
        let short = Journal::new(&work, None, "pfp_s0");
        short.write(&ran).expect("write");
        assert!(work.join("journal/pfp_s0.json").is_file());
        assert!(!kept.join("journal/pfp_s0.json").exists());
    }
}
