//! Runs the study: each row's steps as `pfp` subcommands (this same binary), skipping every
//! step whose output exists and every row whose result is already recorded. A row's result
//! (both evaluations, the command lines, their wall times, the git revision and the machine)
//! is written atomically to `<results>/runs/<id>.json`; those files are the study's cache and
//! are committed, so a finished row is never run again, in any checkout.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::Context as _;
use serde_json::{Value, json};

use super::carry;
use super::journal::{self, Journal};
use super::plan::{Row, Source};
use super::row_steps::{eval_step, model_steps};
use crate::steps::{Ran, Step};

/// Where the study works and records.
#[derive(Debug, Clone)]
pub struct Paths {
    /// Data, training runs and model files (large; not committed).
    pub work: PathBuf,
    /// Row results, `results.json` and the report (committed).
    pub results: PathBuf,
    pub repo: PathBuf,
}

impl Paths {
    pub fn row_file(&self, id: &str) -> PathBuf {
        self.results.join("runs").join(format!("{id}.json"))
    }
}

/// Runs `step` unless it is done, recording it in `ran` and the row's journal.
fn run_step(
    step: &Step,
    paths: &Paths,
    ran: &mut Vec<Ran>,
    journal: &Journal,
) -> anyhow::Result<()> {
    if let Some(r) = crate::steps::run(step, "study", &paths.work, &paths.repo)? {
        ran.push(r);
        journal.write(ran)?;
    }
    Ok(())
}

fn git_revision(repo: &Path) -> String {
    Command::new("git")
        .arg("-C")
        .arg(repo)
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(
            || "unknown".into(),
            |o| String::from_utf8_lossy(&o.stdout).trim().to_string(),
        )
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    format!("{cpu}, {cores} cores")
}

/// Stored and packed sizes of a model file: the file's bytes, and with `bits`-bit weights
/// packed tightly (the int8 weight tensors hold one byte per weight).
fn sizes(model: &Path, bits: u8) -> anyhow::Result<(u64, u64)> {
    let bytes = std::fs::read(model).with_context(|| format!("reading {}", model.display()))?;
    let file = bytes.len() as u64;
    if bits >= 8 {
        return Ok((file, file));
    }
    let proto = pfp_onnx::decode(&bytes)?;
    let weights: u64 = proto
        .graph
        .iter()
        .flat_map(|g| &g.initializer)
        .filter(|t| t.data_type == Some(pfp_onnx::pb::data_type::INT8))
        .map(|t| t.dims.iter().product::<i64>().max(0) as u64)
        .sum();
    Ok((file, file - weights * u64::from(8 - bits) / 8))
}

/// Whether a long row's finished `step` is kept ([`carry`]): all but the collection of
/// demonstrations, which is large and collects again in minutes (its marker alone, restored,
/// would stand for data that is not there).
fn kept_step(step: &Step) -> bool {
    step.args.first().is_some_and(|a| a != "collect")
}

