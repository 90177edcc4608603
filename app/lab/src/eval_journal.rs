//! What makes `pfp eval --json FILE` resumable: each finished episode is appended to
//! `FILE.partial` (JSON Lines: a header naming the evaluation, then one episode result per
//! line), so the same command run again runs only the episodes the journal lacks. Episodes
//! are keyed by their seed, and an episode's outcome depends on its seed alone, so a resumed
//! evaluation's results equal an uninterrupted one's. The journal is removed once FILE is
//! written.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::Context as _;

use crate::tally::EpisodeResult;

/// The journal's first line: which evaluation its results belong to.
#[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Header {
    evaluation: String,
}

/// An open journal, taking results as episodes finish (from any worker).
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

/// The journal of the summary file `json`: `FILE.partial` beside it.
fn path_for(json: &Path) -> PathBuf {
    let mut name = json.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    json.with_file_name(name)
}

/// The results a journal's text holds for `evaluation`, by seed; none when its header names
/// another evaluation. Reading stops at the first line that does not parse: the last line
/// of a journal whose writer was killed may be cut short.
fn parse(text: &str, evaluation: &str) -> (bool, BTreeMap<u64, EpisodeResult>) {
    let mut lines = text.lines();
    let same = lines
        .next()
        .and_then(|l| serde_json::from_str::<Header>(l).ok())
        .is_some_and(|h| h.evaluation == evaluation);
    if !same {
        return (false, BTreeMap::new());
    }
    let results = lines
        .map_while(|l| serde_json::from_str::<EpisodeResult>(l).ok())
        .map(|r| (r.seed, r))
        .collect();
    (true, results)
}

impl Journal {
    /// Opens the journal of `json` for `evaluation` (a text naming the policy, its file, the
    /// domain and the options that change outcomes) and returns the results it already holds.
    /// A journal of another evaluation is started over, with a warning. The journal is
    /// rewritten with the lines it keeps before it takes more.
    pub fn open(
        json: &Path,
        evaluation: &str,
    ) -> anyhow::Result<(Self, BTreeMap<u64, EpisodeResult>)> {
        let path = path_for(json);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        let (same, results) = parse(&text, evaluation);
        if !same && !text.is_empty() {
            tracing::warn!(
                "{} belongs to another evaluation (policy, model file, domain or options); starting over",
                path.display()
            );
        }
        let mut kept = serde_json::to_string(&Header {
            evaluation: evaluation.to_string(),
        })?;
        kept.push('\n');
        for r in results.values() {
            kept.push_str(&serde_json::to_string(r)?);
            kept.push('\n');
        }
        pfp_deploy::files::write_whole(&path, kept)?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        let journal = Self {
            path,
            file: Mutex::new(file),
        };
        Ok((journal, results))
    }

    /// Appends one finished episode (a single write, so a kill leaves at most one cut line).
    pub fn record(&self, result: &EpisodeResult) -> anyhow::Result<()> {
        let mut line = serde_json::to_string(result)?;
        line.push('\n');
        self.file
            .lock()
            .map_err(|_| anyhow::anyhow!("a worker panicked"))?
            .write_all(line.as_bytes())
            .with_context(|| format!("writing {}", self.path.display()))
    }

    /// Removes the journal, once the summary holding its results is written.
    pub fn finish(self) -> anyhow::Result<()> {
        std::fs::remove_file(&self.path)
            .with_context(|| format!("removing {}", self.path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(seed: u64, success: bool) -> EpisodeResult {
        EpisodeResult {
            seed,
            success,
            steps: 100 + seed as u32,
            cube_error_mm: Some(4.5),
            target_error_mm: None,
        }
    }

    #[test]
    fn results_survive_a_reopen_and_a_cut_line_is_dropped() {
        let dir = tempfile::tempdir().expect("journal");
        let json = dir.path().join("eval.json");
        let (journal, held) = Journal::open(&json, "a").expect("journal");
        assert!(held.is_empty());
        journal.record(&result(7, true)).expect("journal");
        journal.record(&result(8, false)).expect("journal");
        drop(journal);
        // A writer killed mid-line.
        let path = path_for(&json);
        assert_eq!(path, dir.path().join("eval.json.partial"));
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .expect("journal");
        f.write_all(b"{\"seed\":9,\"succ").expect("journal");
        drop(f);

        let (journal, held) = Journal::open(&json, "a").expect("journal");
        assert_eq!(
            held.into_values().collect::<Vec<_>>(),
            [result(7, true), result(8, false)]
        );
        // The cut line is gone, so the next result lands on a line of its own.
        journal.record(&result(9, true)).expect("journal");
        drop(journal);
        let (journal, held) = Journal::open(&json, "a").expect("journal");
        assert_eq!(held.keys().copied().collect::<Vec<_>>(), [7, 8, 9]);
        journal.finish().expect("journal");
        assert!(!path.exists());
    }

    #[test]
    fn another_evaluations_journal_is_started_over() {
        let dir = tempfile::tempdir().expect("journal");
        let json = dir.path().join("eval.json");
        let (journal, _) = Journal::open(&json, "policy A on train").expect("journal");
        journal.record(&result(1, true)).expect("journal");
        drop(journal);
        let (_, held) = Journal::open(&json, "policy B on train").expect("journal");
        assert!(held.is_empty());
        let (_, held) = Journal::open(&json, "policy A on train").expect("journal");
        assert!(
            held.is_empty(),
            "the other evaluation's results were dropped"
        );
    }
}
