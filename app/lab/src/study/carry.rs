//! Small records of the rows that take longer than one sitting (ACT's: six to eight hours on
//! two cores), kept beside the results. The work folder is not committed; this copy is, so
//! it holds no weights.
//!
//! What is kept, under `<results>/steps/` at the output's path within the work folder:
//! - a training stage (a step marked done by `train_report.json`): its folder's small files
//!   (its report, which the row records, its configuration and its normalisation stats), less
//!   the weights, the trainer's resumable state and its lock;
//! - any other finished output of such a row (an evaluation's JSON, DAgger's record).
//!
//! Without its weights a kept stage cannot be gone on from: a run cut short resumes from the
//! work folder's own checkpoints where they survive, and otherwise from the start of the row.
//! The kept records come back only while the row's model survives in the work folder.
//!
//! A kept JSON file names the work folder as the repository does (`out/study/…`), not by
//! this machine's absolute path: the copy is committed.
//!
//! A step that was interrupted is not kept: the trainer's and the evaluator's own resume
//! cover an interruption within one sitting.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

/// Where the work folder is, how kept files name it, and where its kept copies go
/// (`<results>/steps`).
#[derive(Debug, Clone)]
pub struct Store {
    pub work: PathBuf,
    /// The work folder relative to the repository (itself when it lies outside).
    pub shown: PathBuf,
    pub dir: PathBuf,
}

impl Store {
    pub fn new(work: &Path, results: &Path, repo: &Path) -> Self {
        Self {
            work: work.to_path_buf(),
            shown: work.strip_prefix(repo).unwrap_or(work).to_path_buf(),
            dir: results.join("steps"),
        }
    }
}

/// The files that are not kept: the weights, the trainer's resumable state and its lock.
const NOT_KEPT: [&str; 4] = [
    "model.safetensors",
    "act_state.safetensors",
    "act_state.json",
    "act.lock",
];
/// The file that marks a training stage's folder finished.
const STAGE_DONE: &str = "train_report.json";

fn kept_path(store: &Store, output: &Path) -> Option<PathBuf> {
    let rel = output.strip_prefix(&store.work).ok()?;
    Some(store.dir.join(rel))
}

/// What `output` (a step's done-marker or a model folder) stands for: a training stage's
/// folder, or the file itself.
fn unit(output: &Path) -> &Path {
    match output.parent() {
        Some(dir) if output.file_name().is_some_and(|n| n == STAGE_DONE) => dir,
        _ => output,
    }
}

/// How a copy treats the work folder's path: kept JSON names it as the repository does.
type Rename<'a> = Option<(&'a Path, &'a Path)>;

/// `text` (JSON) with the path `from` replaced by `to` in its strings, as JSON escapes them;
/// everything else is left byte for byte (a LeRobot config keeps its key order).
fn renamed(text: &str, from: &Path, to: &Path) -> anyhow::Result<String> {
    let escaped = |p: &Path| -> anyhow::Result<String> {
        let quoted = serde_json::to_string(&p.display().to_string())?;
        Ok(quoted.trim_matches('"').to_string())
    };
    Ok(text.replace(&escaped(from)?, &escaped(to)?))
}

/// Copies a file through a temporary name, so that a copy cut short is never taken for whole;
/// a JSON file with `rename` has the work folder's path rewritten.
fn copy_file(from: &Path, to: &Path, rename: Rename) -> anyhow::Result<()> {
    if let Some(dir) = to.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    match rename {
        Some((work, shown)) if from.extension().is_some_and(|e| e == "json") => {
            let text = std::fs::read_to_string(from)
                .with_context(|| format!("reading {}", from.display()))?;
            pfp_deploy::files::write_whole(to, renamed(&text, work, shown)?)
        }
        _ => pfp_deploy::files::copy_whole(from, to),
    }
}

/// Copies the folder `from` to `to`, file by file (one level, as checkpoint folders are),
/// skipping [`NOT_KEPT`] and writing [`STAGE_DONE`] last: a copy cut short has no marker.
fn copy_folder(from: &Path, to: &Path, rename: Rename) -> anyhow::Result<()> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry?;
        let name = entry.file_name();
        if entry.file_type()?.is_file() && !NOT_KEPT.iter().any(|n| name == *n) {
            names.push(name);
        }
    }
    names.sort_by_key(|n| n == STAGE_DONE);
    for name in names {
        copy_file(&from.join(&name), &to.join(&name), rename)?;
    }
    Ok(())
}

fn copy_unit(from: &Path, to: &Path, rename: Rename) -> anyhow::Result<()> {
    if from.is_dir() {
        copy_folder(from, to, rename)
    } else {
        copy_file(from, to, rename)
    }
}