/// Runs `row` to its recorded result (a no-op when it is recorded).
pub fn run_row(row: &Row, paths: &Paths) -> anyhow::Result<()> {
    let record = paths.row_file(&row.id);
    if record.exists() {
        println!("[study] {}: recorded", row.id);
        return Ok(());
    }
    println!("[study] {}: {}", row.id, row.label);
    let started = Instant::now();
    let (steps, model) = model_steps(row, &paths.work, &paths.repo);
    let evals_dir = paths.work.join("evals");
    let eval_files = ["train", "target"].map(|d| evals_dir.join(format!("{}_{d}.json", row.id)));
    // The long rows' finished steps are kept with the results ([`carry`]).
    let long = matches!(row.source, Source::Act { .. });
    let store = carry::Store::new(&paths.work, &paths.results, &paths.repo);
    // Commands of earlier sittings (and, for a long row, checkouts) come first in the record.
    let journal = Journal::new(&paths.work, long.then_some(store.dir.as_path()), &row.id);
    let mut ran = journal.earlier()?;
    let earlier_wall_s = journal::wall_s(&ran);
    // What marks the model made: an ACT folder is whole once its training report is in it.
    let model_done = if long {
        model.join("train_report.json")
    } else {
        model.clone()
    };
    // Records made in an earlier checkout, kept with the results: their commands ran there.
    // They hold no weights, so they come back only while the model is in the work folder;
    // without it the row runs again from its work folder's checkpoints or from the start.
    let mut restored = Vec::new();
    if long && model_done.exists() {
        let outputs = steps.iter().filter(|s| kept_step(s)).map(|s| &s.done_when);
        for output in outputs.chain([&model_done]).chain(&eval_files) {
            if carry::restore(&store, output)? {
                let rel = output.strip_prefix(&paths.work).unwrap_or(output);
                restored.push(rel.display().to_string());
            }
        }
    }
    // With the model there, the steps that make it have nothing to add (the demonstrations,
    // which are not kept, would be collected again for nothing).
    let model_steps_due = !model_done.exists();
    for step in steps.iter().filter(|_| model_steps_due) {
        if let Some(parent) = step.done_when.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        run_step(step, paths, &mut ran, &journal)?;
        if long && kept_step(step) {
            carry::keep(&store, &step.done_when)?;
        }
    }
    if long {
        carry::keep(&store, &model_done)?;
    }
    std::fs::create_dir_all(&evals_dir)?;
    let mut evals = serde_json::Map::new();
    for (domain, json_path) in ["train", "target"].into_iter().zip(&eval_files) {
        run_step(
            &eval_step(row, &model, domain, json_path),
            paths,
            &mut ran,
            &journal,
        )?;
        if long {
            carry::keep(&store, json_path)?;
        }
        let text = std::fs::read_to_string(json_path)
            .with_context(|| format!("reading {}", json_path.display()))?;
        let mut eval: Value = serde_json::from_str(&text)?;
        if let Some(obj) = eval.as_object_mut() {
            // The file path is this machine's; the row says what it was.
            obj.remove("policy");
        }
        evals.insert(domain.into(), eval);
    }
    let bits = match row.source {
        Source::Shipped { bits } => bits,
        Source::Trained(_) => 8,
        Source::Act { .. } => 32,
    };
    let (file_bytes, packed_bytes) = match row.source {
        // A checkpoint folder: its weights file.
        Source::Act { .. } => {
            let b = std::fs::metadata(model.join("model.safetensors"))?.len();
            (b, b)
        }
        _ => sizes(&model, bits)?,
    };
    let (arch, params, recipe) = match row.source {
        Source::Trained(r) => (
            json!(r.arch),
            r.arch.param_count(),
            json!({"arch": r.arch, "seed": r.seed, "lambda_priv": r.lambda, "blind": r.blind,
                   "dagger_rounds": if r.dagger { super::plan::DAGGER_ROUNDS } else { 0 }}),
        ),
        Source::Shipped { .. } => (
            json!(pfp_net::Arch::Pfp),
            pfp_net::PARAM_COUNT,
            json!({"model": "assets/models/pfp_fp32.onnx"}),
        ),
        Source::Act { dagger } => {
            let ck = pfp_act::Checkpoint::open(&model)?;
            let run: serde_json::Value =
                serde_json::from_slice(&std::fs::read(model.join("act_run.json"))?)?;
            // Each training stage's own time over all its invocations: a resumed row's
            // `wall_s` holds only its last invocation.
            let mut stages = Vec::new();
            for step in steps
                .iter()
                .filter(|s| s.done_when.ends_with("train_report.json"))
            {
                let path = &step.done_when;
                let text =
                    std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
                let report: Value = serde_json::from_slice(&text)?;
                stages.push(json!({"steps": report["steps"], "seconds": report["total_seconds"]}));
            }
            (
                json!("act"),
                ck.parameters,
                json!({"arch": "act", "seed": 0, "spec": run["spec"], "config": run["config"],
                       "stages": super::plan::ACT_STAGES.iter().enumerate()
                           .map(|(k, (steps, lr))| json!({"steps": steps, "lr": lr, "seed": k}))
                           .collect::<Vec<_>>(),
                       "dagger_rounds": if dagger { super::plan::DAGGER_ROUNDS } else { 0 },
                       "dagger_steps_per_round": super::plan::ACT_DAGGER_STEPS,
                       "training_stages": stages}),
            )
        }
    };
    let result = json!({
        "id": row.id,
        "table": row.table,
        "label": row.label,
        "arch": arch,
        "parameters": params,
        "bits": bits,
        "file_bytes": file_bytes,
        "packed_bytes": packed_bytes,
        "recipe": recipe,
        "episodes_per_domain": row.episodes,
        "eval_seed": super::plan::EVAL_SEED,
        "evals": evals,
        "commands": ran,
        "restored": restored,
        // This sitting's time and the earlier sittings' commands.
        "wall_s": earlier_wall_s + started.elapsed().as_secs_f64(),
        "git_revision": git_revision(&paths.repo),
        "machine": machine(),
    });
    let dir = paths.results.join("runs");
    std::fs::create_dir_all(&dir)?;
    // One line: the per-episode results are long, and a row is written once.
    pfp_deploy::files::write_whole(&record, serde_json::to_string(&result)? + "\n")?;
    if long {
        let done: Vec<_> = steps.iter().map(|s| s.done_when.clone()).collect();
        carry::forget_outputs(&store, &[&done[..], &eval_files].concat())?;
    }
    journal.remove()?;
    println!("[study] {}: recorded in {}", row.id, record.display());
    Ok(())
}

