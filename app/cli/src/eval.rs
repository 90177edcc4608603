use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context as _;

use pfp_deploy::policy::PolicyChoice;
use pfp_lab::eval_journal::Journal;
use pfp_lab::rollout::run_episodes;
use pfp_lab::stats::wilson95;
use pfp_lab::tally::{EpisodeResult, Evaluation, StepTimesMs};

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// `oracle` (the privileged scripted teacher), `nominal` (the blind probe: the oracle's
    /// script on the nominal cube and target positions), a policy file (`native:FILE.onnx`
    /// runs a quantized ONNX file on the native int8 engine instead of ONNX Runtime) or a
    /// LeRobot ACT checkpoint folder (state and actions in degrees, the gripper in percent).
    #[arg(long)]
    policy: String,
    /// Domain name from assets/domains.toml (`train` or `target`), or a domain file (`.toml`).
    #[arg(long, default_value = "train")]
    domain: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Seed of the first episode; episode i uses seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: the machine's cores). Results do not depend on it.
    #[arg(long)]
    workers: Option<usize>,
    /// Episodes per worker stepped in lockstep with one batched inference per step (learned
    /// policies without memory; 1: one at a time). Results do not depend on it. On a 2-core
    /// machine it is no faster for the PFP (its inference is compute-bound; rendering takes
    /// most of a step), so the default is 1.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
    batch: u64,
    /// Also write the summary (and per-episode results) as JSON. The evaluation is then
    /// resumable: finished episodes go to `FILE.partial` as they end, and the same command run
    /// again runs only the episodes it lacks (the journal is removed once FILE is written).
    #[arg(long)]
    json: Option<PathBuf>,
    /// For an ACT checkpoint (its inference always runs on the worker's own thread here, so
    /// results are deterministic).
    #[command(flatten)]
    act: pfp_deploy::act_options::ActArgs,
    #[command(flatten)]
    engine: pfp_deploy::engine::EngineArgs,
}

/// The evaluation summary written by `--json`.
#[derive(Debug, serde::Serialize)]
pub struct EvalSummary {
    pub policy: String,
    /// The engine that ran a model file (`ort`, `ort-integer`, `native-KERNEL`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub engine: Option<String>,
    pub domain: String,
    pub episodes: usize,
    pub seed: u64,
    pub successes: usize,
    pub success_rate: f64,
    pub wilson95: [f64; 2],
    pub mean_steps: f64,
    /// Throughput and step times below are over the episodes this run ran (`measured`), not
    /// those a resumed run took from its journal.
    pub steps_per_s: f64,
    pub episodes_per_min: f64,
    /// Episodes this run ran; the others came from the journal of an interrupted run.
    pub measured: usize,
    pub workers: usize,
    /// Episodes per worker in lockstep (1 for the scripted drivers).
    pub batch: usize,
    /// Where a step's time went, in one worker's milliseconds: rendering the observation,
    /// the policy (inference or the scripted driver), the simulator's step.
    pub time_per_step_ms: StepTimesMs,
    /// Mean predicted-position errors (learned policies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionSummary>,
    pub results: Vec<EpisodeResult>,
}

/// Mean per-episode perception errors, over all, successful and failed episodes (mm).
#[derive(Debug, serde::Serialize)]
pub struct PerceptionSummary {
    pub cube_error_mm: ErrorSplit,
    pub target_error_mm: ErrorSplit,
}

#[derive(Debug, serde::Serialize)]
pub struct ErrorSplit {
    pub all: Option<f64>,
    pub successful: Option<f64>,
    pub failed: Option<f64>,
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

fn split(results: &[EpisodeResult], get: fn(&EpisodeResult) -> Option<f64>) -> ErrorSplit {
    ErrorSplit {
        all: mean(results.iter().filter_map(get)),
        successful: mean(results.iter().filter(|r| r.success).filter_map(get)),
        failed: mean(results.iter().filter(|r| !r.success).filter_map(get)),
    }
}

fn perception(results: &[EpisodeResult]) -> Option<PerceptionSummary> {
    results
        .iter()
        .any(|r| r.cube_error_mm.is_some())
        .then(|| PerceptionSummary {
            cube_error_mm: split(results, |r| r.cube_error_mm),
            target_error_mm: split(results, |r| r.target_error_mm),
        })
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let policy = PolicyChoice::parse(&args.policy)?.with_act_options(args.act.options());
    let (policy, chosen) = pfp_deploy::engine::choose(policy, args.engine.engine)?;
    if let Some(c) = &chosen {
        println!("engine: {}", c.why);
    }
    let engine = chosen.map(|c| c.engine);
    // Load once here so a missing or broken model fails before any worker starts.
    if !matches!(policy, PolicyChoice::Act(_)) {
        pfp_deploy::policy::load_policy(&policy)?;
    }
    let paths = pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root());
    // Fail fast (before any thread starts) on a missing set-up or an unknown domain.
    paths.check()?;
    pfp_sim::DomainSet::load(&paths.domains)?.resolve(&args.domain)?;
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let n = args.episodes as usize;
    let seeds: Vec<u64> = (0..args.episodes)
        .map(|i| args.seed.wrapping_add(i))
        .collect();
    let (journal, held) = match &args.json {
        Some(json) => {
            let (journal, held) = Journal::open(json, &evaluation_key(&args, engine.as_deref()))?;
            (Some(journal), held)
        }
        None => (None, BTreeMap::new()),
    };
    let todo: Vec<u64> = seeds
        .iter()
        .copied()
        .filter(|s| !held.contains_key(s))
        .collect();
    if todo.len() < n {
        println!(
            "resuming: {} of {n} episodes are in the journal of an interrupted run",
            n - todo.len()
        );
    }
    let bar = pfp_lab::progress::bar(n as u64, "episodes");
    bar.set_prefix(format!("eval {} on {}", args.policy, args.domain));
    bar.set_position((n - todo.len()) as u64);
    let finished = |r: &EpisodeResult| -> anyhow::Result<()> {
        bar.inc(1);
        journal.as_ref().map_or(Ok(()), |j| j.record(r))
    };
    let Evaluation {
        results: ran,
        wall_s,
        per_step_ms,
    } = match &policy {
        _ if todo.is_empty() => Evaluation {
            results: Vec::new(),
            wall_s: 0.0,
            per_step_ms: StepTimesMs::default(),
        },
        PolicyChoice::Act(act) => {
            pfp_lab::act_eval::run_act_episodes(act, &args.domain, &todo, workers, &finished)?
        }
        _ => run_episodes(
            &paths,
            &policy,
            &args.domain,
            &todo,
            workers,
            args.batch as usize,
            &finished,
        )?,
    };
    bar.finish_and_clear();

