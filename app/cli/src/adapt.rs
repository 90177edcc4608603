//! `pfp adapt`: fits a trained policy to a new domain (see [`pfp_lab::adapt`]), or its
//! perception to the camera of recorded demonstrations (`--demos`, see
//! [`pfp_lab::adapt_demos`]); resumable.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;

use pfp_lab::adapt::AdaptPlan;
use pfp_lab::adapt_demos::{DemoPlan, Recipe};
use pfp_lab::steps::Step;

#[derive(Debug, clap::Args)]
pub struct AdaptArgs {
    /// The new domain: a domain file (`pfp domain from-camera` writes one) or a name from
    /// assets/domains.toml. With `--demos`: the domain of the co-training episodes [default:
    /// train].
    #[arg(long, required_unless_present = "demos")]
    domain: Option<String>,
    /// Recorded LeRobot sets of the desk (repeatable): fit the perception to their camera
    /// through the frozen controller, from their actions and the state labels that their
    /// grasps and releases give in hindsight (no state the simulator knows is read).
    #[arg(long)]
    demos: Vec<PathBuf>,
    /// With `--demos`: learn from the recorded actions alone, without the hindsight labels
    /// (`pfp train --hindsight-labels`, on by default here).
    #[arg(long, conflicts_with = "hindsight_labels")]
    no_hindsight_labels: bool,
    /// With `--demos`: the weight of the recordings' action terms against the co-training
    /// episodes' (`pfp train --recorded-action-weight`) [default: 1]. 0: the recordings teach
    /// through their hindsight labels alone.
    #[arg(long, value_name = "W")]
    recorded_action_weight: Option<f32>,
    /// With `--demos`: `cotrain` (beside the recordings, `--episodes` oracle episodes of
    /// `--domain` keep the state loss, so the predicted state keeps its meaning) or `bc` (the
    /// recordings alone).
    #[arg(long, value_enum, default_value_t = RecipeArg::Cotrain)]
    recipe: RecipeArg,
    #[command(flatten)]
    recorded: crate::train_args::RecordedArgs,
    /// The model to start from: an exported .onnx (fp32 or 8-bit) or a `pfp train`
    /// model.safetensors (default: the shipped int8 PFP).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Output folder: data/ (sim/ and finetune/imported/ with `--demos`), finetune/, dagger/,
    /// model_fp32.onnx, model_int8.onnx, adapt.json. Rerunning resumes.
    #[arg(long)]
    out: PathBuf,
    /// Oracle demonstrations to collect in the domain [default: 300; with `--demos`, 50].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: Option<u64>,
    /// With `--demos` (`cotrain`): also this many oracle episodes of `train` beside
    /// `--domain`'s, so that the model keeps more of what it did in the simulator (seeds from
    /// `--seed` + 100 000) [default: 0].
    #[arg(long, value_name = "N")]
    keep_train_episodes: Option<u64>,
    /// Fine-tuning epochs [default: 2; with `--demos`, 10].
    #[arg(long)]
    epochs: Option<usize>,
    /// Fine-tuning peak learning rate.
    #[arg(long, default_value_t = 1e-4)]
    lr: f32,
    /// Rounds of filtered DAgger in the domain after fine-tuning (0: none; not with
    /// `--demos`, where only the operator knows the right action) [default: 1].
    #[arg(long)]
    dagger_rounds: Option<u32>,
    /// Student rollouts per DAgger round.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    dagger_episodes: u64,
    /// Seed of the collection (evaluation uses seeds from 0; keep them apart).
    #[arg(long, default_value_t = 8_000_000)]
    seed: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum RecipeArg {
    Bc,
    Cotrain,
}

/// `pfp train` flags that read the recordings as `args` asks, with hindsight labels or not,
/// and weigh their actions by `action_weight`.
fn read_flags(
    r: &crate::train_args::RecordedArgs,
    hindsight: bool,
    action_weight: Option<f32>,
) -> Vec<String> {
    use clap::ValueEnum as _;
    let mut flags = Vec::new();
    if let Some(units) = r.units.to_possible_value()
        && r.units != pfp_deploy::joint_units::UnitsFlag::Auto
    {
        flags.extend(["--units".to_string(), units.get_name().to_string()]);
    }
    if let Some(c) = &r.calibration {
        flags.extend(["--calibration".to_string(), c.display().to_string()]);
    }
    if let Some(c) = &r.camera {
        flags.extend(["--camera".to_string(), c.clone()]);
    }
    if hindsight {
        flags.push("--hindsight-labels".to_string());
    }
    if let Some(w) = action_weight {
        flags.extend(["--recorded-action-weight".to_string(), w.to_string()]);
    }
    flags
}

pub fn run(args: AdaptArgs) -> anyhow::Result<()> {
    let repo = pfp_deploy::paths::repo_root();
    let model = args
        .model
        .clone()
        .unwrap_or_else(|| repo.join("assets/models/pfp_int8.onnx"));
    let start = pfp_deploy::policy::load_model(&model)?;
    let paths = pfp_sim::SimPaths::under(&repo);
    let domain = args.domain.clone().unwrap_or_else(|| "train".into());
    pfp_sim::DomainSet::load(&paths.domains)?.resolve(&domain)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let (steps, out, int8): (Vec<Step>, PathBuf, PathBuf) = if args.demos.is_empty() {
        anyhow::ensure!(
            args.recorded_action_weight.is_none() && args.keep_train_episodes.is_none(),
            "--recorded-action-weight and --keep-train-episodes are for --demos"
        );
        let plan = AdaptPlan {
            domain,
            model,
            arch: start.arch().name().to_string(),
            out: args.out,
            episodes: args.episodes.unwrap_or(300),
            epochs: args.epochs.unwrap_or(2),
            lr: args.lr,
            dagger_rounds: args.dagger_rounds.unwrap_or(1),
            dagger_episodes: args.dagger_episodes,
            seed: args.seed,
        };
        (plan.steps(), plan.out.clone(), plan.int8())
    } else {
        anyhow::ensure!(
            start.arch() == pfp_net::Arch::Pfp,
            "--demos fits the perception of a PFP (the state bottleneck); {} is a `{}` model",
            model.display(),
            start.arch().name()
        );
        anyhow::ensure!(
            args.dagger_rounds.is_none(),
            "--dagger-rounds is not for --demos: in the simulator the oracle would relabel \
             the states, and on a desk only the operator knows the right action"
        );
        anyhow::ensure!(
            args.recipe == RecipeArg::Cotrain || args.keep_train_episodes.is_none(),
            "--keep-train-episodes co-trains: it is not for --recipe bc"
        );
        anyhow::ensure!(
            args.recorded_action_weight != Some(0.0) || !args.no_hindsight_labels,
            "--recorded-action-weight 0 with --no-hindsight-labels leaves the recordings \
             nothing to teach"
        );
        for d in &args.demos {
            anyhow::ensure!(
                pfp_lab::import::is_lerobot_set(d),
                "--demos {}: not a LeRobot data set (no meta/info.json); record one with \
                 `pfp run --record` or the app",
                d.display()
            );
            // Refused here, before any step, where the units cannot be told.
            pfp_deploy::joint_units::dataset_units(args.recorded.units, d)?;
        }
        let plan = DemoPlan {
            demos: args.demos.clone(),
            recipe: match args.recipe {
                RecipeArg::Bc => Recipe::Bc,
                RecipeArg::Cotrain => Recipe::Cotrain,
            },
            domain,
            model,
            out: args.out,
            sim_episodes: args.episodes.unwrap_or(50),
            train_episodes: args.keep_train_episodes.unwrap_or(0),
            epochs: args.epochs.unwrap_or(10),
            lr: args.lr,
            seed: args.seed,
            read_flags: read_flags(
                &args.recorded,
                !args.no_hindsight_labels,
                args.recorded_action_weight,
            ),
        };
        (plan.steps(), plan.out.clone(), plan.int8())
    };
    let started = Instant::now();
    let mut ran = Vec::new();
    for step in &steps {
        if let Some(r) = pfp_lab::steps::run(step, "adapt", &out, &repo)? {
            ran.push(r);
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let record = out.join("adapt.json");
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
        int8.display(),
        record.display(),
        int8.display()
    );
    Ok(())
}