/// Keeps a copy of `output` (a finished step's done-marker, or a model folder), less its
/// weights, unless one is kept already.
pub fn keep(store: &Store, output: &Path) -> anyhow::Result<()> {
    let Some(kept) = kept_path(store, output) else {
        return Ok(());
    };
    if kept.exists() || !output.exists() {
        return Ok(());
    }
    let rename = Some((store.work.as_path(), store.shown.as_path()));
    copy_unit(unit(output), unit(&kept), rename)?;
    tracing::info!("kept {} in {}", output.display(), kept.display());
    Ok(())
}

/// Puts the kept copy of `output` back into the work folder when the work folder lacks it;
/// true when it did.
pub fn restore(store: &Store, output: &Path) -> anyhow::Result<bool> {
    let Some(kept) = kept_path(store, output) else {
        return Ok(false);
    };
    if output.exists() || !kept.exists() {
        return Ok(false);
    }
    copy_unit(unit(&kept), unit(output), None)?;
    println!(
        "[study] restored {} from {}",
        output.display(),
        kept.display()
    );
    Ok(true)
}

/// Removes what is kept for a row once the row is recorded: its result holds the
/// evaluations. The stages' small records stay.
pub fn forget_outputs(store: &Store, outputs: &[PathBuf]) -> anyhow::Result<()> {
    for output in outputs {
        if let Some(kept) = kept_path(store, output)
            && kept.is_file()
            && output.file_name().is_some_and(|n| n != STAGE_DONE)
        {
            std::fs::remove_file(&kept).with_context(|| format!("removing {}", kept.display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paths(root: &Path) -> Store {
        Store::new(&root.join("work"), &root.join("results"), root)
    }

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
        std::fs::write(path, text).expect("write");
    }

    #[test]
    fn a_finished_stage_is_kept_without_its_weights_and_state_and_restored_as_records() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = paths(dir.path());
        let stage = p.work.join("runs/act_s0/stage1");
        write(&stage.join("model.safetensors"), "weights");
        // Key order as written: a kept file without the work folder's path is copied as is.
        let config = r#"{"type": "act", "input_features": {"b": 1, "a": 2}}"#;
        write(&stage.join("config.json"), config);
        write(&stage.join("act_state.safetensors"), "moments");
        write(&stage.join("act.lock"), "");
        let done = stage.join(STAGE_DONE);
        // Not finished: nothing is kept.
        keep(&p, &done).expect("keep");
        assert!(!p.dir.exists());
        write(&done, "{\"steps\": 1}");
        keep(&p, &done).expect("keep");
        let kept = p.dir.join("runs/act_s0/stage1");
        assert!(kept.join(STAGE_DONE).is_file() && kept.join("config.json").is_file());
        assert!(
            !kept.join("model.safetensors").exists(),
            "weights are never kept"
        );
        assert!(!kept.join("act_state.safetensors").exists() && !kept.join("act.lock").exists());
        assert_eq!(
            std::fs::read_to_string(kept.join("config.json")).expect("read"),
            config
        );

        let eval = p.work.join("evals/act_s0_train.json");
        let policy = p.work.join("runs/act_s0/stage1");
        let json = serde_json::json!({"success": 1, "policy": policy.display().to_string()});
        write(&eval, &json.to_string());
        keep(&p, &eval).expect("keep");
        // The kept copy names the work folder as the repository does, not by its full path.
        let kept_eval: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(p.dir.join("evals/act_s0_train.json")).expect("read"),
        )
        .expect("json");
        assert_eq!(kept_eval["policy"], "work/runs/act_s0/stage1");
        assert_eq!(kept_eval["success"], 1);

        // A fresh work folder: both records come back, the stage without weights or state.
        std::fs::remove_dir_all(&p.work).expect("rm");
        assert!(restore(&p, &done).expect("restore"));
        assert!(restore(&p, &eval).expect("restore"));
        assert!(done.is_file() && stage.join("config.json").is_file());
        assert!(!stage.join("model.safetensors").exists());
        assert!(!stage.join("act_state.safetensors").exists());
        let back: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&eval).expect("read")).expect("json");
        assert_eq!(back, kept_eval);
        // Present already: nothing to restore.
        assert!(!restore(&p, &done).expect("restore"));

        // Once the row is recorded the evaluation's copy goes; the stage stays.
        forget_outputs(&p, &[eval, done]).expect("forget");
        assert!(!p.dir.join("evals/act_s0_train.json").exists());
        assert!(kept.join(STAGE_DONE).is_file());
    }
}
