//! `pfp adapt`: fits a trained policy to a new domain (see [`pfp_lab::adapt`]); resumable.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;

use pfp_lab::adapt::AdaptPlan;

#[derive(Debug, clap::Args)]
pub struct AdaptArgs {
    /// The new domain: a domain file (`pfp domain from-camera` writes one) or a name from
    /// assets/domains.toml.
    #[arg(long)]
    domain: String,
    /// The model to start from: an exported .onnx (fp32 or 8-bit) or a `pfp train`
    /// model.safetensors (default: the shipped int8 PFP).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Output folder: data/, finetune/, dagger/, model_fp32.onnx, model_int8.onnx, adapt.json.
    /// Rerunning resumes.
    #[arg(long)]
    out: PathBuf,
    /// Oracle demonstrations to collect in the domain.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Fine-tuning epochs.
    #[arg(long, default_value_t = 2)]
    epochs: usize,
    /// Fine-tuning peak learning rate.
    #[arg(long, default_value_t = 1e-4)]
    lr: f32,
    /// Rounds of filtered DAgger in the domain after fine-tuning (0: none).
    #[arg(long, default_value_t = 1)]
    dagger_rounds: u32,
    /// Student rollouts per DAgger round.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    dagger_episodes: u64,
    /// Seed of the collection (evaluation uses seeds from 0; keep them apart).
    #[arg(long, default_value_t = 8_000_000)]
    seed: u64,
}

pub fn run(args: AdaptArgs) -> anyhow::Result<()> {
    let repo = pfp_deploy::paths::repo_root();
    let model = args
        .model
        .unwrap_or_else(|| repo.join("assets/models/pfp_int8.onnx"));
    let start = pfp_deploy::policy::load_model(&model)?;
    let paths = pfp_sim::SimPaths::under(&repo);
    pfp_sim::DomainSet::load(&paths.domains)?.resolve(&args.domain)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let plan = AdaptPlan {
        domain: args.domain,
        model,
        arch: start.arch().name().to_string(),
        out: args.out,
        episodes: args.episodes,
        epochs: args.epochs,
        lr: args.lr,
        dagger_rounds: args.dagger_rounds,
        dagger_episodes: args.dagger_episodes,
        seed: args.seed,
    };
    let started = Instant::now();
    let mut ran = Vec::new();
    for step in plan.steps() {
        if let Some(r) = pfp_lab::steps::run(&step, "adapt", &plan.out, &repo)? {
            ran.push(r);
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let record = plan.out.join("adapt.json");
    let mut previous: Vec<pfp_lab::steps::Ran> = Vec::new();
    if let Ok(text) = std::fs::read_to_string(&record)
        && let Ok(v) = serde_json::from_str::<serde_json::Value>(&text)
        && let Some(steps) = v["steps"].as_array()
    {
        for s in steps {
            if let (Some(c), Some(w)) = (s["command"].as_str(), s["wall_s"].as_f64()) {
                previous.push(pfp_lab::steps::Ran {
                    command: c.into(),
                    wall_s: w,
                });
            }
        }
    }
    previous.extend(ran);
    let total: f64 = previous.iter().map(|r| r.wall_s).sum();
    let json = serde_json::json!({ "steps": previous, "wall_s": total });
    std::fs::write(&record, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("writing {}", record.display()))?;
    println!(
        "adapted model: {} ({wall_s:.0} s this run, {total:.0} s in all; steps in {}); \
         evaluate it with `pfp eval --policy {} --domain DOMAIN`",
        plan.int8().display(),
        record.display(),
        plan.int8().display()
    );
    Ok(())
}
