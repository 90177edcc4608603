//! `pfp dagger`: filtered DAgger rounds on top of a trained model.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use clap::Args;
use pfp_api::Policy as _;
use pfp_dataset::file_name;
use pfp_net::NetPolicy;
use pfp_train::TrainConfig;

use crate::train::BarProgress;
use pfp_lab::dagger::{DaggerFilter, FilterCounts};
use pfp_lab::parallel::for_each_episode;
use pfp_lab::record::record_episode;

#[derive(Debug, Args)]
pub struct DaggerArgs {
    /// The data the model was trained on (repeatable); DAgger data is added to it.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// The starting model: a `pfp train` model.safetensors, an exported .onnx file (such as
    /// the shipped assets/models/pfp_int8.onnx), or an ACT checkpoint folder that `pfp train
    /// --arch act` wrote.
    #[arg(long)]
    pub model: PathBuf,
    /// Output folder: round_N/data (relabelled episodes), round_N/train (the retrained
    /// model), dagger.json and model.safetensors (the last round's model). Rerunning resumes.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of DAgger rounds.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub rounds: u32,
    /// Student rollouts per round.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Fine-tuning epochs per round over all aggregated data.
    #[arg(long, default_value_t = 3)]
    pub epochs: usize,
    /// Fine-tuning peak learning rate.
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f32,
    /// Domain of the rollouts: a name from assets/domains.toml, or a domain file (`.toml`).
    #[arg(long, default_value = "train")]
    pub domain: String,
    /// Seed; round r's episode i uses seed + 1 000 000·r + i.
    #[arg(long, default_value_t = 5_000_000)]
    pub seed: u64,
    /// Worker threads for the rollouts.
    #[arg(long)]
    pub workers: Option<usize>,
    #[command(flatten)]
    pub aug: crate::train_args::AugArgs,
    /// ACT: fine-tuning steps per round (its augmentation is the starting folder's).
    #[arg(long, default_value_t = 2000)]
    pub act_steps: usize,
    /// ACT: roll the student out with temporal ensembling at this coefficient (as `pfp eval
    /// --act-temporal-ensemble`), whatever its `config.json` says.
    #[arg(long, value_name = "COEFF", allow_negative_numbers = true)]
    pub act_temporal_ensemble: Option<f64>,
    /// ACT: what computes the student's chunks in the rollouts (as `pfp eval --act-engine`).
    #[arg(long, value_enum, default_value = "native")]
    pub act_engine: pfp_deploy::act_options::ActEngine,
}

static STOP: AtomicBool = AtomicBool::new(false);

#[derive(Debug, Clone, serde::Serialize)]
struct RoundReport {
    round: u32,
    rollouts: usize,
    student_successes: usize,
    filter: FilterCounts,
    model: PathBuf,
}

pub fn run(args: DaggerArgs) -> anyhow::Result<()> {
    let paths = pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root());
    paths.check()?;
    pfp_sim::DomainSet::load(&paths.domains)?.resolve(&args.domain)?;
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let filter = DaggerFilter::default();
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if args.model.is_dir() {
        return run_act(&args, &filter, workers);
    }
    anyhow::ensure!(
        args.act_temporal_ensemble.is_none(),
        "--act-temporal-ensemble is for an ACT student (a checkpoint folder), not {}",
        args.model.display()
    );
    anyhow::ensure!(
        args.act_engine == pfp_deploy::act_options::ActEngine::Native,
        "--act-engine is for an ACT student (a checkpoint folder), not {}",
        args.model.display()
    );
    let mut model_path = args.model.clone();
    let mut data = args.data.clone();
    let mut reports = Vec::new();
    for round in 1..=args.rounds {
        let (data_dir, train_dir) = round_dirs(&args.out, round)?;
        let model = pfp_deploy::policy::load_model(&model_path)?;
        let n = args.episodes as usize;
        let base = args.seed.wrapping_add(1_000_000 * u64::from(round));
        let bar = pfp_lab::progress::bar(n as u64, "rollouts");
        bar.set_prefix(format!("dagger round {round}"));
        let results = for_each_episode(
            &paths,
            n,
            workers,
            &STOP,
            &|| Ok(NetPolicy::new(model.clone())),
            &|student, env, i| -> anyhow::Result<(bool, FilterCounts)> {
                let seed = base.wrapping_add(i as u64);
                let (mut episode, status) =
                    record_episode(env, &args.domain, seed, &mut |obs, _label| {
                        Ok(student.act(obs)?.0)
                    })?;
                let counts = filter.apply(env.task(), &mut episode, status.success);
                if !episode.steps.is_empty() && !data_dir.join(file_name(i)).exists() {
                    episode.write(&data_dir, i, status.success, true, seed, &args.domain)?;
                }
                Ok((status.success, counts))
            },
            &|_| bar.inc(1),
        )?;
        bar.finish_and_clear();
        if STOP.load(Ordering::Relaxed) {
            anyhow::bail!("interrupted; run the same command again to resume");
        }
        let done: Vec<_> = results.into_iter().flatten().collect();
        let mut counts = FilterCounts::default();
        done.iter().for_each(|(_, c)| counts.add(c));
        let successes = done.iter().filter(|(s, _)| *s).count();
        print_round(round, successes, done.len(), &counts);
        data.push(data_dir);
        let cfg = args.aug.apply(TrainConfig {
            epochs: args.epochs,
            lr: args.lr,
            warmup_steps: 100,
            seed: args.seed.wrapping_add(u64::from(round)),
            arch: model.arch(),
            ..TrainConfig::default()
        });
        let report = pfp_train::train(
            &data,
            &train_dir,
            &cfg,
            Some(&model),
            &STOP,
            &BarProgress::new(),
        )?;
        model_path = report
            .model
            .ok_or_else(|| anyhow::anyhow!("interrupted; run the same command again to resume"))?;
        reports.push(RoundReport {
            round,
            rollouts: done.len(),
            student_successes: successes,
            filter: counts,
            model: model_path.clone(),
        });
    }
    let final_model = args.out.join("model.safetensors");
    std::fs::copy(&model_path, &final_model)
        .with_context(|| format!("writing {}", final_model.display()))?;
    write_report(&args.out, &filter, &reports)?;
    println!("DAgger done: {}", final_model.display());
    Ok(())
}

