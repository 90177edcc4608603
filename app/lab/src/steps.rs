//! Long pipelines as `pfp` subcommands of this same binary (the study, `pfp adapt`): each step
//! is skipped when the file that marks it done exists, so an interrupted pipeline resumes
//! where it stopped. Each step's output goes to a numbered log file.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::Context as _;

/// A command to run (arguments of `pfp`) and the file that marks it done.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub args: Vec<String>,
    pub done_when: PathBuf,
}

pub fn step(done_when: PathBuf, args: &[&str]) -> Step {
    Step {
        args: args.iter().map(|s| s.to_string()).collect(),
        done_when,
    }
}

/// A path as a step's argument (steps are `pfp` arguments; paths here are UTF-8).
pub fn arg(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// Collection of `episodes` oracle demonstrations of `domain` from `seed` into `out`, with
/// the action noise that shows the student states off the oracle's path.
pub fn collect(domain: &str, episodes: u64, seed: u64, out: &Path) -> Step {
    let (episodes, seed) = (episodes.to_string(), seed.to_string());
    step(
        out.join("collect.done"),
        &[
            "collect",
            "--domain",
            domain,
            "--episodes",
            &episodes,
            "--seed",
            &seed,
            "--action-noise",
            "0.5",
            "--out",
            arg(out),
        ],
    )
}

/// Export of a trained `model` to `fp32` and its 8-bit quantization to `int8`.
pub fn ship(model: &Path, fp32: &Path, int8: &Path) -> [Step; 2] {
    let s = |p: &Path| arg(p).to_string();
    [
        Step {
            args: ["export", "--model", &s(model), "--out", &s(fp32)]
                .map(String::from)
                .into(),
            done_when: fp32.to_path_buf(),
        },
        Step {
            args: [
                "quantize",
                "--model",
                &s(fp32),
                "--bits",
                "8",
                "--out",
                &s(int8),
            ]
            .map(String::from)
            .into(),
            done_when: int8.to_path_buf(),
        },
    ]
}

/// One command that ran, for the record.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Ran {
    pub command: String,
    pub wall_s: f64,
}

fn pfp() -> anyhow::Result<PathBuf> {
    std::env::current_exe().context("finding the pfp binary")
}

/// Runs `step` unless it is done (`None` then); its output goes to a log file under
/// `work/logs`. Progress lines start with `[label]`; command lines are recorded relative to
/// `repo`, as a user would type them there.
pub fn run(step: &Step, label: &str, work: &Path, repo: &Path) -> anyhow::Result<Option<Ran>> {
    let root = format!("{}/", repo.display());
    let command = format!("pfp {}", step.args.join(" ")).replace(&root, "");
    if step.done_when.exists() {
        tracing::debug!("done already: {command}");
        return Ok(None);
    }
    let logs = work.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let log_path = logs.join(format!("{:04}.log", log_count(&logs)));
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("creating {}", log_path.display()))?;
    println!("[{label}] {command}");
    let started = Instant::now();
    let status = Command::new(pfp()?)
        .args(&step.args)
        .env("PFP_ROOT", repo)
        .stdin(Stdio::null())
        .stdout(log.try_clone().context("log file")?)
        .stderr(log)
        .status()
        .with_context(|| format!("starting {command}"))?;
    let wall_s = started.elapsed().as_secs_f64();
    anyhow::ensure!(
        status.success(),
        "{command} failed ({status}); its output is in {}",
        log_path.display()
    );
    if !step.done_when.exists() {
        // Commands that leave no single output file (collection) get a marker.
        std::fs::write(&step.done_when, format!("{command}\n"))
            .with_context(|| format!("writing {}", step.done_when.display()))?;
    }
    println!("[{label}]   done in {wall_s:.0} s");
    Ok(Some(Ran { command, wall_s }))
}

fn log_count(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |d| d.count())
}

/// The strong augmentation of the shipped model's last stage (shift, zoom, colour, hue), as
/// `pfp train` flags.
pub const STRONG_AUG: [&str; 8] = [
    "--shift-px",
    "6",
    "--zoom",
    "0.15",
    "--color-jitter",
    "0.4",
    "--hue-mix",
    "0.4",
];
