//! `pfp dataset …`: looking at a recorded LeRobot data set, and LeRobot's editing verbs on it.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};

#[derive(Debug, Args)]
pub struct DatasetArgs {
    #[command(subcommand)]
    pub command: DatasetCommand,
}

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Episodes, frames, fps, features and size of a data set.
    Info(InfoArgs),
    /// Deletes episodes; the rest are renumbered from 0 (crash-safe: a kill leaves the old
    /// set or the new one).
    DeleteEpisodes(DeleteArgs),
    /// Splits a set in two new sets: the episodes given (or the first fraction) and the rest,
    /// each renumbered from 0. The source set is left as it is (crash-safe: a kill leaves
    /// each new folder absent or complete).
    Split(SplitArgs),
    /// Merges data sets recorded the same way (features, fps, codec, units) into a new set:
    /// episodes in the order given, renumbered, tasks merged. The sources are left as they are.
    Merge(MergeArgs),
    /// Changes task texts: `--task` for the episodes given (all without `--episodes`), or
    /// `--rename OLD=NEW`; frames and the task table follow (crash-safe, as delete-episodes).
    ModifyTasks(ModifyTasksArgs),
    /// Removes a feature (a vector such as `observation.environment_state`, or a camera with
    /// its videos); `action` and `observation.state` are refused (crash-safe).
    RemoveFeature(RemoveFeatureArgs),
    /// Recomputes every episode's statistics from its frames and videos, and `stats.json`
    /// from them (crash-safe).
    RecomputeStats(DirArgs),
    /// Cuts the still frames off the start and end of each episode (the review's still rule;
    /// the cut episodes' videos are re-encoded, crash-safe).
    Trim(crate::dataset_trim::TrimArgs),
}

#[derive(Debug, Args)]
pub struct RemoveFeatureArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// The feature's key, as `pfp dataset info` lists it.
    #[arg(long)]
    pub feature: String,
}

#[derive(Debug, Args)]
pub struct ModifyTasksArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// The new task text of the episodes given (or of every episode).
    #[arg(long, conflicts_with = "rename", required_unless_present = "rename")]
    pub task: Option<String>,
    /// Episodes that get `--task`, e.g. `3,7` or `0-9` (default: every episode).
    #[arg(long, requires = "task")]
    pub episodes: Option<String>,
    /// `OLD=NEW`: the task text OLD becomes NEW in every episode (repeatable).
    #[arg(long)]
    pub rename: Vec<String>,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The data set folders, two or more.
    #[arg(required = true, num_args = 2..)]
    pub dirs: Vec<PathBuf>,
    /// Folder for the merged set (must not exist).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct SplitArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// Episodes of the first part, e.g. `0-39` or `0-9,20,30-34`.
    #[arg(
        long,
        conflicts_with = "fraction",
        required_unless_present = "fraction"
    )]
    pub episodes: Option<String>,
    /// The first part is this fraction of the episodes, taken from the start (e.g. `0.8`).
    #[arg(long)]
    pub fraction: Option<f64>,
    /// Folder for the first part (must not exist).
    #[arg(long)]
    pub out: PathBuf,
    /// Folder for the other episodes (must not exist).
    #[arg(long)]
    pub rest: PathBuf,
}

#[derive(Debug, Args)]
pub struct DeleteArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// Episodes to delete, e.g. `3,7`.
    #[arg(long, value_delimiter = ',', required = true)]
    pub episodes: Vec<u64>,
}

#[derive(Debug, Args)]
pub struct DirArgs {
    /// The data set folder.
    pub dir: PathBuf,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// Print the summary as JSON instead.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    match args.command {
        DatasetCommand::Info(a) => info(a),
        DatasetCommand::DeleteEpisodes(a) => delete(a),
        DatasetCommand::Split(a) => split(a),
        DatasetCommand::Merge(a) => merge(a),
        DatasetCommand::ModifyTasks(a) => modify_tasks(a),
        DatasetCommand::Trim(a) => crate::dataset_trim::run(a),
        DatasetCommand::RecomputeStats(a) => {
            let n = pfp_lerobot::recompute_stats(&a.dir)
                .with_context(|| format!("recomputing the statistics of {}", a.dir.display()))?;
            println!(
                "{}: statistics recomputed over {n} episodes",
                a.dir.display()
            );
            Ok(())
        }
        DatasetCommand::RemoveFeature(a) => {
            let left = pfp_lerobot::remove_feature(&a.dir, &a.feature)
                .with_context(|| format!("removing `{}` from {}", a.feature, a.dir.display()))?;
            println!(
                "{}: removed `{}`; features left: {}",
                a.dir.display(),
                a.feature,
                left.join(", ")
            );
            Ok(())
        }
    }
}