    let measured = ran.len();
    let ran_steps: u64 = ran.iter().map(|r| u64::from(r.steps)).sum();
    let mut by_seed = held;
    by_seed.extend(ran.into_iter().map(|r| (r.seed, r)));
    let results: Vec<EpisodeResult> = seeds
        .iter()
        .map(|s| by_seed.get(s).copied())
        .collect::<Option<_>>()
        .context("an episode did not finish")?;
    let successes = results.iter().filter(|r| r.success).count();
    let steps: u64 = results.iter().map(|r| u64::from(r.steps)).sum();
    let rate = |x: f64| if wall_s > 0.0 { x / wall_s } else { 0.0 };
    let summary = EvalSummary {
        policy: args.policy.clone(),
        engine: engine.clone(),
        domain: args.domain.clone(),
        episodes: n,
        seed: args.seed,
        successes,
        success_rate: successes as f64 / n as f64,
        wilson95: wilson95(successes, n),
        mean_steps: steps as f64 / n as f64,
        steps_per_s: rate(ran_steps as f64),
        episodes_per_min: rate(measured as f64 * 60.0),
        measured,
        workers,
        batch: if policy.model_file().is_some() {
            args.batch as usize
        } else {
            1
        },
        time_per_step_ms: per_step_ms,
        perception: perception(&results),
        results,
    };
    println!(
        "{} on {}: {}/{} succeeded, success rate {:.3} (Wilson 95% [{:.3}, {:.3}]), mean {:.1} steps, {:.0} steps/s",
        summary.policy,
        summary.domain,
        successes,
        n,
        summary.success_rate,
        summary.wilson95[0],
        summary.wilson95[1],
        summary.mean_steps,
        summary.steps_per_s
    );
    println!(
        "per step, one worker: render {:.2} ms, policy {:.2} ms, physics {:.2} ms ({} workers, {} per batch)",
        per_step_ms.render, per_step_ms.policy, per_step_ms.physics, workers, summary.batch
    );
    if let Some(p) = &summary.perception {
        let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
        println!(
            "mean predicted cube error {} mm (successful {}, failed {}), target error {} mm (successful {}, failed {})",
            f(p.cube_error_mm.all),
            f(p.cube_error_mm.successful),
            f(p.cube_error_mm.failed),
            f(p.target_error_mm.all),
            f(p.target_error_mm.successful),
            f(p.target_error_mm.failed)
        );
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&summary)?;
        // Whole or not at all: the study takes the file's existence as the step done.
        pfp_deploy::files::write_whole(path, text)?;
    }
    journal.map_or(Ok(()), Journal::finish)
}

/// What makes two evaluations the same for the journal: the policy, its file's size and time
/// (a retrained model is another policy), the engine family that runs it (every int8 kernel
/// gives the same results, but ONNX Runtime's do not equal the native engine's), the domain
/// and the ACT options.
fn evaluation_key(args: &EvalArgs, engine: Option<&str>) -> String {
    let file = std::path::Path::new(args.policy.strip_prefix("native:").unwrap_or(&args.policy));
    let file = if file.is_dir() {
        file.join("model.safetensors")
    } else {
        file.to_path_buf()
    };
    let stamp = std::fs::metadata(&file).ok().map(|m| {
        let modified = m
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .unwrap_or_default();
        format!("{} bytes, modified {}", m.len(), modified.as_nanos())
    });
    format!(
        "{} ({}){} on {}; {:?}",
        args.policy,
        stamp.unwrap_or_else(|| "no file".into()),
        match engine {
            Some(e) if e.starts_with("native") => " on native".to_string(),
            Some(e) => format!(" on {e}"),
            None => String::new(),
        },
        args.domain,
        args.act.options()
    )
}
