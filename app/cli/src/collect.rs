//! `pfp collect`: oracle demonstrations for training, one file per finished episode.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use clap::Args;
use pfp_dataset::file_name;

use pfp_lab::parallel::for_each_episode;
use pfp_lab::record::{noisy_oracle, record_episode};

#[derive(Debug, Args)]
pub struct CollectArgs {
    /// Domain name from assets/domains.toml, or a domain file (`.toml`).
    #[arg(long, default_value = "train")]
    pub domain: String,
    /// Number of episodes; episode i uses seed + i and is written as episode_<i>.pfpep.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created). Episodes already there are kept and skipped, so an
    /// interrupted collection resumes.
    #[arg(long)]
    pub out: PathBuf,
    /// Largest noise injected into the executed arm deltas, as a fraction of the action
    /// limit; episode i uses a scale spread evenly in [0, this]. Labels stay clean. 0 records
    /// the oracle's own trajectories.
    #[arg(long, default_value_t = 0.0)]
    pub action_noise: f32,
    /// Worker threads (default: the machine's cores).
    #[arg(long)]
    pub workers: Option<usize>,
}

/// Set by Ctrl-C or SIGTERM: workers finish the episode they are on, then stop.
static STOP: AtomicBool = AtomicBool::new(false);

/// Noise scale of episode `i` of `n`: evenly spread in [0, max].
pub fn noise_scale(i: usize, n: usize, max: f32) -> f32 {
    if n <= 1 {
        max
    } else {
        max * (i % 8) as f32 / 7.0
    }
}

pub fn run(args: CollectArgs) -> anyhow::Result<()> {
    if !(0.0..=4.0).contains(&args.action_noise) {
        anyhow::bail!(
            "--action-noise must be within [0, 4], got {}",
            args.action_noise
        );
    }
    let paths = pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root());
    paths.check()?;
    pfp_sim::DomainSet::load(&paths.domains)?.resolve(&args.domain)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let meta = serde_json::json!({
        "format": "pfp-dataset/1",
        "source": "oracle",
        "domain": args.domain,
        "seed": args.seed,
        "episodes": args.episodes,
        "action_noise": args.action_noise,
    });
    std::fs::write(
        args.out.join("dataset.json"),
        serde_json::to_string_pretty(&meta)?,
    )
    .with_context(|| format!("writing {}", args.out.join("dataset.json").display()))?;
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;

    let n = args.episodes as usize;
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let bar = pfp_lab::progress::bar(n as u64, "episodes");
    bar.set_prefix(format!("collect {}", args.domain));
    let results = for_each_episode(
        &paths,
        n,
        workers,
        &STOP,
        &|| Ok(()),
        &|_, env, i| -> anyhow::Result<(usize, bool)> {
            if args.out.join(file_name(i)).exists() {
                return Ok((0, true));
            }
            let seed = args.seed.wrapping_add(i as u64);
            let mut drive = noisy_oracle(seed, noise_scale(i, n, args.action_noise));
            let (episode, status) = record_episode(env, &args.domain, seed, &mut drive)?;
            episode.write(&args.out, i, status.success, false, seed, &args.domain)?;
            Ok((episode.steps.len(), status.success))
        },
        &|_| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let done: Vec<_> = results.iter().flatten().collect();
    let steps: usize = done.iter().map(|r| r.0).sum();
    let successes = done.iter().filter(|r| r.1).count();
    println!(
        "collected {} of {n} episodes into {} ({steps} new steps, {successes} successful)",
        done.len(),
        args.out.display()
    );
    if done.len() < n {
        anyhow::bail!(
            "interrupted: {} episodes missing; run the same command again to finish",
            n - done.len()
        );
    }
    Ok(())
}