fn modify_tasks(args: ModifyTasksArgs) -> anyhow::Result<()> {
    let change = match &args.task {
        Some(task) => pfp_lerobot::TaskChange::Set {
            episodes: match &args.episodes {
                Some(list) => crate::episode_list::episode_list(list)?,
                None => Vec::new(),
            },
            task: task.clone(),
        },
        None => pfp_lerobot::TaskChange::Rename(
            args.rename
                .iter()
                .map(|r| {
                    r.split_once('=')
                        .map(|(a, b)| (a.to_string(), b.to_string()))
                        .with_context(|| format!("--rename `{r}` is not OLD=NEW"))
                })
                .collect::<anyhow::Result<_>>()?,
        ),
    };
    let r = pfp_lerobot::modify_tasks(&args.dir, &change)
        .with_context(|| format!("changing the tasks of {}", args.dir.display()))?;
    println!(
        "{}: {} episodes changed; {} tasks",
        args.dir.display(),
        r.episodes,
        r.tasks
    );
    Ok(())
}

fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let r = pfp_lerobot::merge_sets(&args.dirs, &args.out)
        .with_context(|| format!("merging into {}", args.out.display()))?;
    println!(
        "{}: {} episodes, {} frames, {} tasks from {} sets; the sources are unchanged",
        args.out.display(),
        r.episodes,
        r.frames,
        r.tasks,
        args.dirs.len()
    );
    Ok(())
}

fn split(args: SplitArgs) -> anyhow::Result<()> {
    let first = match (&args.episodes, args.fraction) {
        (Some(list), _) => crate::episode_list::episode_list(list)?,
        (None, Some(f)) => {
            let s = pfp_lerobot::summarize(&args.dir)
                .with_context(|| format!("reading the data set {}", args.dir.display()))?;
            pfp_lerobot::first_fraction(s.total_episodes, f)?
        }
        (None, None) => anyhow::bail!("give --episodes or --fraction"),
    };
    let r = pfp_lerobot::split_episodes(&args.dir, &first, &args.out, &args.rest)
        .with_context(|| format!("splitting {}", args.dir.display()))?;
    println!(
        "{}: {} episodes ({} frames) to {}, {} episodes ({} frames) to {}; the source is unchanged",
        args.dir.display(),
        r.episodes[0],
        r.frames[0],
        args.out.display(),
        r.episodes[1],
        r.frames[1],
        args.rest.display()
    );
    Ok(())
}

fn delete(args: DeleteArgs) -> anyhow::Result<()> {
    let mut episodes = args.episodes.clone();
    episodes.sort_unstable();
    episodes.dedup();
    let r = pfp_lerobot::delete_episodes(&args.dir, &episodes)
        .with_context(|| format!("deleting episodes from {}", args.dir.display()))?;
    println!(
        "{}: deleted {} episodes ({:?}); {} episodes, {} frames remain, numbered from 0",
        args.dir.display(),
        r.deleted,
        episodes,
        r.kept,
        r.frames
    );
    Ok(())
}

fn info(args: InfoArgs) -> anyhow::Result<()> {
    match write_info(args) {
        // The reader stopped early (`pfp dataset info DIR | head`): nothing is wrong.
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            Ok(())
        }
        other => other,
    }
}

fn write_info(args: InfoArgs) -> anyhow::Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let s = pfp_lerobot::summarize(&args.dir)
        .with_context(|| format!("reading the data set {}", args.dir.display()))?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&s)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{}: LeRobot {} data set, robot {}, {} episodes, {} frames at {} fps ({:.1} s), {:.1} MB",
        args.dir.display(),
        s.codebase_version,
        s.robot_type,
        s.total_episodes,
        s.total_frames,
        s.fps,
        s.total_frames as f64 / s.fps.max(1e-9),
        s.bytes as f64 / 1e6
    )?;
    writeln!(out, "features:")?;
    for f in &s.features {
        writeln!(out, "  {:<34} {:<8} {:?}", f.key, f.dtype, f.shape)?;
    }
    writeln!(out, "episodes:")?;
    let takeovers = pfp_lab::import::takeover_counts(&args.dir, &s)?;
    for e in &s.episodes {
        let operator = takeovers
            .as_ref()
            .and_then(|t| t.iter().find(|(k, ..)| *k == e.episode))
            .map_or(String::new(), |(_, n, frames)| {
                format!("  {n} takeovers, {frames} frames by the operator")
            });
        writeln!(
            out,
            "  {:>5}  {:>6} frames  {:>7.1} s  {}{operator}",
            e.episode,
            e.frames,
            e.frames as f64 / s.fps.max(1e-9),
            e.tasks.join("; ")
        )?;
    }
    Ok(())
}