/// Round `round`'s folders under `out` (`round_N/data`, made, and `round_N/train`).
fn round_dirs(out: &Path, round: u32) -> anyhow::Result<(PathBuf, PathBuf)> {
    let dir = out.join(format!("round_{round}"));
    let (data_dir, train_dir) = (dir.join("data"), dir.join("train"));
    std::fs::create_dir_all(&data_dir)
        .with_context(|| format!("creating {}", data_dir.display()))?;
    Ok((data_dir, train_dir))
}

fn print_round(round: u32, successes: usize, rollouts: usize, c: &FilterCounts) {
    println!(
        "round {round}: student succeeded in {successes}/{rollouts} rollouts; kept {} relabelled steps (cut: {} off-distribution, {} unstable, {} stalled; {} episodes dropped)",
        c.kept_steps,
        c.off_distribution_steps,
        c.unstable_steps,
        c.stalled_steps,
        c.dropped_episodes
    );
}

/// The rounds with an ACT student (see [`pfp_lab::act_dagger`]).
fn run_act(args: &DaggerArgs, filter: &DaggerFilter, workers: usize) -> anyhow::Result<()> {
    let mut model = args.model.clone();
    let mut data = args.data.clone();
    let mut reports = Vec::new();
    for round in 1..=args.rounds {
        let (data_dir, train_dir) = round_dirs(&args.out, round)?;
        let n = args.episodes as usize;
        let bar = pfp_lab::progress::bar(n as u64, "rollouts");
        bar.set_prefix(format!("dagger round {round}"));
        let mut student = pfp_deploy::act_options::ActChoice::new(model.clone());
        student.options.temporal_ensemble = args.act_temporal_ensemble;
        student.options.engine = args.act_engine;
        let (successes, rollouts, counts) = pfp_lab::act_dagger::rollouts(
            &student,
            &pfp_lab::act_dagger::ActDaggerRound {
                domain: &args.domain,
                episodes: n,
                seed: args.seed.wrapping_add(1_000_000 * u64::from(round)),
                workers,
                data_dir: &data_dir,
                filter,
                stop: &STOP,
                progress: &|| bar.inc(1),
            },
        )?;
        bar.finish_and_clear();
        if STOP.load(Ordering::Relaxed) {
            anyhow::bail!("interrupted; run the same command again to resume");
        }
        print_round(round, successes, rollouts, &counts);
        data.push(data_dir);
        let seed = args.seed.wrapping_add(u64::from(round));
        pfp_lab::act_dagger::fine_tune(
            &model,
            &data,
            &train_dir,
            args.act_steps,
            args.lr,
            seed,
            &STOP,
        )?;
        model = train_dir;
        reports.push(RoundReport {
            round,
            rollouts,
            student_successes: successes,
            filter: counts,
            model: model.clone(),
        });
    }
    write_report(&args.out, filter, &reports)?;
    println!("DAgger done: {} (pfp eval --policy {0})", model.display());
    Ok(())
}

fn write_report(out: &Path, filter: &DaggerFilter, rounds: &[RoundReport]) -> anyhow::Result<()> {
    let json = serde_json::json!({ "filter": filter, "rounds": rounds });
    let path = out.join("dagger.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("writing {}", path.display()))
}