/// Every recorded row, in plan order.
pub fn recorded(rows: &[Row], paths: &Paths) -> anyhow::Result<Vec<Value>> {
    let mut out = Vec::new();
    for row in rows {
        let p = paths.row_file(&row.id);
        if p.exists() {
            let text = std::fs::read_to_string(&p)?;
            out.push(serde_json::from_str(&text).with_context(|| format!("{}", p.display()))?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
        std::fs::write(path, text).expect("write");
    }

    #[test]
    fn an_act_row_whose_model_survives_is_recorded_from_the_kept_records_without_running_one() {
        let dir = tempfile::tempdir().expect("tmp");
        let paths = Paths {
            work: dir.path().join("work"),
            results: dir.path().join("results"),
            repo: dir.path().to_path_buf(),
        };
        let row = super::super::plan::rows()
            .into_iter()
            .find(|r| r.id == "act_s0")
            .expect("act_s0");
        let (steps, model) = model_steps(&row, &paths.work, &paths.repo);
        let store = carry::Store::new(&paths.work, &paths.results, &paths.repo);
        let kept = |p: &Path| {
            store
                .dir
                .join(p.strip_prefix(&paths.work).expect("in the work folder"))
        };
        // As an earlier sitting left them: the model in the work folder; every stage's
        // report and both evaluations kept; no demonstrations.
        let stages: Vec<_> = steps
            .iter()
            .filter(|s| s.done_when.ends_with("train_report.json"))
            .collect();
        assert_eq!(stages.len(), 4);
        assert!(!kept_step(&steps[0]) && steps[0].args[0] == "collect");
        assert!(steps[1..].iter().all(kept_step));
        for s in &stages {
            write(&kept(&s.done_when), r#"{"steps": 5, "total_seconds": 7.5}"#);
        }
        pfp_act::fixture::Fixture::tiny()
            .write(&model)
            .expect("checkpoint");
        write(&model.join("act_run.json"), r#"{"spec": {}, "config": {}}"#);
        write(
            &model.join("train_report.json"),
            r#"{"steps": 5, "total_seconds": 7.5}"#,
        );
        for d in ["train", "target"] {
            let eval = paths.work.join(format!("evals/act_s0_{d}.json"));
            write(&kept(&eval), r#"{"successes": 3, "policy": "elsewhere"}"#);
        }

        // One command ran in an earlier checkout: its journal is kept.
        write(
            &store.dir.join("journal/act_s0.json"),
            r#"[{"command": "pfp eval --domain train", "wall_s": 30.0}]"#,
        );

        run_row(&row, &paths).expect("recorded");

        let text = std::fs::read_to_string(paths.row_file("act_s0")).expect("record");
        let record: Value = serde_json::from_str(&text).expect("json");
        // Nothing ran here; the earlier checkout's command is in the record, with its time.
        assert_eq!(record["commands"].as_array().map(Vec::len), Some(1));
        assert_eq!(record["commands"][0]["command"], "pfp eval --domain train");
        assert!(record["wall_s"].as_f64().is_some_and(|w| w >= 30.0));
        assert!(!store.dir.join("journal/act_s0.json").exists());
        // Three stages' reports (the last one is the model's own) and both evaluations.
        assert_eq!(record["restored"].as_array().map(Vec::len), Some(3 + 2));
        assert_eq!(record["evals"]["target"]["successes"], 3);
        assert!(record["evals"]["train"].get("policy").is_none());
        let times = &record["recipe"]["training_stages"];
        assert_eq!(times.as_array().map(Vec::len), Some(4));
        assert_eq!(times[3]["seconds"], 7.5);
        // The demonstrations were not collected again for nothing.
        assert!(!paths.work.join("data").exists());
        // Recorded: the evaluations' copies go; the stages' records stay, and no weights
        // were ever copied beside the results.
        assert!(!kept(&paths.work.join("evals/act_s0_train.json")).exists());
        assert!(kept(&stages[0].done_when).is_file());
        assert!(!kept(&model).join("model.safetensors").exists());
    }
}
