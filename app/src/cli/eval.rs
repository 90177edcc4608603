use std::path::PathBuf;

use anyhow::Context as _;

use crate::rollout::{EpisodeResult, PolicyChoice, run_episodes};
use crate::stats::wilson95;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// `oracle` (the privileged scripted teacher) or a policy file.
    #[arg(long)]
    policy: String,
    /// Domain name from assets/domains.toml (`train` or `target`).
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
    /// Also write the summary (and per-episode results) as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// The evaluation summary written by `--json`.
#[derive(Debug, serde::Serialize)]
pub struct EvalSummary {
    pub policy: String,
    pub domain: String,
    pub episodes: usize,
    pub seed: u64,
    pub successes: usize,
    pub success_rate: f64,
    pub wilson95: [f64; 2],
    pub mean_steps: f64,
    pub steps_per_s: f64,
    pub episodes_per_min: f64,
    pub workers: usize,
    pub results: Vec<EpisodeResult>,
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let policy = match args.policy.as_str() {
        "oracle" => PolicyChoice::Oracle,
        other => anyhow::bail!(
            "unknown policy `{other}`: this build evaluates `oracle`; learned policy files are not supported yet"
        ),
    };
    let paths = pfp_sim::SimPaths::under(&crate::paths::repo_root());
    // Fail fast (before any thread starts) on a missing set-up or an unknown domain.
    paths.check()?;
    let domains = pfp_sim::DomainSet::load(&paths.domains)?;
    domains.get(&args.domain)?;
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let n = args.episodes as usize;
    let bar = indicatif::ProgressBar::new(n as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} episodes {elapsed} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("eval {} on {}", args.policy, args.domain));
    let (results, wall_s) = run_episodes(
        &paths,
        &policy,
        &args.domain,
        n,
        args.seed,
        workers,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();

    let successes = results.iter().filter(|r| r.success).count();
    let steps: u64 = results.iter().map(|r| u64::from(r.steps)).sum();
    let summary = EvalSummary {
        policy: args.policy.clone(),
        domain: args.domain.clone(),
        episodes: n,
        seed: args.seed,
        successes,
        success_rate: successes as f64 / n as f64,
        wilson95: wilson95(successes, n),
        mean_steps: steps as f64 / n as f64,
        steps_per_s: steps as f64 / wall_s,
        episodes_per_min: n as f64 * 60.0 / wall_s,
        workers,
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
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&summary)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
